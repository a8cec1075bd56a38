// Background fits on synthetic profiles with known parameters and noise.
#include "engine/analysis/background_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace segscale::analysis {
namespace {

TEST(BackgroundFit, ShearProfileRecoversThePapersParameters) {
  // The paper's fit: u0 = 9.49e-6 m/s, lambda = 6.09e-3 m; 10 % lognormal scatter per bin.
  std::mt19937_64 rng(2);
  std::normal_distribution<double> g(0, 0.1);
  std::vector<double> z, gd;
  for (int k = 2; k < 48; ++k) {
    z.push_back((k + 0.5) * 1.5e-3);
    gd.push_back(9.49e-6 / 6.09e-3 * std::exp(z.back() / 6.09e-3) * std::exp(g(rng)));
  }
  const auto f = fit_shear_profile(z, gd).value();
  EXPECT_NEAR(f.lambda_m, 6.09e-3, 3 * f.lambda_err);
  EXPECT_NEAR(f.u0_mps, 9.49e-6, 3 * f.u0_err);
  EXPECT_GT(f.r_squared, 0.99);
  EXPECT_LT(f.lambda_err / f.lambda_m, 0.02);
}

TEST(BackgroundFit, SolidsFractionRecoversItsParameters) {
  std::vector<double> z, phi;
  for (int k = 1; k < 49; ++k) {
    z.push_back((k + 0.5) * 1.5e-3);
    phi.push_back(0.60 - 0.002 * (1 - std::exp(z.back() / 0.012)));
  }
  const auto f = fit_solids_fraction(z, phi).value();
  EXPECT_NEAR(f.phi_b, 0.60, 1e-6);
  EXPECT_NEAR(f.phi_a, 0.002, 1e-6);
  EXPECT_NEAR(f.theta_m, 0.012, 1e-5);
}

TEST(BackgroundFit, RefusesTooFewBins) {
  EXPECT_FALSE(fit_shear_profile({0.01, 0.02}, {1, 2}).is_ok());
  EXPECT_FALSE(fit_shear_profile({0.01, 0.02, 0.03}, {3, 2, 1}).is_ok());  // decreasing
}

}  // namespace
}  // namespace segscale::analysis
