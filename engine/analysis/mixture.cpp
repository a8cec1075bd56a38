#include "engine/analysis/mixture.h"

#include <cmath>

namespace segscale::analysis {

double centre_of_mass(const std::vector<double>& z, const std::vector<double>& phi) {
  double num = 0, den = 0;
  for (std::size_t k = 0; k < z.size(); ++k) {
    if (!std::isfinite(phi[k])) continue;
    num += z[k] * phi[k], den += phi[k];
  }
  return den > 0 ? num / den : NAN;
}

double interface_height(const std::vector<double>& z, const std::vector<double>& phi) {
  double best = -1, where = NAN;
  for (std::size_t k = 0; k + 1 < z.size(); ++k) {
    if (!std::isfinite(phi[k]) || !std::isfinite(phi[k + 1])) continue;
    const double g = std::abs((phi[k + 1] - phi[k]) / (z[k + 1] - z[k]));
    if (g > best) best = g, where = 0.5 * (z[k] + z[k + 1]);
  }
  return where;
}

void add_diagnostics(ConcentrationField& f) {
  f.com_small_m.clear(), f.com_large_m.clear(), f.interface_m.clear();
  for (const auto& phi : f.phi_small) {
    std::vector<double> large(phi.size());
    for (std::size_t k = 0; k < phi.size(); ++k)
      large[k] = std::isfinite(phi[k]) ? 1 - phi[k] : NAN;
    f.com_small_m.push_back(centre_of_mass(f.z_m, phi));
    f.com_large_m.push_back(centre_of_mass(f.z_m, large));
    f.interface_m.push_back(interface_height(f.z_m, phi));
  }
}

ConcentrationField concentration_from_dem(const dem::DemOutputs& raw, int merge) {
  ConcentrationField f;
  if (raw.samples.empty() || raw.samples.front().volume_small_m3.empty()) return f;
  const double top = raw.samples.front().lid_z_m;
  const int coarse = int(std::floor(top / (raw.bin_width_m * merge)));
  for (int k = 0; k < coarse; ++k) f.z_m.push_back((k + 0.5) * raw.bin_width_m * merge);
  for (const auto& s : raw.samples) {
    std::vector<double> phi(coarse, NAN);
    for (int k = 0; k < coarse; ++k) {
      double vs = 0, va = 0;
      for (int m = 0; m < merge; ++m) {
        const std::size_t fine = std::size_t(k * merge + m);
        if (fine < s.volume_m3.size()) vs += s.volume_small_m3[fine], va += s.volume_m3[fine];
      }
      if (va > 0) phi[k] = vs / va;
    }
    f.t_s.push_back(s.t_s);
    f.phi_small.push_back(std::move(phi));
  }
  add_diagnostics(f);
  return f;
}

}  // namespace segscale::analysis
