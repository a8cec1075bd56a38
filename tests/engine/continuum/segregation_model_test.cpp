// The continuum model against its invariants and references: mass conservation, bounds, the
// observed order of convergence, the steady state of the zero-flux ODE, and the stiff and
// extreme cases of the issue (each completes, stays bounded and converges under refinement).
#include "engine/continuum/segregation_model.h"

#include <gtest/gtest.h>

#include <cmath>

namespace segscale::continuum {
namespace {

ContinuumScene baseline(double phibar = 0.5) {
  ContinuumScene s;
  s.phibar_s = phibar;
  s.t_end_s = 10;
  s.output_times_s = {0, 2.5, 5, 10};
  return s;
}

double com_small_at_end(ContinuumScene s, int cells) {
  s.cells = cells;
  auto r = solve(s);
  EXPECT_TRUE(r.is_ok()) << r.status().message();
  if (!r.is_ok()) return NAN;
  return binned(r.value(), s).com_small_m.back();
}

TEST(ContinuumModel, ConservesMassAndKeepsBounds) {
  auto s = baseline();
  s.rtol = 1e-8;
  auto r = solve(s);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  const auto& sol = r.value();
  ASSERT_EQ(sol.t_s, s.output_times_s);  // reported at exactly the requested times
  // Face fluxes telescope and the BDF/Newton update preserves linear invariants exactly.
  for (double e : sol.mass_error) EXPECT_LT(e, 1e-12);
  EXPECT_GE(sol.phi_min, 0.0);
  EXPECT_LE(sol.phi_max, 1.0);
  // Small grains sink: their centre of mass moves down, the large grains' up.
  const auto f = binned(sol, s);
  EXPECT_LT(f.com_small_m.back(), f.com_small_m.front() - 1e-3);
  EXPECT_GT(f.com_large_m.back(), f.com_large_m.front() + 1e-3);
  EXPECT_NEAR(f.com_small_m.front(), s.height_m / 2, 1e-12);
}

TEST(ContinuumModel, SecondOrderInSpaceOnASmoothCase) {
  // Strong diffusion keeps the profile smooth; the COM's successive differences on 50, 100,
  // 200 and 400 cells fall by about 4 (order 2). Time error is held far below by rtol.
  auto s = baseline();
  s.diffusivity_coef = 50;
  s.rtol = 1e-10;
  s.atol = 1e-14;
  const double c1 = com_small_at_end(s, 50), c2 = com_small_at_end(s, 100);
  const double c3 = com_small_at_end(s, 200), c4 = com_small_at_end(s, 400);
  const double p1 = std::log2(std::abs(c1 - c2) / std::abs(c2 - c3));
  const double p2 = std::log2(std::abs(c2 - c3) / std::abs(c3 - c4));
  EXPECT_GT(p2, 1.7) << p1 << " " << p2;
  EXPECT_LT(p2, 2.5) << p1 << " " << p2;
}

TEST(ContinuumModel, LongTimeSolutionIsTheZeroFluxSteadyState) {
  auto s = baseline();
  s.t_end_s = 1e10;  // the bottom's diffusion time is ~1e7 s
  s.output_times_s = {0, 1e10};
  auto err = [&](int cells) {
    s.cells = cells;
    auto r = solve(s);
    EXPECT_TRUE(r.is_ok());
    const auto& sol = r.value();
    const auto ss = steady_state(s, sol.z_m);
    double e = 0;
    for (std::size_t i = 0; i < ss.size(); ++i)
      e += std::abs(ss[i] - sol.phi_small.back()[i]) / ss.size();
    return e;
  };
  const double e200 = err(200), e400 = err(400);
  // The steady front is sharp (width ~ D/f, a few cells): the mean difference is small and
  // shrinks under refinement.
  EXPECT_LT(e200, 2e-3);
  EXPECT_LT(e400, 0.6 * e200);
}

TEST(ContinuumModel, SteadyStateHasTheColumnMean) {
  auto s = baseline(0.3);
  std::vector<double> z;
  for (int i = 0; i < 1000; ++i) z.push_back((i + 0.5) * s.height_m / 1000);
  const auto phi = steady_state(s, z);
  double mean = 0;
  for (double p : phi) mean += p / phi.size();
  EXPECT_NEAR(mean, 0.3, 1e-4);
  EXPECT_GT(phi.front(), 0.99);  // small grains at the bottom
  EXPECT_LT(phi.back(), 0.01);
}

struct Extreme {
  const char* name;
  void (*apply)(ContinuumScene&);
};

class ExtremeCases : public ::testing::TestWithParam<Extreme> {};

TEST_P(ExtremeCases, CompleteBoundedAndConverge) {
  auto s = baseline();
  GetParam().apply(s);
  double prev_diff = INFINITY, prev = NAN;
  for (int cells : {100, 200, 400}) {
    s.cells = cells;
    auto r = solve(s);
    ASSERT_TRUE(r.is_ok()) << GetParam().name << ": " << r.status().message();
    const auto& sol = r.value();
    // The solver's constraint keeps phi >= 0 at every step; output interpolation can leave
    // rounding-level negatives (1e-18 seen).
    EXPECT_GE(sol.phi_min, -1e-15) << GetParam().name;
    EXPECT_LE(sol.phi_max, 1 + 10 * s.atol) << GetParam().name;
    // Mass stays exact up to how well the difference-quotient Jacobian's columns sum to zero;
    // with fluxes 100x the baseline that rounding reaches ~1e-10 after thousands of steps.
    EXPECT_LT(sol.mass_error.back(), 1e-9) << GetParam().name;
    const double com = binned(sol, s).com_small_m.back();
    if (std::isfinite(prev)) {
      const double d = std::abs(com - prev);
      EXPECT_LT(d, std::max(prev_diff, 1e-9)) << GetParam().name << " at " << cells << " cells";
      prev_diff = d;
    }
    prev = com;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Issue5, ExtremeCases,
    ::testing::Values(Extreme{"sharp_fronts", [](ContinuumScene& s) { s.diffusivity_coef = 1e-4; }},
                      Extreme{"A1_x100", [](ContinuumScene& s) { s.A1 *= 100; }},
                      Extreme{"lambda_2mm", [](ContinuumScene& s) { s.shear_lambda_m = 2e-3; }},
                      Extreme{"phibar_0.01", [](ContinuumScene& s) { s.phibar_s = 0.01; }},
                      Extreme{"phibar_0.99", [](ContinuumScene& s) { s.phibar_s = 0.99; }}),
    [](const auto& info) {
      std::string n = info.param.name;
      for (auto& c : n) c = std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
      return n;
    });

TEST(ContinuumModel, CoefficientsFollowThePaper) {
  ContinuumScene s;
  // f/D = A1 (R-1)^B1 rho g / (0.108 p): independent of gammadot and dbar.
  const double z = 0.04;
  const double p = s.p0_pa + s.solids_fraction * s.density_kgm3 * s.gravity_mps2 * (s.height_m - z);
  EXPECT_NEAR(segregation_rate_mps(s, z, 0.3) / diffusivity_m2ps(s, z, 0.3),
              s.A1 * std::pow(1.0, s.B1) * s.density_kgm3 * s.gravity_mps2 / (0.108 * p), 1e-9);
  EXPECT_NEAR(diffusivity_m2ps(s, 0, 1.0), 0.108 * 9.49e-6 / 6.09e-3 * 1.5e-3 * 1.5e-3, 1e-20);
}

}  // namespace
}  // namespace segscale::continuum
