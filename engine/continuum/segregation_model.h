// The 1D continuum segregation model of MISSION.md section 6 (paper section 4.C, Appendix E):
//   d phi/dt + d J/dz = 0,   J = -f_sl phi (1 - phi) - D_sl d phi/dz,   J = 0 at z = 0 and H,
// solved by the method of lines: conservative finite volumes in z, and SUNDIALS CVODE (BDF,
// variable order and step, Newton with a banded difference-quotient Jacobian) in time.
//
// Segregation flux at a face: small grains leave the cell above, large grains the cell below,
//   J_seg = -f phi_above (1 - phi_below),
// with phi_above and phi_below reconstructed to the face by MUSCL with the minmod limiter. The
// product form is the phase-upwind flux: it vanishes when the donor has no small grains or the
// receiver no large ones, which keeps 0 <= phi <= 1; minmod makes it second order where phi is
// smooth and never creates a new extremum. D and f take dbar from the face average of phi.
// The sum of all face fluxes telescopes, so mass is conserved to rounding by the BDF update.
#pragma once

#include <vector>

#include "engine/analysis/mixture.h"
#include "engine/core/progress.h"
#include "engine/core/status.h"
#include "engine/scene/continuum_scene.h"

namespace segscale::continuum {

struct SolveStats {
  long steps = 0, rhs_evals = 0, jac_evals = 0, newton_iters = 0, error_test_fails = 0;
};

struct Solution {
  std::vector<double> t_s;
  std::vector<double> z_m;                     // cell centres
  std::vector<std::vector<double>> phi_small;  // [output time][cell]
  std::vector<double> mass_error;              // |sum phi h - initial| / initial, per time
  double phi_min = 1, phi_max = 0;             // over all outputs
  SolveStats stats;
};

// Local model coefficients, exposed for tests: f_sl and D_sl at height z for concentration phi.
double segregation_rate_mps(const ContinuumScene& s, double z_m, double phi);
double diffusivity_m2ps(const ContinuumScene& s, double z_m, double phi);

// Solves from a well-mixed column (phi = phibar_s) to every output time.
Result<Solution> solve(const ContinuumScene& scene, const CancelToken* cancel = nullptr,
                       const ProgressSink& progress = {});

// The zero-flux steady state dphi/dz = -f phi (1 - phi) / D, by shooting on phi(0) until the
// column mean equals phibar_s (RK4 on `points` nodes, bisection on logit phi(0)).
std::vector<double> steady_state(const ContinuumScene& scene, const std::vector<double>& z_m,
                                 int points = 20001);

// Averages cell values onto bins of bin_m counted from the bottom (3 mm in the paper) and adds
// the COM and interface diagnostics.
analysis::ConcentrationField binned(const Solution& sol, const ContinuumScene& scene,
                                    double bin_m = 3e-3);

}  // namespace segscale::continuum
