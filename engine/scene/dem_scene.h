// A DEM shear-cell scene as plain data: the cell, the particles, the contact law, the drive and
// the time stepping, all in SI units (MISSION.md section 2). validate() checks every field on
// its own and against the others, returning every problem at once; nothing here reads files
// or JSON. Field names match the public JSON names of INTERFACE.md.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/core/status.h"

namespace segscale {

// How gamma_n and gamma_t are read. kAbsolute: kg/s, the dashpot force is gamma * v.
// kPerEffectiveMass: 1/s, the force is gamma * m_eff * v (LIGGGHTS hooke/stiffness default).
enum class Damping { kAbsolute, kPerEffectiveMass };

// Which species is a single tracer. kNone: a bidisperse mixture with small_fraction.
enum class Intruder { kNone, kSmall, kLarge };

const char* damping_name(Damping d);
const char* intruder_name(Intruder i);

struct DemScene {
  std::string preset;  // the preset it came from, "" when fully explicit (informational)
  std::string scale;   // the preset's scale (informational)
  std::uint64_t seed = 1;

  // Cell: x streamwise (periodic), y spanwise (periodic), z vertical.
  double length_m = 0.030;
  double width_m = 0.010;
  double height_m = 0.075;

  // Particles. An intruder has exactly its nominal diameter; polydispersity (uniform within
  // +-polydispersity of the nominal diameter) applies to the bulk and to both mixture species.
  double small_diameter_m = 1.5e-3;
  double large_diameter_m = 3.0e-3;
  Intruder intruder = Intruder::kNone;
  double small_fraction = 0.5;  // phibar_s, mixtures only
  double polydispersity = 0.2;
  double density_kgm3 = 2500;
  double fill_fraction = 0.6;        // solids fraction of the bed over height_m: sets the count
  double intruder_start_z_frac = 0;  // z* = z/h of the intruder centre at the start of shear

  // Contact law: linear spring-dashpot, tangential spring with history, Coulomb cap.
  double kn_npm = 8.1e5;
  double kt_npm = 8.6e5;
  double gamma_n = 12;
  double gamma_t = 12;
  Damping damping = Damping::kPerEffectiveMass;
  double friction = 0.5;

  // Drive and body force.
  double u0_mps = 2.5;
  double p0_pa = 1600;
  double gravity_mps2 = 9.81;

  // Time stepping and recording.
  bool dt_auto = false;  // "auto": use the stability report's recommended dt
  double dt_s = 1e-6;
  // Multiple time stepping (intruder scenes): the intruder and its contacts take
  // intruder_substeps steps of dt_s / intruder_substeps per step; "auto" picks the fewest that
  // make the intruder's contacts stable at dt_s, so that a light intruder does not set the
  // whole cell's dt.
  int intruder_substeps = 1;
  bool intruder_substeps_auto = false;
  double duration_s = 10;  // sheared, measured phase
  double settle_s = 0.5;   // preparation before shear (not measured)
  double sample_every_s = 0.01;
  double trajectory_every_s = 1e-4;  // intruder position recording interval
  double bin_width_m = 1.5e-3;       // profile bins and stress planes (MISSION.md section 3)

  // Derived quantities used throughout.
  bool is_mixture() const { return intruder == Intruder::kNone; }
  // Nominal diameter of the bulk (intruder scenes) or of the species named.
  double bulk_diameter_m() const;
  double intruder_diameter_m() const;
  double largest_diameter_m() const;
  double smallest_diameter_m() const;
  // Particles needed to fill l*w*h at fill_fraction, given the size distribution.
  std::int64_t estimated_particle_count() const;
};

// Upper bound on the particle count a scene may ask for; beyond it a request is refused rather
// than left to exhaust memory.
inline constexpr std::int64_t kMaxParticles = 5'000'000;
// Beyond this many sub-steps the intruder's contacts cost more than the bulk saves.
inline constexpr int kMaxIntruderSubsteps = 64;

// Every range and cross-field problem of the scene. Empty means valid (stability is separate).
std::vector<Problem> validate(const DemScene& scene);

// Mean of d^3 over a diameter uniform in [d (1-p), d (1+p)], divided by d^3.
double mean_cube_factor(double polydispersity);

}  // namespace segscale
