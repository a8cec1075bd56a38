#include "engine/scene/continuum_scene.h"

#include <cmath>

#include "engine/scene/range_check.h"

namespace segscale {

std::vector<double> ContinuumScene::effective_output_times() const {
  if (!output_times_s.empty()) return output_times_s;
  std::vector<double> t(21);
  for (int i = 0; i < 21; ++i) t[i] = t_end_s * i / 20.0;
  return t;
}

std::vector<Problem> validate(const ContinuumScene& s) {
  std::vector<Problem> out;
  RangeChecker c(out);
  c.check("phibar_s", s.phibar_s, 0, Bound::kOpen, 1, Bound::kOpen);
  c.positive("small_diameter_m", s.small_diameter_m, 0.1, "m");
  c.positive("large_diameter_m", s.large_diameter_m, 0.1, "m");
  c.positive("height_m", s.height_m, 100, "m");
  c.non_negative("A1", s.A1, 1e6, "");
  c.check("B1", s.B1, -10, Bound::kClosed, 10, Bound::kClosed);
  c.positive("diffusivity_coef", s.diffusivity_coef, 1e3, "");
  c.positive("shear_u0_mps", s.shear_u0_mps, 1e3, "m/s");
  c.positive("shear_lambda_m", s.shear_lambda_m, 100, "m");
  c.non_negative("p0_pa", s.p0_pa, 1e8, "Pa");
  c.check("solids_fraction", s.solids_fraction, 0, Bound::kOpen, 1, Bound::kClosed);
  c.positive("density_kgm3", s.density_kgm3, 1e5, "kg/m^3");
  c.non_negative("gravity_mps2", s.gravity_mps2, 1000, "m/s^2");
  c.positive("t_end_s", s.t_end_s, 1e9, "s");
  c.check("cells", s.cells, 4, Bound::kClosed, 1e6, Bound::kClosed);
  c.check("rtol", s.rtol, 1e-14, Bound::kClosed, 0.1, Bound::kClosed);
  c.check("atol", s.atol, 0, Bound::kOpen, 0.1, Bound::kClosed);
  if (!out.empty()) return out;

  if (s.small_diameter_m > s.large_diameter_m) {
    c.fail("small_diameter_m", s.small_diameter_m,
           "<= large_diameter_m = " + format_number(s.large_diameter_m) + " m",
           "the small species must not be larger than the large one");
  }
  if (s.p0_pa == 0 && s.gravity_mps2 == 0) {
    c.fail("p0_pa", s.p0_pa, "> 0 when gravity_mps2 = 0",
           "the pressure would vanish and f_sl = F (gammadot/p) rho g dbar^2 is undefined");
  }
  double prev = -1;
  for (std::size_t i = 0; i < s.output_times_s.size(); ++i) {
    const double t = s.output_times_s[i];
    const std::string field = "output_times_s[" + std::to_string(i) + "]";
    if (!std::isfinite(t) || t < 0 || t > s.t_end_s) {
      c.fail(field, t, "[0, t_end_s = " + format_number(s.t_end_s) + "] s",
             "an output time must lie within the run");
    } else if (t <= prev) {
      c.fail(field, t, "> " + format_number(prev) + " s", "output times must increase strictly");
    }
    prev = t;
  }
  return out;
}

}  // namespace segscale
