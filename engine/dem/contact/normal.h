// Normal force of a linear spring-dashpot contact (paper Eq. 3a): F_n = kn delta - c_n v_n,
// never attractive. Pure and inline so the CPU loop and tests evaluate the same expression.
#pragma once

#include <algorithm>

namespace segscale::dem {

// overlap_m > 0; normal_speed_mps = (v_i - v_j) . n with n from j to i (negative while the
// particles approach); damping_kgps already includes m_eff under per-effective-mass damping.
// Returns the magnitude of the repulsive force on i along n, N.
inline double normal_force_n(double overlap_m, double normal_speed_mps, double kn_npm,
                             double damping_kgps) {
  return std::max(0.0, kn_npm * overlap_m - damping_kgps * normal_speed_mps);
}

}  // namespace segscale::dem
