#include "engine/core/team.h"

#include <sched.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdlib>
#include <string>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace segscale::core {

namespace {

void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();  // lets the core's other hyperthread run, and eases the memory order machine
#endif
}

// The CPUs this process may run on (its affinity mask, as taskset or a container sets it).
int usable_cpus() {
#ifdef __linux__
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0) return CPU_COUNT(&set);
#endif
  return int(std::max(1u, std::thread::hardware_concurrency()));
}

bool passive_wait_policy() {
  const char* v = std::getenv("OMP_WAIT_POLICY");
  if (!v) return false;
  std::string s(v);
  for (auto& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s == "passive";
}

// Spins while pred() holds, up to kSpinUs; true when pred() stopped holding in that time.
template <class P>
bool spin_while(bool spin, P&& pred) {
  if (!spin) return !pred();
  const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(Team::kSpinUs);
  for (;;) {
    for (int k = 0; k < 64; ++k) {  // the clock is read once per 64 pauses, not every time
      if (!pred()) return true;
      cpu_relax();
    }
    if (std::chrono::steady_clock::now() >= until) return !pred();
  }
}

}  // namespace

Team::Team(int size, bool in_turn)
    : size_(size < 1 ? 1 : size),
      in_turn_(in_turn),
      // More members than CPUs: a spinning thread would hold the CPU that the one it waits
      // for needs (three threads on two CPUs ran 20x slower spinning), so all waits sleep.
      spin_(!passive_wait_policy() && size_ <= usable_cpus()),
      busy_(std::size_t(size_)) {
  if (in_turn_) return;
  workers_.reserve(std::size_t(size_ - 1));
  for (int q = 1; q < size_; ++q) workers_.emplace_back([this, q] { work(q); });
}

Team::~Team() {
  if (workers_.empty()) return;
  stop_ = true;  // published by the epoch's release below
  epoch_.fetch_add(1, std::memory_order_seq_cst);
  epoch_.notify_all();
  for (auto& w : workers_) w.join();
}

void Team::run(Job job, void* ctx) {
  if (in_turn_ || size_ == 1) {
    for (int q = 0; q < size_; ++q) job(ctx, q);
    return;
  }
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  job_ = job, ctx_ = ctx;
  done_.store(0, std::memory_order_relaxed);
  // seq_cst on both sides of each sleep (here and in work()): either the sleeper's count is
  // seen here and it is woken, or its wait sees the new epoch and does not sleep.
  epoch_.fetch_add(1, std::memory_order_seq_cst);
  if (sleepers_.load(std::memory_order_seq_cst) > 0) epoch_.notify_all();
  const auto b0 = Clock::now();
  job(ctx, 0);
  busy_[0].s += std::chrono::duration<double>(Clock::now() - b0).count();
  const int others = size_ - 1;
  auto pending = [&] { return done_.load(std::memory_order_acquire) != others; };
  if (!spin_while(spin_, pending)) {
    owner_waits_.store(true, std::memory_order_seq_cst);
    for (int d; (d = done_.load(std::memory_order_seq_cst)) != others;) done_.wait(d);
    owner_waits_.store(false, std::memory_order_relaxed);
  }
  ++stats_.jobs;
  stats_.wall_s += std::chrono::duration<double>(Clock::now() - t0).count();
}

Team::Stats Team::stats() const {
  // Between jobs (run() is the owner's, as is this): the workers' busy_ were written before
  // their done_ count, which run() read with acquire.
  Stats s = stats_;
  s.busy_s = 0;
  for (const auto& b : busy_) s.busy_s += b.s;
  return s;
}

void Team::work(int member) {
  std::uint64_t seen = 0;
  for (;;) {
    auto idle = [&] { return epoch_.load(std::memory_order_acquire) == seen; };
    if (!spin_while(spin_, idle)) {
      sleepers_.fetch_add(1, std::memory_order_seq_cst);
      epoch_.wait(seen, std::memory_order_seq_cst);
      sleepers_.fetch_sub(1, std::memory_order_relaxed);
    }
    seen = epoch_.load(std::memory_order_acquire);
    if (stop_) return;
    const auto b0 = std::chrono::steady_clock::now();
    job_(ctx_, member);
    busy_[std::size_t(member)].s +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - b0).count();
    done_.fetch_add(1, std::memory_order_seq_cst);
    if (owner_waits_.load(std::memory_order_seq_cst)) done_.notify_one();
  }
}

}  // namespace segscale::core
