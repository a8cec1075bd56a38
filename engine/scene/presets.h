// The paper's cases (Table I) as ready scenes, at two scales:
//   paper: the cell and parameters of Tables I and II exactly (dt = 1e-6 s, kg/s-free damping
//          convention per MISSION.md section 8);
//   quick: a reduction that keeps the column height, drive, particles and so the I-range, but
//          halves the streamwise length, softens the springs 100x (still rigid grains) and
//          shortens the run, so that a case finishes in minutes on 2 cores.
#pragma once

#include <string>
#include <vector>

#include "engine/core/status.h"
#include "engine/scene/dem_scene.h"

namespace segscale {

struct NamedDescription {
  std::string name;
  std::string description;
};

// S1..S5, L1..L5, M1..M3 in Table I order.
const std::vector<NamedDescription>& dem_presets();
const std::vector<NamedDescription>& dem_scales();

Result<DemScene> dem_preset(const std::string& name, const std::string& scale);

}  // namespace segscale
