// The continuum model against a DEM mixture (MISSION.md section 6): the displacement of the
// small grains' centre of mass dz(t) = COM(t) - COM(0) in both, the error
// eps(t) = (dz_DEM - dz_CM) / dz_DEM with its mean and standard deviation, the difference field
// phi_CM - phi_DEM, both interface heights, and the fraction of the time the DEM interface
// sits where the local inertial number is inside a validity band.
#pragma once

#include <vector>

#include "engine/analysis/mixture.h"

namespace segscale::analysis {

struct Comparison {
  std::vector<double> t_s, eps;  // times where dz_DEM is measurable (|dz| > min_dz_m)
  double eps_mean = 0, eps_std = 0;
  std::vector<std::vector<double>> delta_phi;  // [time][bin], CM minus DEM
  std::vector<double> interface_dem_m, interface_cm_m;
  double interface_in_band_fraction = 0;
};

// Both fields must share output times and bins (3 mm from the bottom); the profile gives I(z).
Comparison compare(const ConcentrationField& dem, const ConcentrationField& cm,
                   const std::vector<double>& profile_z_m, const std::vector<double>& profile_I,
                   double I_lo, double I_hi, double min_dz_m);

}  // namespace segscale::analysis
