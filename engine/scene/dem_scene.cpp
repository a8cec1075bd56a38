#include "engine/scene/dem_scene.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "engine/scene/range_check.h"

namespace segscale {

const char* damping_name(Damping d) {
  return d == Damping::kAbsolute ? "absolute" : "per_effective_mass";
}

const char* intruder_name(Intruder i) {
  switch (i) {
    case Intruder::kNone:
      return "none";
    case Intruder::kSmall:
      return "small";
    case Intruder::kLarge:
      return "large";
  }
  return "none";
}

double DemScene::bulk_diameter_m() const {
  return intruder == Intruder::kSmall ? large_diameter_m : small_diameter_m;
}

double DemScene::intruder_diameter_m() const {
  switch (intruder) {
    case Intruder::kSmall:
      return small_diameter_m;
    case Intruder::kLarge:
      return large_diameter_m;
    case Intruder::kNone:
      return 0;
  }
  return 0;
}

double DemScene::largest_diameter_m() const {
  if (intruder == Intruder::kNone) return large_diameter_m * (1 + polydispersity);
  return std::max(bulk_diameter_m() * (1 + polydispersity), intruder_diameter_m());
}

double DemScene::smallest_diameter_m() const {
  if (intruder == Intruder::kNone) return small_diameter_m * (1 - polydispersity);
  return std::min(bulk_diameter_m() * (1 - polydispersity), intruder_diameter_m());
}

double mean_cube_factor(double p) {
  if (p <= 0) return 1.0;
  // (1/(2p)) * integral_{1-p}^{1+p} x^3 dx
  return (std::pow(1 + p, 4) - std::pow(1 - p, 4)) / (8 * p);
}

std::int64_t DemScene::estimated_particle_count() const {
  const double solids = fill_fraction * length_m * width_m * height_m;
  const double k = std::numbers::pi / 6 * mean_cube_factor(polydispersity);
  double n = 0;
  if (intruder == Intruder::kNone) {
    // small_fraction is the small species' share of the solids volume.
    const double vs = k * std::pow(small_diameter_m, 3), vl = k * std::pow(large_diameter_m, 3);
    n = solids * small_fraction / vs + solids * (1 - small_fraction) / vl;
  } else {
    n = solids / (k * std::pow(bulk_diameter_m(), 3)) + 1;
  }
  return std::isfinite(n) ? static_cast<std::int64_t>(std::llround(n)) : -1;
}

std::vector<Problem> validate(const DemScene& s) {
  std::vector<Problem> out;
  RangeChecker c(out);
  const double inf = INFINITY;
  c.positive("length_m", s.length_m, 1.0, "m");
  c.positive("width_m", s.width_m, 1.0, "m");
  c.positive("height_m", s.height_m, 1.0, "m");
  c.positive("small_diameter_m", s.small_diameter_m, 0.1, "m");
  c.positive("large_diameter_m", s.large_diameter_m, 0.1, "m");
  c.check("polydispersity", s.polydispersity, 0, Bound::kClosed, 1, Bound::kOpen);
  c.positive("density_kgm3", s.density_kgm3, 1e5, "kg/m^3");
  c.check("fill_fraction", s.fill_fraction, 0, Bound::kOpen, 0.74, Bound::kClosed);
  c.positive("kn_npm", s.kn_npm, 1e12, "N/m");
  c.non_negative("kt_npm", s.kt_npm, 1e12, "N/m");
  c.non_negative("gamma_n", s.gamma_n, 1e9, s.damping == Damping::kAbsolute ? "kg/s" : "1/s");
  c.non_negative("gamma_t", s.gamma_t, 1e9, s.damping == Damping::kAbsolute ? "kg/s" : "1/s");
  c.non_negative("friction", s.friction, 10, "");
  c.non_negative("u0_mps", s.u0_mps, 100, "m/s");
  c.non_negative("p0_pa", s.p0_pa, 1e8, "Pa");
  c.non_negative("gravity_mps2", s.gravity_mps2, 1000, "m/s^2");
  if (!s.dt_auto) c.positive("dt_s", s.dt_s, 1e-2, "s");
  if (!s.intruder_substeps_auto) {
    c.check("intruder_substeps", s.intruder_substeps, 1, Bound::kClosed, kMaxIntruderSubsteps,
            Bound::kClosed);
  }
  c.positive("duration_s", s.duration_s, 1e5, "s");
  c.non_negative("settle_s", s.settle_s, 1e5, "s");
  c.positive("sample_every_s", s.sample_every_s, inf, "s");
  c.positive("trajectory_every_s", s.trajectory_every_s, inf, "s");
  c.positive("bin_width_m", s.bin_width_m, 1.0, "m");
  if (s.intruder == Intruder::kNone) {
    c.check("small_fraction", s.small_fraction, 0, Bound::kClosed, 1, Bound::kClosed);
  }
  if (!out.empty()) return out;  // cross-field rules assume each field is sane

  if (s.small_diameter_m > s.large_diameter_m) {
    c.fail("small_diameter_m", s.small_diameter_m,
           "<= large_diameter_m = " + format_number(s.large_diameter_m) + " m",
           "the small species must not be larger than the large one");
  }
  if (std::isfinite(s.duration_s) && s.sample_every_s > s.duration_s) {
    c.fail("sample_every_s", s.sample_every_s,
           "<= duration_s = " + format_number(s.duration_s) + " s",
           "no sample would be taken during the run");
  }
  if (s.bin_width_m > s.height_m / 4) {
    c.fail("bin_width_m", s.bin_width_m,
           "<= height_m / 4 = " + format_number(s.height_m / 4) + " m",
           "a profile needs at least four bins");
  }
  if (!s.dt_auto && s.dt_s > s.sample_every_s) {
    c.fail("dt_s", s.dt_s, "<= sample_every_s = " + format_number(s.sample_every_s) + " s",
           "the time step must not exceed the sampling interval");
  }
  // Minimum image: every periodic side must exceed twice the largest contact distance, or a
  // particle would touch two images of the same neighbour.
  const double biggest = s.largest_diameter_m();
  const double partner =
      s.intruder == Intruder::kNone ? biggest : s.bulk_diameter_m() * (1 + s.polydispersity);
  const double min_side = biggest + partner;
  for (const auto& [name, side] : {std::pair{"length_m", s.length_m}, {"width_m", s.width_m}}) {
    if (side <= min_side) {
      c.fail(name, side, "> " + format_number(min_side) + " m",
             "a periodic side must exceed twice the largest contact distance "
             "(largest diameter plus its largest partner's) for the minimum-image rule");
    }
  }
  if (s.height_m < 8 * biggest) {
    c.fail("height_m", s.height_m, ">= " + format_number(8 * biggest) + " m",
           "the column must be at least 8 of its largest particles tall");
  }
  if (s.intruder != Intruder::kNone) {
    const double d = s.intruder_diameter_m();
    const double db = s.bulk_diameter_m();
    const double lo = (d / 2 + db) / s.height_m, hi = 1 - (d / 2 + db) / s.height_m;
    if (!(s.intruder_start_z_frac >= lo && s.intruder_start_z_frac <= hi)) {
      c.fail("intruder_start_z_frac", s.intruder_start_z_frac,
             "[" + format_number(lo) + ", " + format_number(hi) + "]",
             "the intruder (diameter " + format_number(d) +
                 " m) must fit between the walls with one bulk diameter to spare");
    }
  }
  const auto n = s.estimated_particle_count();
  if (n < 10 || n > kMaxParticles) {
    out.push_back({"fill_fraction", format_number(s.fill_fraction),
                   "a cell of 10 to " + std::to_string(kMaxParticles) + " particles",
                   "the cell would hold " + std::to_string(n) + " particles; allowed 10 to " +
                       std::to_string(kMaxParticles) +
                       " (change length_m, width_m, height_m, the diameters or fill_fraction)"});
  }
  return out;
}

}  // namespace segscale
