#include "engine/scene/presets.h"

#include <algorithm>
#include <cstdio>

namespace segscale {
namespace {

struct Case {
  const char* name;
  double ds_mm;
  double dl_mm;
  Intruder intruder;
  double phibar_s;  // mixtures only
};

// Table I of the paper.
constexpr Case kCases[] = {
    {"S1", 0.75, 1.50, Intruder::kSmall, 0},   {"S2", 0.80, 1.50, Intruder::kSmall, 0},
    {"S3", 0.90, 1.50, Intruder::kSmall, 0},   {"S4", 1.00, 1.50, Intruder::kSmall, 0},
    {"S5", 1.10, 1.50, Intruder::kSmall, 0},   {"L1", 1.50, 2.25, Intruder::kLarge, 0},
    {"L2", 1.50, 3.00, Intruder::kLarge, 0},   {"L3", 1.50, 4.00, Intruder::kLarge, 0},
    {"L4", 1.50, 5.00, Intruder::kLarge, 0},   {"L5", 1.50, 6.00, Intruder::kLarge, 0},
    {"M1", 1.50, 3.00, Intruder::kNone, 0.25}, {"M2", 1.50, 3.00, Intruder::kNone, 0.50},
    {"M3", 1.50, 3.00, Intruder::kNone, 0.75},
};

std::string describe(const Case& c) {
  const double r = c.dl_mm / c.ds_mm;
  char buf[160];
  if (c.intruder == Intruder::kSmall) {
    std::snprintf(buf, sizeof buf,
                  "small intruder %.2f mm in %.2f mm bulk, R = %.2f, starts at z* = 0.9, sinks",
                  c.ds_mm, c.dl_mm, r);
  } else if (c.intruder == Intruder::kLarge) {
    std::snprintf(buf, sizeof buf,
                  "large intruder %.2f mm in %.2f mm bulk, R = %.2f, starts at z* = 0.45 (quick: "
                  "0.8), rises",
                  c.dl_mm, c.ds_mm, r);
  } else {
    std::snprintf(buf, sizeof buf,
                  "mixture of %.2f and %.2f mm, R = %.2f, phibar_s = %.2f, initially mixed",
                  c.ds_mm, c.dl_mm, r, c.phibar_s);
  }
  return buf;
}

}  // namespace

const std::vector<NamedDescription>& dem_presets() {
  static const std::vector<NamedDescription> list = [] {
    std::vector<NamedDescription> v;
    for (const auto& c : kCases) v.push_back({c.name, describe(c)});
    return v;
  }();
  return list;
}

const std::vector<NamedDescription>& dem_scales() {
  static const std::vector<NamedDescription> list = {
      {"paper",
       "the paper's cell (30 x 10 x 75 mm), Table II parameters, dt = 1e-6 s, 10 s of shear"},
      {"quick",
       "12 x 10 x 75 mm cell, springs 100x softer (kn = 8.1e3 N/m), dt auto, 1.5 s of shear, "
       "large intruders start at z* = 0.8: same column height, drive and I-range, minutes on "
       "2 cores"},
  };
  return list;
}

Result<DemScene> dem_preset(const std::string& name, const std::string& scale) {
  const auto* c = std::find_if(std::begin(kCases), std::end(kCases),
                               [&](const Case& k) { return name == k.name; });
  if (c == std::end(kCases)) {
    return Status::invalid({{"preset", name, "S1..S5, L1..L5, M1..M3",
                             "unknown preset '" + name + "' (allowed: S1..S5, L1..L5, M1..M3)"}});
  }
  if (scale != "paper" && scale != "quick") {
    return Status::invalid({{"scale", scale, "paper, quick",
                             "unknown scale '" + scale + "' (allowed: paper, quick)"}});
  }
  DemScene s;  // defaults are Table II
  s.preset = name;
  s.scale = scale;
  s.small_diameter_m = c->ds_mm * 1e-3;
  s.large_diameter_m = c->dl_mm * 1e-3;
  s.intruder = c->intruder;
  s.small_fraction = c->intruder == Intruder::kNone ? c->phibar_s : 0;
  s.intruder_start_z_frac =
      c->intruder == Intruder::kSmall ? 0.9 : (c->intruder == Intruder::kLarge ? 0.45 : 0);
  if (scale == "quick") {
    // README "Presets and scales" says why each reduction keeps the physics asked about.
    s.length_m = 0.012;
    s.kn_npm = 8.1e3;
    s.kt_npm = 8.6e3;
    s.dt_auto = true;
    s.duration_s = 1.5;
    s.settle_s = 0.3;
    s.sample_every_s = 0.01;
    // From z* = 0.45 a large intruder needs of order 10 s to reach the fast upper band; from
    // 0.8 it crosses several checkpoints (I about 0.03 to 0.05) within the quick run.
    if (c->intruder == Intruder::kLarge) s.intruder_start_z_frac = 0.8;
  }
  return s;
}

}  // namespace segscale
