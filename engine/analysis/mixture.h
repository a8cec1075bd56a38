// Mixture diagnostics from DEM (MISSION.md section 6, paper Appendix E): the small-particle
// concentration phi_s(z, t) = V_small / V_all on coarser bins (3 mm: pairs of 1.5 mm bins;
// cap volumes add exactly), the centre of mass of each species
// COM_r = sum_k z_k phi_r,k / sum_k phi_r,k, and the interface height where |d phi_s / dz|
// peaks. The same functions serve the continuum model's output.
#pragma once

#include <vector>

#include "engine/dem/shear_cell.h"

namespace segscale::analysis {

struct ConcentrationField {
  std::vector<double> t_s, z_m;
  std::vector<std::vector<double>> phi_small;  // [time][bin]
  std::vector<double> com_small_m, com_large_m, interface_m;
};

// Diagnostics of one concentration profile on bin centres z.
double centre_of_mass(const std::vector<double>& z, const std::vector<double>& phi);
double interface_height(const std::vector<double>& z, const std::vector<double>& phi);

// From DEM raw samples, merging `merge` fine bins into one (2: 1.5 mm -> 3 mm). Bins above the
// lid at t = 0 are dropped.
ConcentrationField concentration_from_dem(const dem::DemOutputs& raw, int merge);

// Fills com_small_m, com_large_m and interface_m from t_s, z_m and phi_small.
void add_diagnostics(ConcentrationField& f);

}  // namespace segscale::analysis
