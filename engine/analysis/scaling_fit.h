// Fits of the segregation-velocity scaling laws (MISSION.md section 5, paper Appendices C-D).
// Every law has the form y_i = A (R_i - 1)^B x_i:
//   pressure:  y = |w_seg|,                x = (gammadot / p) rho g dbar^2
//   inertial:  y = |w_seg| / sqrt(g dbar), x = I
//   stress:    y = |w_seg|,                x = (gammadot / tau) rho g dbar^2 [1 - phi f(R)],
//              with the bracket 1 for a single intruder (its concentration tends to 0).
// A and B come from nonlinear least squares on the absolute residuals (Eigen's Levenberg-
// Marquardt), as in the paper; standard errors from the heteroscedasticity-robust (HC3)
// sandwich covariance, since the scatter of w_seg grows with w_seg.
#pragma once

#include <string>
#include <vector>

#include "engine/core/status.h"

namespace segscale::analysis {

enum class Law { kPressure, kInertial, kStress };
const char* law_name(Law law);

// One intruder checkpoint, everything the three laws need.
struct ScalingSample {
  double size_ratio;  // R = dl / ds
  double w_seg_mps;   // magnitude is used
  double shear_rate_per_s, pressure_pa, shear_stress_pa, inertial_number, dbar_m;
  double density_kgm3 = 2500, gravity_mps2 = 9.81;
};

// The law's (x, y) for a sample; false when the sample cannot enter it (non-positive p, tau,
// gammadot or I, or R <= 1).
bool law_xy(Law law, const ScalingSample& s, double& x, double& y);

struct FitResult {
  double A = 0, A_err = 0, B = 0, B_err = 0;
  int n_samples = 0;
  double r_squared = 0;
};

// Fits y = A (R-1)^B x. Fails (kFailed) with fewer than 3 usable samples or fewer than 2
// distinct R values (B is then not identifiable), or if the optimiser does not converge.
Result<FitResult> fit_law(Law law, const std::vector<ScalingSample>& samples);

// The generic fit on prepared arrays (used by the law fit and by tests).
Result<FitResult> fit_power_law(const std::vector<double>& r_minus_1, const std::vector<double>& x,
                                const std::vector<double>& y);

}  // namespace segscale::analysis
