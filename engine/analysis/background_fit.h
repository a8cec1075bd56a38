// Fits of the background profiles (MISSION.md section 3, paper section 3):
//   gammadot(z) = (u0 / lambda) exp(z / lambda)        -- least squares on log gammadot
//   Phi(z) = Phi_b - Phi_a (1 - exp(z / theta))          -- Levenberg-Marquardt
// each with parameter standard errors and R^2, over the bins a caller selects.
#pragma once

#include <vector>

#include "engine/core/status.h"

namespace segscale::analysis {

struct ShearFit {
  double u0_mps = 0, u0_err = 0, lambda_m = 0, lambda_err = 0, r_squared = 0;
  int n = 0;
};

struct SolidsFractionFit {
  double phi_b = 0, phi_b_err = 0, phi_a = 0, phi_a_err = 0, theta_m = 0, theta_err = 0;
  double r_squared = 0;
  int n = 0;
};

// Uses the bins with a finite, positive shear rate. R^2 is that of log gammadot.
Result<ShearFit> fit_shear_profile(const std::vector<double>& z_m,
                                   const std::vector<double>& shear_rate_per_s);
Result<SolidsFractionFit> fit_solids_fraction(const std::vector<double>& z_m,
                                              const std::vector<double>& phi);

}  // namespace segscale::analysis
