// What starting and ending one parallel loop costs (not a test): empty jobs on a core::Team of
// two, and, where the compiler has OpenMP, empty `omp parallel` regions of two threads, the
// mechanism the team replaced in the DEM step (which runs three such loops a step). Then what
// a job is made of: one cache line handed from one CPU to another and back, with the two
// threads pinned to CPUs 0 and 1 (a job's start and end are a few such hand-offs, and so is
// every particle at a range boundary whose data one thread writes and the other reads).
//
//   team_bench [jobs]     prints microseconds per job for each, nanoseconds per hand-off
#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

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

bool pin_to(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof set, &set) == 0;
}

// One-way latency of a cache line written on CPU `a` and then read on CPU `b` (ping-pong of
// one counter: each side waits for the other's value, then writes the next).
double handoff_ns(int a, int b, long rounds) {
  alignas(64) static std::atomic<long> line{0};
  line.store(0);
  bool pinned_b = false;  // read after the join
  std::thread other([&] {
    pinned_b = pin_to(b);
    for (long i = 1; i < 2 * rounds; i += 2) {
      while (line.load(std::memory_order_acquire) != i) {
      }
      line.store(i + 1, std::memory_order_release);
    }
  });
  const bool pinned_a = pin_to(a);
  const auto t0 = std::chrono::steady_clock::now();
  for (long i = 0; i < 2 * rounds; i += 2) {
    while (line.load(std::memory_order_acquire) != i) {
    }
    line.store(i + 1, std::memory_order_release);
  }
  other.join();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return pinned_a && pinned_b ? 1e9 * s / double(2 * rounds) : -1;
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
  if (std::thread::hardware_concurrency() >= 2) {
    const double ns = handoff_ns(0, 1, jobs * 5L);
    if (ns > 0)
      std::printf("cache line CPU 0 -> CPU 1:   %.0f ns per hand-off (one way)\n", ns);
    else
      std::printf("cache line hand-off: CPUs 0 and 1 not both usable here\n");
  }
}
