// Engine snapshots on disk: the whole state of a shear cell (particles, neighbour list with
// contact history, lid, phase, recorded outputs) in a versioned binary file with a checksum,
// replaced atomically, so that a job interrupted at any moment resumes from its last complete
// snapshot on the identical trajectory.
#pragma once

#include <string>

#include "engine/dem/shear_cell.h"

namespace segscale::storage {

// `tag` (e.g. the scene hash) is stored and checked on reading, so a snapshot is never resumed
// under another scene.
Status write_snapshot(const std::string& path, const dem::ShearCellState& state,
                      const std::string& tag);
Result<dem::ShearCellState> read_snapshot(const std::string& path, const std::string& tag);

}  // namespace segscale::storage
