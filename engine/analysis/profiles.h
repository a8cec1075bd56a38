// Background-flow profiles from a DEM run's raw samples (MISSION.md section 3, paper Appendix
// B): per bin and sample the mean vx, the shear rate by central differences of the bin means
// (one-sided at the ends), the solids fraction from spherical-cap volumes, pressure and shear
// stress from the contact forces across the bin-centre plane over A, and the inertial number
// I = gammadot dbar / sqrt(p / rho). Time-averaged within a run, ensemble-averaged over runs,
// each with its standard deviation; plus block-average standard errors of the time means.
#pragma once

#include <vector>

#include "engine/dem/shear_cell.h"

namespace segscale::analysis {

struct Profile {
  std::vector<double> z_m;
  std::vector<double> vx_mps, shear_rate_per_s, pressure_pa, shear_stress_pa, solids_fraction,
      inertial_number, dbar_m;
  // Standard deviation over samples (one run) or over runs (ensemble).
  std::vector<double> vx_mps_std, shear_rate_per_s_std, pressure_pa_std, shear_stress_pa_std,
      solids_fraction_std, inertial_number_std;
  // Standard error of the run's time mean from block averages (statistical error).
  std::vector<double> vx_mps_err, shear_rate_per_s_err, pressure_pa_err, inertial_number_err;
  int samples = 0;
  int runs = 1;
};

struct ProfileOptions {
  double density_kgm3 = 2500;
  double small_diameter_m = 1.5e-3;  // mixtures: dbar = phi_s ds + (1 - phi_s) dl per bin
  double large_diameter_m = 3.0e-3;
  double bulk_diameter_m = 1.5e-3;  // intruder scenes: dbar = the bulk's diameter
  bool mixture = false;
  double skip_s = 0;  // samples before this time are transient and left out
  int blocks = 8;     // for the block-average standard errors
};

// Shear rate |d vx / dz| by central differences of bin means, one-sided at the ends. NaN bins
// (no grain) split the column; each contiguous run of valid bins is differenced on its own.
std::vector<double> shear_rate(const std::vector<double>& z_m, const std::vector<double>& vx);

Profile time_average(const dem::DemOutputs& raw, const ProfileOptions& opt);
Profile ensemble_average(const std::vector<Profile>& runs);

// Linear interpolation of a profile column at height z (clamped to the end bins).
double interpolate(const std::vector<double>& z_m, const std::vector<double>& f, double z);

}  // namespace segscale::analysis
