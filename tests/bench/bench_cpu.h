// Pinning the calling thread to one CPU, for the benchmarks that time two named CPUs against
// each other (team_bench, two_core_bench). Linux only, as those benchmarks are.
#pragma once

#include <pthread.h>
#include <sched.h>

namespace segscale::bench {

// False where the CPU cannot be had (fewer CPUs, or an affinity mask that excludes it).
inline bool pin_to(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof set, &set) == 0;
}

}  // namespace segscale::bench
