#include "engine/analysis/scaling_fit.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <set>
#include <unsupported/Eigen/NonLinearOptimization>

#include "engine/analysis/least_squares.h"

namespace segscale::analysis {
namespace {

// Residuals r_i = A (R_i-1)^B x_i - y_i and their Jacobian, for Eigen's LM.
struct PowerLawResiduals : LmResiduals {
  const std::vector<double>&rm1, &x, &y;
  int inputs() const { return 2; }
  int values() const { return int(y.size()); }
  int operator()(const Eigen::VectorXd& p, Eigen::VectorXd& f) const {
    for (std::size_t i = 0; i < y.size(); ++i) f[i] = p[0] * std::pow(rm1[i], p[1]) * x[i] - y[i];
    return 0;
  }
  int df(const Eigen::VectorXd& p, Eigen::MatrixXd& j) const {
    for (std::size_t i = 0; i < y.size(); ++i) {
      const double g = std::pow(rm1[i], p[1]) * x[i];
      j(i, 0) = g;
      j(i, 1) = p[0] * g * std::log(rm1[i]);
    }
    return 0;
  }
};

}  // namespace

const char* law_name(Law law) {
  switch (law) {
    case Law::kPressure:
      return "pressure";
    case Law::kInertial:
      return "inertial";
    case Law::kStress:
      return "stress";
  }
  return "?";
}

bool law_xy(Law law, const ScalingSample& s, double& x, double& y) {
  if (!(s.size_ratio > 1) || !std::isfinite(s.w_seg_mps) || !(s.dbar_m > 0)) return false;
  const double w = std::abs(s.w_seg_mps);
  const double rho_g_d2 = s.density_kgm3 * s.gravity_mps2 * s.dbar_m * s.dbar_m;
  switch (law) {
    case Law::kPressure:
      if (!(s.pressure_pa > 0 && s.shear_rate_per_s > 0)) return false;
      x = s.shear_rate_per_s / s.pressure_pa * rho_g_d2, y = w;
      return true;
    case Law::kInertial:
      if (!(s.inertial_number > 0)) return false;
      x = s.inertial_number, y = w / std::sqrt(s.gravity_mps2 * s.dbar_m);
      return true;
    case Law::kStress:
      if (!(s.shear_stress_pa > 0 && s.shear_rate_per_s > 0)) return false;
      x = s.shear_rate_per_s / s.shear_stress_pa * rho_g_d2, y = w;
      return true;
  }
  return false;
}

Result<FitResult> fit_power_law(const std::vector<double>& rm1, const std::vector<double>& x,
                                const std::vector<double>& y) {
  const std::size_t n = y.size();
  std::set<double> distinct(rm1.begin(), rm1.end());
  if (n < 3 || distinct.size() < 2) {
    return Status(Code::kFailed,
                  "a scaling fit needs at least 3 samples from at least 2 size "
                  "ratios; got " +
                      std::to_string(n) + " samples and " + std::to_string(distinct.size()) +
                      " size ratios");
  }
  // Start from the log-linear least squares of log(y/x) = log A + B log(R-1).
  Eigen::MatrixXd M(n, 2);
  Eigen::VectorXd b(n);
  for (std::size_t i = 0; i < n; ++i)
    M(i, 0) = 1, M(i, 1) = std::log(rm1[i]), b[i] = std::log(y[i] / x[i]);
  const Eigen::VectorXd c = M.colPivHouseholderQr().solve(b);
  Eigen::VectorXd p(2);
  p << std::exp(c[0]), c[1];
  PowerLawResiduals fn{{}, rm1, x, y};
  Eigen::LevenbergMarquardt<PowerLawResiduals> lm(fn);
  lm.parameters.xtol = 1e-12;
  lm.parameters.ftol = 1e-14;
  lm.parameters.maxfev = 2000;
  const auto info = lm.minimize(p);
  if (info == Eigen::LevenbergMarquardtSpace::ImproperInputParameters || !p.allFinite()) {
    return Status(Code::kFailed, "the scaling fit did not converge");
  }
  Eigen::VectorXd f(n);
  Eigen::MatrixXd J(n, 2);
  fn(p, f);
  fn.df(p, J);
  const double ssr = f.squaredNorm();
  // Heteroscedasticity-robust (HC3 sandwich) covariance: segregation velocities scatter in
  // proportion to their size and the scaling variable spans decades, so the textbook
  // s^2 (J^T J)^-1, which assumes one noise level and no leverage, understates the errors
  // (it covered the truth a third of the time in the calibration test, against 68 %).
  const Eigen::Matrix2d bread = (J.transpose() * J).inverse();
  Eigen::Matrix2d meat = Eigen::Matrix2d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d ji = J.row(i).transpose();
    const double h = ji.dot(bread * ji);
    const double w = f[i] / std::max(1e-12, 1 - h);
    meat += w * w * ji * ji.transpose();
  }
  const Eigen::Matrix2d cov = bread * meat * bread;
  FitResult r;
  r.A = p[0], r.B = p[1];
  r.A_err = std::sqrt(cov(0, 0)), r.B_err = std::sqrt(cov(1, 1));
  r.n_samples = int(n);
  r.r_squared = r_squared(ssr, y);
  return r;
}

Result<FitResult> fit_law(Law law, const std::vector<ScalingSample>& samples) {
  std::vector<double> rm1, x, y;
  for (const auto& s : samples) {
    double xi, yi;
    if (!law_xy(law, s, xi, yi)) continue;
    rm1.push_back(s.size_ratio - 1), x.push_back(xi), y.push_back(yi);
  }
  return fit_power_law(rm1, x, y);
}

}  // namespace segscale::analysis
