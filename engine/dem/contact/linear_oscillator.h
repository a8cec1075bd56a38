// Closed-form behaviour of one linear spring-dashpot contact, reduced to a single oscillator
// m x'' + c x' + k x = 0 (m: effective mass, c: absolute damping in kg/s, k: stiffness in N/m).
// Used by the stability report before a run and by tests that check the DEM kernels against
// the analytic collision; depends on nothing but <cmath>.
#pragma once

namespace segscale::dem {

struct Oscillator {
  double mass_kg = 0;        // effective mass of the mode (m_eff, or 2/7 m_eff tangentially)
  double stiffness_npm = 0;  // spring constant k, N/m
  double damping_kgps = 0;   // dashpot constant c, kg/s (already multiplied by m_eff if needed)
};

// Undamped angular frequency sqrt(k/m), rad/s.
double angular_frequency(const Oscillator& o);

// Damping ratio zeta = c / (2 sqrt(k m)); 1 is critical damping.
double damping_ratio(const Oscillator& o);

// Half period of the undamped spring, pi/omega, s: the conventional DEM collision time.
double collision_time_s(const Oscillator& o);

// A head-on collision in which the contact force is never attractive: F = max(0, k x + c x').
// Once the dashpot would pull, the force is zero and the bodies coast apart, so the
// restitution coefficient is the rebound speed at the instant the force first vanishes
// (Schwager & Poeschel, Phys. Rev. E 2007). Valid for every damping ratio, including
// overdamped contacts, which still rebound slowly under this clamp.
struct CollisionOutcome {
  double restitution = 1;              // rebound speed / approach speed
  double force_duration_s = 0;         // time from touching until the force vanishes
  double overlap_duration_s = 0;       // time from touching until the overlap returns to zero
  double max_overlap_per_speed_s = 0;  // peak overlap divided by the approach speed
};
CollisionOutcome clamped_collision(const Oscillator& o);

// Explicit stability of the leapfrog (velocity Verlet with the damping force evaluated from the
// half-step velocity). Writing a = omega dt and b = c dt / m, one step of the scheme is the map
// [x, v dt] -> [[1 - a^2, 1 - b], [-a^2, 1 - b]] [x, v dt], whose eigenvalues lie inside the
// unit circle iff b < 2 and a^2 + 2 b < 4 (Jury criterion). The stability number
//   s = sqrt(a^2 + 2 b) / 2
// is therefore < 1 exactly when the integration is stable; s reduces to omega dt / 2 without
// damping, the familiar limit omega dt < 2.
double stability_number(const Oscillator& o, double dt_s);

// Largest dt whose stability number equals s_max (solves omega^2 dt^2 + 2 (c/m) dt = 4 s_max^2).
double max_dt_for_stability(const Oscillator& o, double s_max);

}  // namespace segscale::dem
