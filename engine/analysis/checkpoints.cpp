#include "engine/analysis/checkpoints.h"

#include <cmath>

namespace segscale::analysis {

std::vector<std::pair<double, double>> checkpoint_crossings(const std::vector<double>& t,
                                                            const std::vector<double>& z,
                                                            double spacing, int dir) {
  std::vector<std::pair<double, double>> out;
  if (t.empty()) return out;
  out.emplace_back(t[0], z[0]);
  double next = z[0] + dir * spacing;
  for (std::size_t i = 1; i < t.size(); ++i) {
    // A fast step may pass several levels at once: record each, interpolated.
    while ((dir > 0 && z[i] >= next) || (dir < 0 && z[i] <= next)) {
      const double f = (next - z[i - 1]) / (z[i] - z[i - 1]);
      out.emplace_back(t[i - 1] + f * (t[i] - t[i - 1]), next);
      next += dir * spacing;
    }
  }
  return out;
}

std::vector<Checkpoint> segregation_velocities(const std::vector<double>& t,
                                               const std::vector<double>& z, const Profile& prof,
                                               const CheckpointOptions& opt) {
  std::vector<Checkpoint> out;
  const auto cross = checkpoint_crossings(t, z, opt.spacing_m, opt.direction);
  for (std::size_t n = 0; n + 1 < cross.size(); ++n) {
    const auto [t0, z0] = cross[n];
    const auto [t1, z1] = cross[n + 1];
    if (!(t1 > t0)) continue;
    Checkpoint c;
    c.z_mid_m = 0.5 * (z0 + z1);
    c.t_mid_s = 0.5 * (t0 + t1);
    const double zs = c.z_mid_m / opt.height_m;
    if (zs < opt.band_lo || zs > opt.band_hi) continue;
    c.w_seg_mps = (z1 - z0) / (t1 - t0);
    c.shear_rate_per_s = interpolate(prof.z_m, prof.shear_rate_per_s, c.z_mid_m);
    c.pressure_pa = interpolate(prof.z_m, prof.pressure_pa, c.z_mid_m);
    c.shear_stress_pa = interpolate(prof.z_m, prof.shear_stress_pa, c.z_mid_m);
    c.inertial_number = interpolate(prof.z_m, prof.inertial_number, c.z_mid_m);
    c.dbar_m = interpolate(prof.z_m, prof.dbar_m, c.z_mid_m);
    out.push_back(c);
  }
  return out;
}

}  // namespace segscale::analysis
