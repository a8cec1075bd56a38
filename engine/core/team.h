// A fixed team of threads that runs one job at a time for the thread that owns it: a DEM step
// over the particle ranges (pairs, body forces, kicks and drift: System::steps) runs as one
// job, a neighbour rebuild's passes as a few. Starting and ending a job costs 0.7 to 0.95 us
// with the two vCPUs on separate dies, against 3.1 to 3.3 us for an OpenMP parallel region on
// the same machine, and 0.50 to 0.71 us against 0.79 to 1.24 us on a day the two vCPUs handed
// a cache line over in 64 to 74 ns (2-core VMs, empty jobs: build/team_bench), in a
// two-thread step of the paper's sheared cell of about 200 us: the workers spin for a while
// after a job (the next one usually comes within microseconds), then sleep until woken.
//
// OMP_WAIT_POLICY keeps the meaning operators know from OpenMP: PASSIVE makes waiting
// threads sleep at once (for machines shared by several jobs, where a spinning thread takes a
// core another job needs); otherwise they spin for up to kSpinUs first, unless the team has
// more members than the process has CPUs (then they always sleep).
//
// Thread safety: run() is called by one thread at a time (the owner's); it returns when every
// member has finished the job, so the job's writes are then visible to the caller.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

namespace segscale::core {

class Team {
 public:
  // size members: the calling thread of run() is member 0, and size - 1 workers are started.
  // in_turn: no workers; run() calls the job for member 0, 1, ... one after another on the
  // caller (the same work split as size threads, on one: for checking that results depend
  // on the split alone, never on which thread ran what).
  explicit Team(int size, bool in_turn = false);
  ~Team();
  Team(const Team&) = delete;
  Team& operator=(const Team&) = delete;

  int size() const { return size_; }
  bool in_turn() const { return in_turn_; }
  bool spins() const { return spin_; }  // whether waiting threads spin before they sleep

  // Runs job(member) once for every member and returns when all have.
  template <class F>
  void run(F& job) {
    run([](void* ctx, int member) { (*static_cast<F*>(ctx))(member); }, &job);
  }

  // Where the members' time went, summed over the jobs since the team started (jobs run in
  // turn are not counted): wall_s of the jobs (from run() to its return), busy_s in the job
  // function (over all members). The rest of size() * wall_s is waiting: for a job to start,
  // for the last member to finish (a loop's imbalance), for the finish to be seen. Two clock
  // reads per member and job.
  struct Stats {
    long jobs = 0;
    double wall_s = 0, busy_s = 0;
    double idle_share(int size) const { return wall_s > 0 ? 1 - busy_s / (size * wall_s) : 0; }
  };
  Stats stats() const;

  // How long a waiting thread spins before it sleeps. libgomp spins for milliseconds too; a
  // DEM rebuild's serial parts take a few tenths of one between two jobs.
  static constexpr int kSpinUs = 1000;

 private:
  using Job = void (*)(void*, int);
  void run(Job job, void* ctx);
  void work(int member);

  int size_;
  bool in_turn_;
  bool spin_;  // false under OMP_WAIT_POLICY=PASSIVE or with more members than CPUs
  bool stop_ = false;
  // A new job is published by bumping epoch_ (release); workers count themselves into
  // done_. sleepers_ and owner_waits_ say whether a notify is needed at all, so that a job
  // whose threads are all spinning makes no system call. The job shares epoch_'s cache line:
  // a waiting worker gets both in one transfer, where on another line it read them one after
  // the other, each a transfer between the cores (with busy_ below: 1.4 us a job before).
  alignas(64) std::atomic<std::uint64_t> epoch_{0};
  Job job_ = nullptr;
  void* ctx_ = nullptr;
  alignas(64) std::atomic<int> done_{0};
  alignas(64) std::atomic<int> sleepers_{0};
  std::atomic<bool> owner_waits_{false};
  // Each member's time in jobs, summed by the member alone in its own line and read only by
  // stats(): read after every job, the workers' lines crossed between the cores each time.
  struct alignas(64) Busy {
    double s = 0;
  };
  std::vector<Busy> busy_;
  Stats stats_;  // jobs and wall_s; busy_s is summed from busy_ by stats()
  std::vector<std::thread> workers_;
};

}  // namespace segscale::core
