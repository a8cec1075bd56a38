// Runs one dem scene from start to analysed result: stability gate, preparation, shear, and
// the per-run analysis (profiles, intruder checkpoints or mixture concentration), timing each
// phase. Shared by `segscale run` and the daemon's workers, so both produce the same result.
#pragma once

#include <functional>
#include <optional>

#include "engine/analysis/background_fit.h"
#include "engine/analysis/checkpoints.h"
#include "engine/analysis/mixture.h"
#include "engine/analysis/profiles.h"
#include "engine/dem/shear_cell.h"
#include "engine/scene/stability.h"

namespace segscale::server {

struct DemJobResult {
  DemScene scene;  // dt resolved
  StabilityReport stability;
  dem::DemOutputs raw;
  analysis::Profile profile;
  std::optional<analysis::ShearFit> shear_fit;  // over the bins away from the walls
  std::optional<analysis::SolidsFractionFit> solids_fraction_fit;
  std::optional<std::vector<analysis::Checkpoint>> checkpoints;  // intruder scenes
  std::optional<analysis::ConcentrationField> concentration;     // mixtures
  std::size_t particles = 0;
  long long steps = 0;
  int threads = 1;
  double prepare_wall_s = 0, shear_wall_s = 0;
};

// Crash safety: every snapshot_every_steps shear steps the runner hands the whole engine state
// to save_snapshot (the caller writes it to disk); given `resume`, a run continues from such a
// state instead of preparing anew, on the identical trajectory.
struct DemJobOptions {
  long long snapshot_every_steps = 0;
  std::function<Status(const dem::ShearCellState&)> save_snapshot;
  const dem::ShearCellState* resume = nullptr;
};

// kUnstable with the report's problems when the scene cannot be integrated; kFailed or
// kCancelled from the engine otherwise.
Result<DemJobResult> run_dem_job(const DemScene& scene, int threads, const CancelToken* cancel,
                                 const ProgressSink& progress, const DemJobOptions& options = {});

// The per-run analysis alone (also used on restored raw outputs).
void analyse_run(DemJobResult& r);

}  // namespace segscale::server
