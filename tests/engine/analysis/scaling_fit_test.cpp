// Scaling-law fits on synthetic data drawn from each law with known A, B and noise: the
// parameters come back within their reported errors, and those errors are calibrated (the
// true value falls within one standard error about 68 % of the time over many seeds).
#include "engine/analysis/scaling_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "engine/analysis/validity.h"

namespace segscale::analysis {
namespace {

std::vector<ScalingSample> synthetic(Law law, double A, double B, double noise, std::uint64_t seed,
                                     int per_ratio = 40) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<ScalingSample> out;
  for (const double R : {1.5, 2.0, 2.67, 3.33, 4.0}) {
    for (int i = 0; i < per_ratio; ++i) {
      ScalingSample s{};
      s.size_ratio = R;
      s.dbar_m = 1.5e-3;
      s.pressure_pa = 1600 + 1000 * u(rng);
      s.shear_stress_pa = 0.35 * s.pressure_pa;
      s.shear_rate_per_s = std::pow(10.0, -1 + 3 * u(rng));
      s.inertial_number = s.shear_rate_per_s * s.dbar_m / std::sqrt(s.pressure_pa / 2500);
      double x, y_unused;
      s.w_seg_mps = 1;  // any positive value: law_xy needs one to return the law's x
      law_xy(law, s, x, y_unused);
      const double model = A * std::pow(R - 1, B) * x;
      const double scale = law == Law::kInertial ? std::sqrt(9.81 * s.dbar_m) : 1.0;
      s.w_seg_mps = model * scale * (1 + noise * gauss(rng));
      out.push_back(s);
    }
  }
  return out;
}

TEST(ScalingFit, RecoversKnownParametersForEveryLaw) {
  const struct {
    Law law;
    double A, B;
  } cases[] = {
      {Law::kPressure, 7.75, 0.19}, {Law::kInertial, 1.08, 0.18}, {Law::kStress, 3.27, 0.18}};
  for (const auto& c : cases) {
    auto fit = fit_law(c.law, synthetic(c.law, c.A, c.B, 0.2, 11));
    ASSERT_TRUE(fit.is_ok()) << fit.status().message();
    const auto& f = fit.value();
    EXPECT_EQ(f.n_samples, 200);
    // Within 3 reported standard errors (a 0.3 % chance of a false alarm per parameter).
    EXPECT_NEAR(f.A, c.A, 3 * f.A_err) << law_name(c.law);
    EXPECT_NEAR(f.B, c.B, 3 * f.B_err) << law_name(c.law);
    EXPECT_GT(f.A_err, 0);
  }
}

TEST(ScalingFit, ReportedErrorsAreCalibrated) {
  // 300 independent data sets: the fraction with |B - B_true| < B_err estimates the coverage of
  // a 1-sigma interval, 0.683; its binomial standard deviation is 0.027, so 0.60..0.77 is a
  // three-sigma acceptance band.
  int inside_a = 0, inside_b = 0;
  const int trials = 300;
  for (int seed = 0; seed < trials; ++seed) {
    const auto f =
        fit_law(Law::kPressure, synthetic(Law::kPressure, 7.75, 0.19, 0.1, 1000 + seed, 20))
            .value();
    inside_a += std::abs(f.A - 7.75) < f.A_err;
    inside_b += std::abs(f.B - 0.19) < f.B_err;
  }
  EXPECT_GT(inside_a / double(trials), 0.60);
  EXPECT_LT(inside_a / double(trials), 0.77);
  EXPECT_GT(inside_b / double(trials), 0.60);
  EXPECT_LT(inside_b / double(trials), 0.77);
}

TEST(ScalingFit, RefusesUnidentifiableData) {
  auto s = synthetic(Law::kInertial, 1.0, 0.2, 0.1, 3);
  std::vector<ScalingSample> one_ratio;
  for (const auto& x : s) {
    if (x.size_ratio == 2.0) one_ratio.push_back(x);
  }
  EXPECT_FALSE(fit_law(Law::kInertial, one_ratio).is_ok());
  EXPECT_FALSE(fit_law(Law::kInertial, {}).is_ok());
}

TEST(Validity, FindsTheBandWhereTheErrorIsSmall) {
  // Relative error 0 (+-0.05 noise) inside 0.01 < I < 0.1, growing linearly in log10(I)
  // outside it (0.5 per decade): with tolerance 0.3 the finder must return [0.01, 0.1].
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 0.05);
  std::vector<double> I, e;
  for (int i = 0; i < 4000; ++i) {
    const double li = -4 + 4 * u(rng);
    const double dist = li < -2 ? -2 - li : (li > -1 ? li + 1 : 0);
    I.push_back(std::pow(10.0, li));
    e.push_back(0.5 * dist * (li < -2 ? -1 : 1) + g(rng));
  }
  ValidityOptions opt;
  opt.tolerance = 0.3;
  const auto v = validity_range(I, e, opt);
  ASSERT_TRUE(v.found);
  // Bins are a quarter decade wide; the error reaches 0.3 at 0.6 decades beyond the band, so
  // the found range extends two bins past each edge: [10^-2.5, 10^-0.5].
  EXPECT_NEAR(std::log10(v.I_lo), -2.5, 1e-9);
  EXPECT_NEAR(std::log10(v.I_hi), -0.5, 1e-9);
  opt.tolerance = 0.05;  // the first bin beyond each edge has a mean error of 0.0625
  const auto w = validity_range(I, e, opt);
  EXPECT_NEAR(std::log10(w.I_lo), -2.0, 1e-9);
  EXPECT_NEAR(std::log10(w.I_hi), -1.0, 1e-9);
}

TEST(Validity, Percentiles) {
  EXPECT_DOUBLE_EQ(percentile({1, 2, 3, 4, 5}, 50), 3);
  EXPECT_DOUBLE_EQ(percentile({1, 2, 3, 4, 5}, 10), 1.4);
}

}  // namespace
}  // namespace segscale::analysis
