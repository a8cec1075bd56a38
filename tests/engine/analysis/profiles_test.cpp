// Profile arithmetic: shear-rate differencing (exact on a linear profile, second order on an
// exponential one), checkpoints on a synthetic trajectory, and mixture diagnostics.
#include "engine/analysis/profiles.h"

#include <gtest/gtest.h>

#include <cmath>

#include "engine/analysis/checkpoints.h"
#include "engine/analysis/compare.h"
#include "engine/analysis/mixture.h"

namespace segscale::analysis {
namespace {

TEST(ShearRate, ExactOnALinearProfile) {
  std::vector<double> z, v;
  for (int k = 0; k < 20; ++k)
    z.push_back(0.00075 + k * 0.0015), v.push_back(3.0 * z.back() - 0.01);
  for (double g : shear_rate(z, v)) EXPECT_NEAR(g, 3.0, 1e-12);
}

TEST(ShearRate, SecondOrderOnAnExponential) {
  // Interior error of the central difference: gammadot * (dz/lambda)^2 / 6, so halving dz
  // divides it by 4.
  const double lam = 6.09e-3;
  auto max_err = [&](double dz) {
    std::vector<double> z, v;
    for (double x = 0.0; x < 0.07; x += dz) z.push_back(x), v.push_back(lam * std::exp(x / lam));
    const auto g = shear_rate(z, v);
    double e = 0;
    for (std::size_t k = 1; k + 1 < z.size(); ++k)
      e = std::max(e, std::abs(g[k] / std::exp(z[k] / lam) - 1));
    return e;
  };
  const double e1 = max_err(1.5e-3), e2 = max_err(0.75e-3);
  EXPECT_NEAR(e1, std::pow(1.5e-3 / lam, 2) / 6, 0.1 * e1);
  EXPECT_NEAR(e1 / e2, 4.0, 0.1);
}

TEST(ShearRate, EmptyBinsSplitTheColumn) {
  const std::vector<double> z{0, 1, 2, 3, 4}, v{0, 1, NAN, 3, 5};
  const auto g = shear_rate(z, v);
  EXPECT_DOUBLE_EQ(g[0], 1);
  EXPECT_DOUBLE_EQ(g[1], 1);
  EXPECT_TRUE(std::isnan(g[2]));
  EXPECT_DOUBLE_EQ(g[3], 2);
  EXPECT_DOUBLE_EQ(g[4], 2);
}

TEST(Checkpoints, RecoverAConstantVelocity) {
  std::vector<double> t, z;
  for (int i = 0; i <= 10000; ++i) t.push_back(i * 1e-3), z.push_back(0.035 + 0.002 * t.back());
  Profile prof;
  prof.z_m = {0.0, 0.1};
  prof.shear_rate_per_s = {1, 1};
  prof.pressure_pa = {2000, 2000};
  prof.shear_stress_pa = {700, 700};
  prof.inertial_number = {0.01, 0.01};
  prof.dbar_m = {1.5e-3, 1.5e-3};
  CheckpointOptions opt;
  const auto cps = segregation_velocities(t, z, prof, opt);
  ASSERT_EQ(cps.size(), 13u);  // 20 mm travelled: 13 levels passed, 13 intervals, all in band
  for (const auto& c : cps) EXPECT_NEAR(c.w_seg_mps, 0.002, 1e-9);
  opt.direction = -1;  // looking for a sinking intruder: it never crosses a level below
  EXPECT_TRUE(segregation_velocities(t, z, prof, opt).empty());
}

TEST(Mixture, CentreOfMassAndInterface) {
  const std::vector<double> z{1, 2, 3, 4};
  const std::vector<double> phi{1, 1, 0, 0};  // small at the bottom
  EXPECT_DOUBLE_EQ(centre_of_mass(z, phi), 1.5);
  EXPECT_DOUBLE_EQ(interface_height(z, phi), 2.5);
  ConcentrationField f;
  f.z_m = z;
  f.t_s = {0};
  f.phi_small = {phi};
  add_diagnostics(f);
  EXPECT_DOUBLE_EQ(f.com_large_m[0], 3.5);
}

}  // namespace
}  // namespace segscale::analysis

namespace segscale::analysis {
namespace {

TEST(Compare, ErrorOfTheDisplacementAndTheBandFraction) {
  ConcentrationField dem, cm;
  dem.z_m = cm.z_m = {0.0015, 0.0045, 0.0075};
  dem.t_s = cm.t_s = {0, 1, 2};
  dem.phi_small = {{0.5, 0.5, 0.5}, {0.6, 0.5, 0.4}, {0.8, 0.5, 0.2}};
  cm.phi_small = {{0.5, 0.5, 0.5}, {0.55, 0.5, 0.45}, {0.7, 0.5, 0.3}};
  add_diagnostics(dem);
  add_diagnostics(cm);
  // dz_DEM = -0.4 and -1.2 mm; dz_CM = -0.2 and -0.8 mm: eps = 0.5 and 1/3.
  const auto c = compare(dem, cm, {0.0, 0.01}, {0.02, 0.02}, 0.01, 0.1, 1e-6);
  ASSERT_EQ(c.eps.size(), 2u);
  EXPECT_NEAR(c.eps[0], 0.5, 1e-9);
  EXPECT_NEAR(c.eps[1], 1.0 / 3.0, 1e-9);
  EXPECT_NEAR(c.eps_mean, (0.5 + 1.0 / 3.0) / 2, 1e-9);
  EXPECT_NEAR(c.delta_phi[2][0], -0.1, 1e-12);
  EXPECT_DOUBLE_EQ(c.interface_in_band_fraction, 1.0);
}

}  // namespace
}  // namespace segscale::analysis
