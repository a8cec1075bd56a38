// What starting and ending one parallel loop costs (not a test): empty jobs on a core::Team of
// two, and, where the compiler has OpenMP, empty `omp parallel` regions of two threads, the
// mechanism the team replaced in the DEM step (which runs three such loops a step).
//
//   team_bench [jobs]     prints microseconds per job for each
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include "engine/core/team.h"
#ifdef _OPENMP
#include <omp.h>
#endif

namespace {

volatile int sink;

template <class F>
double us_per_job(int jobs, F&& one) {
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < jobs; ++k) one();
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() /
         jobs;
}

}  // namespace

int main(int argc, char** argv) {
  const int jobs = argc > 1 ? std::atoi(argv[1]) : 200000;
  segscale::core::Team team(2);
  auto job = [](int q) { sink = q; };
  team.run(job);  // the worker started
  std::printf("core::Team, 2 members:      %.3f us per job\n",
              us_per_job(jobs, [&] { team.run(job); }));
#ifdef _OPENMP
  std::printf("omp parallel, 2 threads:    %.3f us per region\n", us_per_job(jobs, [] {
#pragma omp parallel num_threads(2)
                sink = omp_get_thread_num();
              }));
#else
  std::printf("omp parallel: not built (no OpenMP)\n");
#endif
}
