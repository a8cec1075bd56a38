// A small shear cell for fast tests: 10 x 10 x 20 mm of 1.5 mm grains (about 650), springs
// 100x softer than the paper's (dt auto, about 1e-5 s), short settling and shear.
#pragma once

#include "engine/scene/presets.h"

namespace segscale::testing {

inline DemScene small_cell(const char* preset = "L2") {
  DemScene s = dem_preset(preset, "quick").value();
  s.length_m = 0.010;
  s.width_m = 0.010;
  s.height_m = 0.020;
  s.settle_s = 0.15;
  s.duration_s = 0.02;
  s.sample_every_s = 0.005;
  s.trajectory_every_s = 0.001;
  return s;
}

}  // namespace segscale::testing
