// Stability of explicit time integration for every contact class a scene can produce
// (MISSION.md section 7). Each class is reduced to a normal and a tangential linear oscillator;
// the scene is runnable only when both are stable under the leapfrog with a safety margin and a
// collision spans enough steps. The report is plain data; api/ turns it into JSON.
//
// Criterion (see linear_oscillator.h for the derivation of the stability number s):
//   s_normal     = sqrt((omega dt)^2 + 2 c_n dt / m_eff) / 2           <= kMaxStabilityNumber
//   s_tangential = sqrt((omega_t dt)^2 + 2 c_t dt / m_t) / 2,
//                  omega_t = sqrt(kt / m_t), m_t = 2/7 m_eff             <= kMaxStabilityNumber
//   t_c / dt     = pi / (omega dt)                                       >= kMinStepsPerCollision
// s = 1 is the exact explicit limit, so 0.9 leaves a 10 % margin in dt for the nonlinearity of
// contact onset and the scatter of masses the classes bracket. Three steps per collision is the
// fewest that still sample the loading and unloading of a contact; below 10 the report warns.
// The tangential mode is lighter than the normal one (rotation of both spheres), and kt > kn in
// the paper, so it is usually the first to go unstable.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "engine/scene/dem_scene.h"

namespace segscale {

inline constexpr double kMaxStabilityNumber = 0.9;
inline constexpr double kMinStepsPerCollision = 3.0;
inline constexpr double kWellResolvedStepsPerCollision = 10.0;

// Two particles that can meet, or one particle against a wall particle (second = 0: the walls
// are frozen or part of a rigid body far heavier than any grain, so m_eff = m_1).
struct ContactClass {
  std::string pair;
  double diameter1_m = 0;
  double diameter2_m = 0;  // 0 for a wall
  bool intruder = false;   // a contact of the intruder: integrated with its sub-steps
};

struct ContactFigures {
  std::string pair;
  double diameter1_m = 0;
  double diameter2_m = 0;
  double m_eff_kg = 0;
  double omega_dt = 0;
  double tc_over_dt = 0;
  double zeta = 0;               // normal damping ratio
  double restitution = 1;        // normal, force clamped to be repulsive
  double damping_dt_over_m = 0;  // c_n dt / m_eff: the explicit dashpot limit is 2
  double stability_normal = 0;
  std::optional<double> omega_t_dt;  // absent without a tangential spring (friction or kt = 0)
  std::optional<double> zeta_t;
  std::optional<double> stability_tangential;
  double dt_max_s = 0;  // the largest dt this class accepts under the criterion
  double step_s = 0;    // the step it is integrated with: dt, or dt / intruder_substeps
};

struct StabilityReport {
  bool runnable = false;
  double dt_s = 0;  // the dt the run would use (the recommended one when the scene says auto)
  double dt_recommended_s = 0;
  bool dt_auto = false;
  int intruder_substeps = 1;  // resolved when the scene says auto
  bool intruder_substeps_auto = false;
  std::string damping;
  std::vector<ContactFigures> contacts;
  std::vector<std::string> problems;
  std::vector<std::string> warnings;
};

double sphere_mass_kg(double diameter_m, double density_kgm3);

std::vector<ContactClass> contact_classes(const DemScene& scene);

// Figures of one class at time step dt under the scene's contact law.
ContactFigures contact_figures(const ContactClass& cls, const DemScene& scene, double dt_s);

StabilityReport analyse_stability(const DemScene& scene);

// The scene with dt_s set to the recommended value when it says auto, and intruder_substeps
// to the resolved count when it says auto (unchanged otherwise).
DemScene with_resolved_dt(const DemScene& scene);

}  // namespace segscale
