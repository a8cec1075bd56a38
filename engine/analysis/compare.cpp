#include "engine/analysis/compare.h"

#include <algorithm>
#include <cmath>

#include "engine/analysis/profiles.h"

namespace segscale::analysis {

Comparison compare(const ConcentrationField& dem, const ConcentrationField& cm,
                   const std::vector<double>& pz, const std::vector<double>& pI, double I_lo,
                   double I_hi, double min_dz) {
  Comparison c;
  const std::size_t nt = std::min(dem.t_s.size(), cm.t_s.size());
  const std::size_t nb = std::min(dem.z_m.size(), cm.z_m.size());
  if (nt == 0) return c;
  int in_band = 0, counted = 0;
  double sum = 0, sum2 = 0;
  for (std::size_t k = 0; k < nt; ++k) {
    const double dz_dem = dem.com_small_m[k] - dem.com_small_m[0];
    const double dz_cm = cm.com_small_m[k] - cm.com_small_m[0];
    if (std::abs(dz_dem) > min_dz) {
      const double e = (dz_dem - dz_cm) / dz_dem;
      c.t_s.push_back(dem.t_s[k]);
      c.eps.push_back(e);
      sum += e, sum2 += e * e;
    }
    std::vector<double> d(nb);
    for (std::size_t b = 0; b < nb; ++b) d[b] = cm.phi_small[k][b] - dem.phi_small[k][b];
    c.delta_phi.push_back(std::move(d));
    c.interface_dem_m.push_back(dem.interface_m[k]);
    c.interface_cm_m.push_back(cm.interface_m[k]);
    if (k > 0 && std::isfinite(dem.interface_m[k]) && !pz.empty()) {
      const double I = interpolate(pz, pI, dem.interface_m[k]);
      ++counted;
      in_band += (I >= I_lo && I <= I_hi);
    }
  }
  const double n = double(c.eps.size());
  if (n > 0) {
    c.eps_mean = sum / n;
    c.eps_std =
        n > 1 ? std::sqrt(std::max(0.0, (sum2 - n * c.eps_mean * c.eps_mean) / (n - 1))) : 0;
  } else {
    c.eps_mean = c.eps_std = NAN;
  }
  c.interface_in_band_fraction = counted ? double(in_band) / counted : NAN;
  return c;
}

}  // namespace segscale::analysis
