// Runs one continuum scene and estimates its own error: the solution on the scene's grid, a
// second solve on half the cells, and a Richardson estimate of the discretisation error of the
// centre of mass at each output time from the two (observed order assumed 2, the scheme's order
// where the profile is smooth; at sharp fronts minmod drops to 1 and the estimate is then
// conservative by a factor of 3). The time error is the solver's, controlled by rtol.
#pragma once

#include "engine/analysis/mixture.h"
#include "engine/continuum/segregation_model.h"

namespace segscale::server {

struct ContinuumJobResult {
  ContinuumScene scene;
  continuum::Solution solution;
  analysis::ConcentrationField field;   // 3 mm bins
  std::vector<double> com_small_err_m;  // Richardson estimate per output time
  double wall_s = 0, coarse_wall_s = 0;
};

Result<ContinuumJobResult> run_continuum_job(const ContinuumScene& scene, const CancelToken* cancel,
                                             const ProgressSink& progress);

}  // namespace segscale::server
