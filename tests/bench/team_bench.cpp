// What starting and ending one parallel loop costs (not a test): empty jobs on a core::Team of
// two, and, where the compiler has OpenMP, empty `omp parallel` regions of two threads, the
// mechanism the team replaced in the DEM step (which runs three such loops a step). Then what
// a job is made of: one cache line handed from one CPU to another and back, with the two
// threads pinned to CPUs 0 and 1 (a job's start and end are a few such hand-offs, and so is
// every particle at a range boundary whose data one thread writes and the other reads).
//
// Last, what the host itself lets two threads reach: jobs of a fixed amount of arithmetic
// (no memory traffic, nothing shared, each about as long as a two-thread DEM step of the
// paper's cell) on one thread pinned to each CPU, on the team of two (a join after every job,
// as the DEM step has), and on two threads running the same chunks with no join at all. A
// shared VM stops a vCPU now and then for tens to hundreds of microseconds; one thread loses
// that time once, a joined pair loses each thread's stalls on both, and an unjoined pair only
// on the one that stalled. So "joined" is the most any one-job-a-step design can reach here
// and "no join" what a step without a global join could (see the README's Performance).
//
//   team_bench [--jobs 200000] [--work-us 200] [--chunks 4000] [--rounds 3]
//     --jobs: empty jobs timed; --work-us: a fixed job's length; --chunks: fixed jobs a run;
//     --rounds: runs of each kind, in turn
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

#include "engine/core/team.h"
#include "tests/bench/bench_args.h"
#include "tests/bench/bench_cpu.h"
#ifdef _OPENMP
#include <omp.h>
#endif

namespace {

using segscale::bench::pin_to;

volatile int sink;

template <class F>
double us_per_job(int jobs, F&& one) {
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < jobs; ++k) one();
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() /
         jobs;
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
  // The calling thread is pinned for the measurement and let go after it: threads started
  // later inherit its mask (the fixed jobs below ran on one CPU that way).
  cpu_set_t before;
  const bool saved = pthread_getaffinity_np(pthread_self(), sizeof before, &before) == 0;
  const bool pinned_a = pin_to(a);
  const auto t0 = std::chrono::steady_clock::now();
  for (long i = 0; i < 2 * rounds; i += 2) {
    while (line.load(std::memory_order_acquire) != i) {
    }
    line.store(i + 1, std::memory_order_release);
  }
  other.join();
  if (saved) pthread_setaffinity_np(pthread_self(), sizeof before, &before);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return pinned_a && pinned_b ? 1e9 * s / double(2 * rounds) : -1;
}

// A fixed amount of arithmetic: a dependent chain of multiply-adds, `iters` long, whose
// result is kept so that the compiler cannot drop it. It touches no memory, so its time
// changes only when the CPU stops running it (or changes speed).
double chain(long iters, double x) {
  for (long k = 0; k < iters; ++k) x = x * 1.0000001 + 1e-9;
  return x;
}
volatile double chain_sink;

double now_us() {
  return std::chrono::duration<double, std::micro>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Iterations of chain() that take about `us` microseconds on this CPU: from the fastest of
// three runs of 20 ms or more (a single run read a stall, or the clock still ramping up, as a
// slower CPU, and the jobs came out a fifth shorter than asked).
long calibrate(double us) {
  long iters = 1 << 16;
  double t = 0;
  for (;; iters *= 2) {
    const double t0 = now_us();
    chain_sink = chain(iters, chain_sink);
    if ((t = now_us() - t0) > 20000) break;
  }
  for (int r = 0; r < 2; ++r) {
    const double t0 = now_us();
    chain_sink = chain(iters, chain_sink);
    t = std::min(t, now_us() - t0);
  }
  return std::max(1L, long(double(iters) * us / t));
}

// One thread pinned to `cpu`, `chunks` jobs back to back: their total time and each job's.
struct Alone {
  double total_us = 0;
  std::vector<double> job_us;
};
Alone alone_on(int cpu, long iters, int chunks) {
  Alone a;
  std::thread t([&] {
    pin_to(cpu);
    a.job_us.resize(std::size_t(chunks));
    double x = 1;
    const double t0 = now_us();
    for (int k = 0; k < chunks; ++k) {
      const double s = now_us();
      x = chain(iters, x);
      a.job_us[std::size_t(k)] = now_us() - s;
    }
    a.total_us = now_us() - t0;
    chain_sink = x;
  });
  t.join();
  return a;
}

// Two threads, not pinned (as the DEM's team), each running `chunks` jobs with no join
// between them: the time until both are done.
double unjoined_us(long iters, int chunks) {
  std::atomic<int> ready{0};
  double x[2] = {1, 1};
  auto run = [&](int m) {
    ready.fetch_add(1);
    while (ready.load() < 2) {
    }
    for (int k = 0; k < chunks; ++k) x[m] = chain(iters, x[m]);
  };
  const double t0 = now_us();
  std::thread other(run, 1);
  run(0);
  other.join();
  chain_sink = x[0] + x[1];
  return now_us() - t0;
}

// The middle value, or the mean of the middle two (as the benchmark scripts' median).
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The host's stalls in one thread's jobs: the share of jobs 10 % or more over the median job,
// and the share of the time they took beyond it.
void stall_shares(const Alone& a, double& slow_share, double& excess_share) {
  const double m = median(a.job_us);
  double excess = 0;
  int slow = 0;
  for (const double t : a.job_us) {
    if (t > 1.1 * m) ++slow, excess += t - m;
  }
  slow_share = double(slow) / double(a.job_us.size());
  excess_share = excess / a.total_us;
}

// The fixed jobs, `rounds` times each kind in turn: per round and as medians, each kind's
// rate against one thread (the faster CPU's, as tests/bench/dem_threads.sh reads it).
void fixed_jobs(double work_us, int chunks, int rounds) {
  const long iters = calibrate(work_us);
  std::printf(
      "\nfixed jobs of %.0f us (%ld multiply-adds), %d a run; rates against the faster "
      "CPU alone:\n",
      work_us, iters, chunks);
  std::printf("%-6s %-9s %-9s %-13s %-13s %-9s %s\n", "round", "cpu0 us", "cpu1 us", "stalls cpu0",
              "stalls cpu1", "joined", "no join");
  segscale::core::Team team(2);
  double x[2] = {1, 1};
  auto job = [&](int q) { x[q] = chain(iters, x[q]); };
  team.run(job);
  std::vector<double> joined, free;
  for (int r = 0; r < rounds; ++r) {
    const Alone a0 = alone_on(0, iters, chunks), a1 = alone_on(1, iters, chunks);
    const double t2 = us_per_job(chunks, [&] { team.run(job); }) * chunks;
    const double tf = unjoined_us(iters, chunks);
    const double t1 = std::min(a0.total_us, a1.total_us);
    double s0, e0, s1, e1;
    stall_shares(a0, s0, e0), stall_shares(a1, s1, e1);
    joined.push_back(2 * t1 / t2), free.push_back(2 * t1 / tf);
    std::printf("%-6d %-9.1f %-9.1f %4.1f%% %4.2f%%  %4.1f%% %4.2f%%  %-9.3f %.3f\n", r + 1,
                a0.total_us / chunks, a1.total_us / chunks, 100 * s0, 100 * e0, 100 * s1, 100 * e1,
                joined.back(), free.back());
  }
  chain_sink = x[0] + x[1];
  std::printf("median: two threads joined after every job %.3fx one thread, with no join %.3fx\n",
              median(joined), median(free));
  std::printf("(stalls: jobs 10 %% or more over the median, and the time beyond it, as shares)\n");
}

}  // namespace

int main(int argc, char** argv) {
  segscale::bench::Args args(
      "team_bench",
      "usage: team_bench [--jobs 200000] [--work-us 200] [--chunks 4000] [--rounds 3]\n",
      {"--jobs", "--work-us", "--chunks", "--rounds"});
  if (int rc = 0; !args.parse(argc, argv, rc)) return rc;
  int jobs = 200000, chunks = 4000, rounds = 3;
  double work_us = 200;
  if (!args.number("--jobs", jobs, 1) || !args.number("--work-us", work_us, 1.0, 1e5) ||
      !args.number("--chunks", chunks, 1) || !args.number("--rounds", rounds, 1))
    return 2;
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
    // At least 100,000 round trips (a few tens of ms), whatever --jobs: with --jobs 1 the
    // figure came from 5, whose start-up dominated it.
    const double ns = handoff_ns(0, 1, std::max(jobs * 5L, 100000L));
    if (ns > 0)
      std::printf("cache line CPU 0 -> CPU 1:   %.0f ns per hand-off (one way)\n", ns);
    else
      std::printf("cache line hand-off: CPUs 0 and 1 not both usable here\n");
  }
  // The fixed jobs pin one thread to CPU 0 and one to CPU 1: both must be in this process's
  // mask (under `taskset -c 0` the "two threads" would share one CPU).
  cpu_set_t mask;
  if (sched_getaffinity(0, sizeof mask, &mask) == 0 && CPU_ISSET(0, &mask) && CPU_ISSET(1, &mask))
    fixed_jobs(work_us, chunks, rounds);
  else
    std::printf(
        "\nfixed jobs: not run (they need CPUs 0 and 1, and this process may not use both)\n");
}
