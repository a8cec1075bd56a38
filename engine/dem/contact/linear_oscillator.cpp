#include "engine/dem/contact/linear_oscillator.h"

#include <cmath>
#include <numbers>

namespace segscale::dem {

double angular_frequency(const Oscillator& o) {
  return std::sqrt(o.stiffness_npm / o.mass_kg);
}

double damping_ratio(const Oscillator& o) {
  return o.damping_kgps / (2.0 * std::sqrt(o.stiffness_npm * o.mass_kg));
}

double collision_time_s(const Oscillator& o) {
  return std::numbers::pi / angular_frequency(o);
}

CollisionOutcome clamped_collision(const Oscillator& o) {
  // Solve with unit approach speed; overlap x(t), overlap rate v(t) with x(0) = 0, v(0) = 1.
  const double w = angular_frequency(o);
  const double z = damping_ratio(o);
  double t_f = 0, x_f = 0, v_f = 0, t_peak = 0, x_peak = 0;
  if (std::abs(z - 1.0) < 1e-9) {
    // Critical: x = t e^{-wt}; the force w^2 x + 2 w v vanishes at t = 2/w.
    t_f = 2.0 / w;
    x_f = t_f * std::exp(-w * t_f);
    v_f = std::exp(-w * t_f) * (1.0 - w * t_f);
    t_peak = 1.0 / w;
    x_peak = t_peak * std::exp(-w * t_peak);
  } else if (z < 1.0) {
    const double s = std::sqrt(1.0 - z * z);
    const double wd = w * s;
    auto x = [&](double t) { return std::exp(-z * w * t) * std::sin(wd * t) / wd; };
    auto v = [&](double t) {
      return std::exp(-z * w * t) * (std::cos(wd * t) - z / s * std::sin(wd * t));
    };
    // Zero force: tan(wd t) = -2 z s / (1 - 2 z^2), on the branch after the peak.
    t_f = (std::numbers::pi - std::atan2(2.0 * z * s, 1.0 - 2.0 * z * z)) / wd;
    x_f = x(t_f);
    v_f = v(t_f);
    t_peak = std::atan2(s, z) / wd;  // v = 0: tan(wd t) = s / z
    x_peak = x(t_peak);
  } else {
    const double s = std::sqrt(z * z - 1.0);
    const double r1 = w * (-z + s), r2 = w * (-z - s);
    auto x = [&](double t) { return (std::exp(r1 * t) - std::exp(r2 * t)) / (r1 - r2); };
    auto v = [&](double t) { return (r1 * std::exp(r1 * t) - r2 * std::exp(r2 * t)) / (r1 - r2); };
    const double ratio = (2.0 * z * z - 1.0 + 2.0 * z * s) / (2.0 * z * z - 1.0 - 2.0 * z * s);
    t_f = std::log(ratio) / (r1 - r2);
    x_f = x(t_f);
    v_f = v(t_f);
    t_peak = std::log(r2 / r1) / (r1 - r2);
    x_peak = x(t_peak);
  }
  CollisionOutcome out;
  out.restitution = -v_f;
  out.force_duration_s = t_f;
  out.overlap_duration_s = v_f < 0 ? t_f + x_f / (-v_f) : INFINITY;
  out.max_overlap_per_speed_s = x_peak;
  return out;
}

double stability_number(const Oscillator& o, double dt_s) {
  const double a = angular_frequency(o) * dt_s;
  const double b = o.damping_kgps * dt_s / o.mass_kg;
  return std::sqrt(a * a + 2.0 * b) / 2.0;
}

double max_dt_for_stability(const Oscillator& o, double s_max) {
  const double w2 = o.stiffness_npm / o.mass_kg;
  const double c = o.damping_kgps / o.mass_kg;
  // Root of w2 dt^2 + 2 c dt - 4 s^2 = 0, written to avoid cancellation when c is large.
  const double rhs = 4.0 * s_max * s_max;
  return rhs / (c + std::sqrt(c * c + w2 * rhs));
}

}  // namespace segscale::dem
