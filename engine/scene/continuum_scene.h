// The 1D continuum segregation model's scene (MISSION.md section 6; paper section 4.C):
//   d phi/dt - d/dz (f_sl (1 - phi) phi) = d/dz (D_sl d phi/dz),   zero flux at z = 0 and H,
//   f_sl = A1 (R-1)^B1 (gammadot/p) rho g dbar^2,  D_sl = diffusivity_coef gammadot dbar^2,
//   gammadot = (u0/lambda) exp(z/lambda),  p = p0 + Phi rho g (H - z),  dbar = phi ds + (1-phi) dl.
// Every physical field defaults to the paper's baseline; phibar_s must be given.
#pragma once

#include <string>
#include <vector>

#include "engine/core/status.h"

namespace segscale {

struct ContinuumScene {
  double phibar_s = 0.5;  // column-mean small-particle concentration (required in JSON)
  double small_diameter_m = 1.5e-3;
  double large_diameter_m = 3.0e-3;
  double height_m = 0.075;
  double A1 = 7.75;  // F(R) = A1 (R-1)^B1, pressure-based law fitted in the paper
  double B1 = 0.19;
  double diffusivity_coef = 0.108;  // Utter & Behringer (2004)
  double shear_u0_mps = 9.49e-6;    // paper's fit of gammadot(z), section 4.C
  double shear_lambda_m = 6.09e-3;
  double p0_pa = 1600;
  double solids_fraction = 0.6;
  double density_kgm3 = 2500;
  double gravity_mps2 = 9.81;
  double t_end_s = 10;
  std::vector<double> output_times_s;  // empty: 21 evenly spaced times over [0, t_end_s]

  // Numerics.
  int cells = 200;
  double rtol = 1e-6;
  double atol = 1e-10;

  // output_times_s as given, or the default ladder when it is empty.
  std::vector<double> effective_output_times() const;
};

std::vector<Problem> validate(const ContinuumScene& scene);

}  // namespace segscale
