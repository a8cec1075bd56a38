#include "engine/continuum/segregation_model.h"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_band.h>
#include <sunmatrix/sunmatrix_band.h>

#include <algorithm>
#include <cmath>

namespace segscale::continuum {
namespace {

struct Model {
  const ContinuumScene& s;
  int n;
  double h;
  double coef_f;                        // A1 (R-1)^B1 rho g
  std::vector<double> zf, gdot_f, p_f;  // at faces 0..n
  const CancelToken* cancel;
};

double minmod(double a, double b) {
  if (a * b <= 0) return 0;
  return std::abs(a) < std::abs(b) ? a : b;
}

int rhs(sunrealtype, N_Vector y, N_Vector ydot, void* user) {
  const auto& m = *static_cast<Model*>(user);
  if (m.cancel && m.cancel->load()) return -1;  // CVODE stops with CV_RHSFUNC_FAIL
  const double* phi = N_VGetArrayPointer(y);
  double* dphi = N_VGetArrayPointer(ydot);
  const int n = m.n;
  const double ds = m.s.small_diameter_m, dl = m.s.large_diameter_m, c = m.s.diffusivity_coef;
  auto slope = [&](int i) {
    if (i <= 0 || i >= n - 1) return 0.0;
    return minmod(phi[i] - phi[i - 1], phi[i + 1] - phi[i]);
  };
  std::fill(dphi, dphi + n, 0.0);
  for (int f = 1; f < n; ++f) {  // interior face between cells f-1 (below) and f (above)
    const double below = phi[f - 1] + 0.5 * slope(f - 1);
    const double above = phi[f] - 0.5 * slope(f);
    const double pf = 0.5 * (phi[f - 1] + phi[f]);
    const double dbar = pf * ds + (1 - pf) * dl;
    const double fsl = m.coef_f * m.gdot_f[f] / m.p_f[f] * dbar * dbar;
    const double dsl = c * m.gdot_f[f] * dbar * dbar;
    const double flux = -fsl * std::clamp(above, 0.0, 1.0) * std::clamp(1 - below, 0.0, 1.0) -
                        dsl * (phi[f] - phi[f - 1]) / m.h;
    dphi[f - 1] -= flux / m.h;
    dphi[f] += flux / m.h;
  }
  return 0;
}

}  // namespace

double segregation_rate_mps(const ContinuumScene& s, double z, double phi) {
  const double R = s.large_diameter_m / s.small_diameter_m;
  const double gdot = s.shear_u0_mps / s.shear_lambda_m * std::exp(z / s.shear_lambda_m);
  const double p = s.p0_pa + s.solids_fraction * s.density_kgm3 * s.gravity_mps2 * (s.height_m - z);
  const double dbar = phi * s.small_diameter_m + (1 - phi) * s.large_diameter_m;
  return s.A1 * std::pow(R - 1, s.B1) * gdot / p * s.density_kgm3 * s.gravity_mps2 * dbar * dbar;
}

double diffusivity_m2ps(const ContinuumScene& s, double z, double phi) {
  const double gdot = s.shear_u0_mps / s.shear_lambda_m * std::exp(z / s.shear_lambda_m);
  const double dbar = phi * s.small_diameter_m + (1 - phi) * s.large_diameter_m;
  return s.diffusivity_coef * gdot * dbar * dbar;
}

Result<Solution> solve(const ContinuumScene& s, const CancelToken* cancel,
                       const ProgressSink& progress) {
  const int n = s.cells;
  Model m{s, n, s.height_m / n, 0, {}, {}, {}, cancel};
  const double R = s.large_diameter_m / s.small_diameter_m;
  m.coef_f = s.A1 * std::pow(std::max(R - 1, 0.0), s.B1) * s.density_kgm3 * s.gravity_mps2;
  m.zf.resize(n + 1), m.gdot_f.resize(n + 1), m.p_f.resize(n + 1);
  for (int f = 0; f <= n; ++f) {
    m.zf[f] = f * m.h;
    m.gdot_f[f] = s.shear_u0_mps / s.shear_lambda_m * std::exp(m.zf[f] / s.shear_lambda_m);
    m.p_f[f] =
        s.p0_pa + s.solids_fraction * s.density_kgm3 * s.gravity_mps2 * (s.height_m - m.zf[f]);
    if (!std::isfinite(m.gdot_f[f])) {
      return Status(Code::kInvalidArgument,
                    "shear_lambda_m = " + format_number(s.shear_lambda_m) +
                        " makes the shear rate overflow at the top of the column");
    }
  }

  SUNContext ctx = nullptr;
  if (SUNContext_Create(nullptr, &ctx) != 0)
    return Status(Code::kInternal, "SUNContext_Create failed");
  N_Vector y = N_VNew_Serial(n, ctx);
  double* phi = N_VGetArrayPointer(y);
  for (int i = 0; i < n; ++i) phi[i] = s.phibar_s;
  void* mem = CVodeCreate(CV_BDF, ctx);
  SUNMatrix A = SUNBandMatrix(n, 2, 2, ctx);  // MUSCL: cell i couples to i-2 .. i+2
  SUNLinearSolver LS = SUNLinSol_Band(y, A, ctx);
  auto cleanup = [&] {
    SUNLinSolFree(LS);
    SUNMatDestroy(A);
    CVodeFree(&mem);
    N_VDestroy(y);
    SUNContext_Free(&ctx);
  };
  int flag = CVodeInit(mem, rhs, 0.0, y);
  flag |= CVodeSetUserData(mem, &m);
  flag |= CVodeSStolerances(mem, s.rtol, s.atol);
  flag |= CVodeSetLinearSolver(mem, LS, A);
  flag |= CVodeSetMaxNumSteps(mem, 1000000);
  // The semi-discrete scheme keeps phi in [0, 1]; BDF steps can still undershoot a sharp
  // front's foot by the order of the tolerance. CVODE's inequality constraint rejects and
  // retries such steps for phi >= 0 (it offers sign constraints only; the top of the range is
  // kept by the flux's own structure and checked in the tests).
  N_Vector constraints = N_VNew_Serial(n, ctx);
  N_VConst(1.0, constraints);
  flag |= CVodeSetConstraints(mem, constraints);
  N_VDestroy(constraints);
  if (flag != 0) {
    cleanup();
    return Status(Code::kInternal, "CVODE set-up failed");
  }

  Solution sol;
  sol.z_m.resize(n);
  for (int i = 0; i < n; ++i) sol.z_m[i] = (i + 0.5) * m.h;
  const double mass0 = s.phibar_s * n;
  const auto times = s.effective_output_times();
  double t = 0;
  for (std::size_t k = 0; k < times.size(); ++k) {
    const double tout = times[k];
    if (tout > t) {
      flag = CVode(mem, tout, y, &t, CV_NORMAL);
      if (flag < 0) {
        cleanup();
        if (cancel && cancel->load()) return Status(Code::kCancelled, "cancelled");
        return Status(Code::kFailed, std::string("the continuum solver failed at t = ") +
                                         format_number(t) + " s: " + CVodeGetReturnFlagName(flag));
      }
    }
    std::vector<double> v(phi, phi + n);
    double mass = 0;
    for (double x : v) {
      mass += x;
      sol.phi_min = std::min(sol.phi_min, x), sol.phi_max = std::max(sol.phi_max, x);
    }
    sol.t_s.push_back(tout);
    sol.mass_error.push_back(std::abs(mass - mass0) / mass0);
    sol.phi_small.push_back(std::move(v));
    if (progress)
      progress({"continuum", double(k + 1) / times.size(), double(k + 1) / times.size(), long(k)});
  }
  long v1 = 0;
  CVodeGetNumSteps(mem, &v1), sol.stats.steps = v1;
  CVodeGetNumRhsEvals(mem, &v1), sol.stats.rhs_evals = v1;
  CVodeGetNumJacEvals(mem, &v1), sol.stats.jac_evals = v1;
  CVodeGetNumNonlinSolvIters(mem, &v1), sol.stats.newton_iters = v1;
  CVodeGetNumErrTestFails(mem, &v1), sol.stats.error_test_fails = v1;
  cleanup();
  return sol;
}

std::vector<double> steady_state(const ContinuumScene& s, const std::vector<double>& z_out,
                                 int points) {
  // f/D = A1 (R-1)^B1 rho g / (c p(z)): gammadot and dbar cancel, so the profile is logistic
  // in z with a rate that depends on the pressure only.
  const double H = s.height_m, hz = H / (points - 1);
  auto rate = [&](double z) {
    return segregation_rate_mps(s, z, 0.5) / diffusivity_m2ps(s, z, 0.5);
  };
  auto integrate = [&](double phi0, std::vector<double>* out) {
    double phi = phi0, sum = 0;
    if (out) out->assign(points, 0), (*out)[0] = phi;
    auto rhs_fn = [&](double z, double p) { return -rate(z) * p * (1 - p); };
    for (int i = 0; i + 1 < points; ++i) {
      const double z = i * hz;
      const double k1 = rhs_fn(z, phi), k2 = rhs_fn(z + hz / 2, phi + hz / 2 * k1);
      const double k3 = rhs_fn(z + hz / 2, phi + hz / 2 * k2), k4 = rhs_fn(z + hz, phi + hz * k3);
      const double next = phi + hz / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      sum += 0.5 * (phi + next) * hz;  // trapezoid for the column mean
      phi = next;
      if (out) (*out)[i + 1] = phi;
    }
    return sum / H;
  };
  // Bisection on logit(phi0): the mean grows monotonically with phi(0).
  double lo = -60, hi = 60;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (integrate(1 / (1 + std::exp(-mid)), nullptr) < s.phibar_s)
      lo = mid;
    else
      hi = mid;
  }
  std::vector<double> prof;
  integrate(1 / (1 + std::exp(-0.5 * (lo + hi))), &prof);
  std::vector<double> out;
  for (double z : z_out) {
    const double f = std::clamp(z / hz, 0.0, double(points - 1));
    const int i = std::min(points - 2, int(f));
    out.push_back(prof[i] + (f - i) * (prof[i + 1] - prof[i]));
  }
  return out;
}

analysis::ConcentrationField binned(const Solution& sol, const ContinuumScene& s, double bin_m) {
  analysis::ConcentrationField f;
  const int nb = std::max(1, int(std::round(s.height_m / bin_m)));
  const double w = s.height_m / nb;
  for (int k = 0; k < nb; ++k) f.z_m.push_back((k + 0.5) * w);
  const int n = int(sol.z_m.size());
  const double h = s.height_m / n;
  f.t_s = sol.t_s;
  for (const auto& phi : sol.phi_small) {
    // Exact overlap of each cell with each bin (cells need not nest in bins).
    std::vector<double> b(nb, 0.0);
    for (int i = 0; i < n; ++i) {
      const double a = i * h, e = (i + 1) * h;
      for (int k = std::max(0, int(a / w)); k < nb && k * w < e; ++k) {
        const double lo = std::max(a, k * w), hi = std::min(e, (k + 1) * w);
        if (hi > lo) b[k] += phi[i] * (hi - lo) / w;
      }
    }
    f.phi_small.push_back(std::move(b));
  }
  analysis::add_diagnostics(f);
  return f;
}

}  // namespace segscale::continuum
