#include "server/jobs/continuum_job.h"

#include <chrono>
#include <cmath>

namespace segscale::server {

Result<ContinuumJobResult> run_continuum_job(const ContinuumScene& scene, const CancelToken* cancel,
                                             const ProgressSink& progress) {
  using clock = std::chrono::steady_clock;
  ContinuumJobResult r;
  r.scene = scene;
  const auto t0 = clock::now();
  auto fine = continuum::solve(scene, cancel, progress);
  if (!fine.is_ok()) return fine.status();
  const auto t1 = clock::now();
  ContinuumScene coarse_scene = scene;
  coarse_scene.cells = std::max(4, scene.cells / 2);
  auto coarse = continuum::solve(coarse_scene, cancel, {});
  if (!coarse.is_ok()) return coarse.status();
  const auto t2 = clock::now();
  r.solution = std::move(fine).value();
  r.field = continuum::binned(r.solution, scene);
  const auto cf = continuum::binned(coarse.value(), coarse_scene);
  for (std::size_t k = 0; k < r.field.com_small_m.size(); ++k) {
    r.com_small_err_m.push_back(std::abs(r.field.com_small_m[k] - cf.com_small_m[k]) / 3.0);
  }
  r.wall_s = std::chrono::duration<double>(t1 - t0).count();
  r.coarse_wall_s = std::chrono::duration<double>(t2 - t1).count();
  return r;
}

}  // namespace segscale::server
