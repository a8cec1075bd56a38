// The analytic spring-dashpot collision against an independent numerical reference (RK4 with
// a tiny step), and the leapfrog stability criterion against direct iteration of the scheme.
#include "engine/dem/contact/linear_oscillator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace segscale::dem {
namespace {

struct Reference {
  double restitution, force_duration_s, overlap_duration_s, max_overlap;
};

// Unit approach speed, force clamped to be repulsive; RK4 with n steps per undamped collision
// time, refined by linear interpolation at the force zero and at the overlap zero.
Reference integrate(const Oscillator& o) {
  const double m = o.mass_kg, k = o.stiffness_npm, c = o.damping_kgps;
  auto acc = [&](double x, double v) { return -std::max(0.0, k * x + c * v) / m; };
  const double h = collision_time_s(o) / 2e5;
  double x = 0, v = 1, t = 0, xmax = 0;
  Reference r{0, -1, -1, 0};
  while (t < 1e3 * collision_time_s(o)) {
    const double k1x = v, k1v = acc(x, v);
    const double k2x = v + h / 2 * k1v, k2v = acc(x + h / 2 * k1x, v + h / 2 * k1v);
    const double k3x = v + h / 2 * k2v, k3v = acc(x + h / 2 * k2x, v + h / 2 * k2v);
    const double k4x = v + h * k3v, k4v = acc(x + h * k3x, v + h * k3v);
    const double f0 = k * x + c * v;
    const double xn = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double vn = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    const double f1 = k * xn + c * vn;
    xmax = std::max(xmax, xn);
    if (r.force_duration_s < 0 && f0 > 0 && f1 <= 0) {
      const double s = f0 / (f0 - f1);
      r.force_duration_s = t + s * h;
      r.restitution = -(v + s * (vn - v));
    }
    if (xn < 0) {
      r.overlap_duration_s = t + x / (x - xn) * h;
      break;
    }
    x = xn, v = vn, t += h;
  }
  r.max_overlap = xmax;
  return r;
}

class ClampedCollision : public ::testing::TestWithParam<double> {};

TEST_P(ClampedCollision, MatchesNumericalReference) {
  const double zeta = GetParam();
  const double m = 1e-6, k = 8.1e5;
  const Oscillator o{m, k, zeta * 2 * std::sqrt(k * m)};
  ASSERT_NEAR(damping_ratio(o), zeta, 1e-12);
  const auto a = clamped_collision(o);
  const auto r = integrate(o);
  // RK4 at 2e5 steps per collision is accurate to ~1e-12; the interpolation of the crossing
  // times is first order in h, so 1e-6 relative bounds both with margin.
  EXPECT_NEAR(a.restitution, r.restitution, 1e-6 * std::max(r.restitution, 1e-3));
  EXPECT_NEAR(a.force_duration_s, r.force_duration_s, 1e-6 * r.force_duration_s);
  EXPECT_NEAR(a.overlap_duration_s, r.overlap_duration_s, 1e-6 * r.overlap_duration_s);
  EXPECT_NEAR(a.max_overlap_per_speed_s, r.max_overlap, 1e-6 * r.max_overlap);
}

INSTANTIATE_TEST_SUITE_P(DampingRatios, ClampedCollision,
                         ::testing::Values(0.0, 1e-5, 0.05, 0.3, 0.7, 0.95, 1.0, 1.5, 6.3));

TEST(ClampedCollision, UndampedIsElasticHalfPeriod) {
  const Oscillator o{2.21e-6, 8.1e5, 0};
  const auto a = clamped_collision(o);
  EXPECT_NEAR(a.restitution, 1.0, 1e-14);
  EXPECT_NEAR(a.force_duration_s, std::numbers::pi / std::sqrt(8.1e5 / 2.21e-6), 1e-18);
}

TEST(ClampedCollision, WeakDampingMatchesTextbookRestitution) {
  // For zeta << 1 the clamp matters only at order zeta^2: e = exp(-pi zeta/sqrt(1-zeta^2)).
  const double m = 1e-6, k = 8.1e5, zeta = 1e-3;
  const Oscillator o{m, k, zeta * 2 * std::sqrt(k * m)};
  EXPECT_NEAR(clamped_collision(o).restitution,
              std::exp(-std::numbers::pi * zeta / std::sqrt(1 - zeta * zeta)), 1e-5);
}

// Iterates the leapfrog map of a damped oscillator many periods and reports growth.
double growth(double a, double b) {
  double x = 1, u = 0;  // u = v dt
  double peak = 0;
  for (int i = 0; i < 20000; ++i) {
    u = (1 - b) * u - a * a * x;
    x = x + u;
    peak = std::max(peak, std::abs(x));
  }
  return peak;
}

TEST(StabilityNumber, MarksTheTrueLeapfrogLimit) {
  const double m = 1e-6, k = 1.0e6;  // omega = 1e6 rad/s
  for (const double c_over_m : {0.0, 1e4, 2e5, 5e5}) {
    const Oscillator o{m, k, c_over_m * m};
    const double dt_limit = max_dt_for_stability(o, 1.0);
    EXPECT_NEAR(stability_number(o, dt_limit), 1.0, 1e-12);
    const double a_in = std::sqrt(k / m) * 0.99 * dt_limit, b_in = c_over_m * 0.99 * dt_limit;
    const double a_out = std::sqrt(k / m) * 1.01 * dt_limit, b_out = c_over_m * 1.01 * dt_limit;
    EXPECT_LT(growth(a_in, b_in), 10.0) << "c/m = " << c_over_m;
    EXPECT_GT(growth(a_out, b_out), 1e6) << "c/m = " << c_over_m;
  }
}

TEST(StabilityNumber, UndampedLimitIsOmegaDtOfTwo) {
  const Oscillator o{1e-6, 1e6, 0};
  EXPECT_NEAR(max_dt_for_stability(o, 1.0), 2.0 / 1e6, 1e-18);
}

}  // namespace
}  // namespace segscale::dem
