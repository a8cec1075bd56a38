// Intruder segregation velocity from its trajectory (MISSION.md section 4, paper Appendix C):
// checkpoints every d_cp = dbar along z from the starting height in the direction the intruder
// travels; the first passage time of each is recorded, and w_seg between checkpoints n and
// n+1 = (z_{n+1} - z_n) / (t_{n+1} - t_n), placed at the mid height, where the local shear
// rate, pressure, shear stress and I are read from the run's profile. Only checkpoints whose
// mid height lies in the analysed band (z* = z/h in [band_lo, band_hi]) are kept.
#pragma once

#include <vector>

#include "engine/analysis/profiles.h"

namespace segscale::analysis {

struct Checkpoint {
  double z_mid_m, t_mid_s;
  double w_seg_mps;  // signed: negative for a sinking intruder
  double shear_rate_per_s, pressure_pa, shear_stress_pa, inertial_number, dbar_m;
};

struct CheckpointOptions {
  double spacing_m = 1.5e-3;  // d_cp = dbar, the bulk's diameter
  int direction = +1;         // +1 rising (large intruder), -1 sinking (small intruder)
  double height_m = 0.075;    // h for z* = z/h
  double band_lo = 0.47, band_hi = 0.87;
};

// Crossing times of the levels z(0) + direction * n * spacing, n = 1, 2, ...; the first point
// of the trajectory is checkpoint 0. Linear interpolation between recorded points.
std::vector<std::pair<double, double>> checkpoint_crossings(const std::vector<double>& t_s,
                                                            const std::vector<double>& z_m,
                                                            double spacing_m, int direction);

std::vector<Checkpoint> segregation_velocities(const std::vector<double>& t_s,
                                               const std::vector<double>& z_m,
                                               const Profile& profile,
                                               const CheckpointOptions& opt);

}  // namespace segscale::analysis
