// The thread team under the DEM step: every member runs every job exactly once, a job's writes
// are visible to the caller when run() returns, and nothing is lost between jobs that follow
// each other within the spin window or after the workers have gone to sleep.
#include "engine/core/team.h"

#include <gtest/gtest.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <thread>
#include <vector>

using segscale::core::Team;

namespace {

// Runs `jobs` jobs in which member q adds q + 1 to its own plain (non-atomic) slot: the
// caller reads the slots after each run(), which is only right if run() waited for all.
void run_jobs(Team& team, int jobs, std::chrono::microseconds pause = {}) {
  const int n = team.size();
  std::vector<long> slot(std::size_t(n), 0);
  for (int k = 1; k <= jobs; ++k) {
    auto job = [&](int q) { slot[std::size_t(q)] += q + 1; };
    team.run(job);
    for (int q = 0; q < n; ++q) ASSERT_EQ(slot[std::size_t(q)], long(k) * (q + 1)) << "job " << k;
    if (pause.count() > 0) std::this_thread::sleep_for(pause);
  }
}

}  // namespace

TEST(Team, EveryMemberRunsEveryJobOnceWhileSpinning) {
  unsetenv("OMP_WAIT_POLICY");
  Team two(2);
  run_jobs(two, 20000);
  Team three(3);  // more threads than this machine's two cores: they sleep, never spin
  run_jobs(three, 500);
}

TEST(Team, EveryMemberRunsEveryJobOncePassive) {
  setenv("OMP_WAIT_POLICY", "passive", 1);  // every wait sleeps: the wake-ups are exercised
  Team team(2);
  run_jobs(team, 5000);
  unsetenv("OMP_WAIT_POLICY");
}

TEST(Team, WakesWorkersThatFellAsleep) {
  // Pauses well past the spin window: the workers sleep before every job.
  unsetenv("OMP_WAIT_POLICY");
  Team team(2);
  run_jobs(team, 20, std::chrono::microseconds(5 * Team::kSpinUs));
}

TEST(Team, MembersRunOnDistinctThreads) {
  Team team(3);
  std::vector<std::thread::id> who(3);
  auto job = [&](int q) { who[std::size_t(q)] = std::this_thread::get_id(); };
  team.run(job);
  EXPECT_EQ(who[0], std::this_thread::get_id());  // the caller is member 0
  EXPECT_NE(who[1], who[0]);
  EXPECT_NE(who[2], who[0]);
  EXPECT_NE(who[1], who[2]);
}

TEST(Team, InTurnRunsEveryMemberOnTheCallerInOrder) {
  Team team(3, /*in_turn=*/true);
  std::vector<int> order;
  std::vector<std::thread::id> who;
  auto job = [&](int q) {
    order.push_back(q);
    who.push_back(std::this_thread::get_id());
  };
  team.run(job);
  EXPECT_EQ(order, (std::vector<int>{0, 1, 2}));
  for (const auto& id : who) EXPECT_EQ(id, std::this_thread::get_id());
}

TEST(Team, NeverSpinsOnMoreThreadsThanCpus) {
  unsetenv("OMP_WAIT_POLICY");
  cpu_set_t set;
  ASSERT_EQ(sched_getaffinity(0, sizeof set, &set), 0);
  const int cpus = CPU_COUNT(&set);  // what this process may run on (taskset, a container)
  Team over(cpus + 1);
  EXPECT_FALSE(over.spins());
  run_jobs(over, 200);
  EXPECT_TRUE(Team(cpus).spins());
  setenv("OMP_WAIT_POLICY", "PASSIVE", 1);
  EXPECT_FALSE(Team(cpus).spins());
  unsetenv("OMP_WAIT_POLICY");
}

TEST(Team, OneMemberIsTheCallerAlone) {
  Team team(1);
  int calls = 0;
  auto job = [&](int q) { calls += q + 1; };
  team.run(job);
  EXPECT_EQ(calls, 1);
}

TEST(Team, StatsCountEveryMembersBusyTimeWithinTheJobsWallTime) {
  // Each member busy for at least 2 ms a job: the members' summed busy time is at least that
  // per member and job, and no more than size x the jobs' wall time (a member is busy only
  // inside a job, and a job's wall time spans every member's run of it). The summed busy
  // time is kept by each member in its own line and added up when asked.
  unsetenv("OMP_WAIT_POLICY");
  Team team(2);
  auto job = [](int) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(2);
    while (std::chrono::steady_clock::now() < until) {
    }
  };
  constexpr int kJobs = 5;
  for (int k = 0; k < kJobs; ++k) team.run(job);
  const auto s = team.stats();
  EXPECT_EQ(s.jobs, kJobs);
  EXPECT_GE(s.busy_s, 2 * kJobs * 2e-3);
  EXPECT_LE(s.busy_s, 2 * s.wall_s * (1 + 1e-9));
  EXPECT_GE(s.idle_share(2), 0.0);
  EXPECT_LT(s.idle_share(2), 1.0);
}
