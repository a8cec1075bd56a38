// The daemon's job queue with a stand-in executor (no physics): jobs run and store their fits,
// dependencies hold dependants back and a failed one fails them with the reason, a shutdown
// leaves a running job `running` and the next start resumes it, a cancel on request ends as
// `cancelled`, identical scenes are deduplicated, and a full queue refuses.
#include "server/queue.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <string>
#include <thread>

namespace segscale::server {
namespace {

std::string fresh_dir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "queue-" + name + "-" + std::to_string(getpid());
  std::filesystem::remove_all(dir);
  return dir;
}

// Polls until pred() holds; false after `limit` (the queue's workers poll every 200 ms).
bool eventually(const std::function<bool()>& pred,
                std::chrono::milliseconds limit = std::chrono::seconds(20)) {
  const auto until = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < until) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return pred();
}

std::string state_of(JobQueue& q, const std::string& id) {
  auto j = q.get(id);
  return j.is_ok() ? j.value().state : "missing";
}

// Spins until the job's cancel token is set, as the engine's step loop polls it.
Status run_until_cancelled(const JobContext& ctx) {
  while (!ctx.cancel->load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return Status(Code::kCancelled, "cancelled");
}

TEST(JobQueue, RunsAJobAndStoresItsFitsAndFiles) {
  const std::string dir = fresh_dir("run");
  std::atomic<int> calls{0};
  JobQueue q({dir, 1, 10}, [&](const storage::JobRecord& job, JobContext& ctx) {
    ++calls;
    EXPECT_EQ(job.kind, "continuum");
    EXPECT_FALSE(ctx.resumed);
    EXPECT_TRUE(std::filesystem::is_directory(ctx.job_dir));
    ctx.fits.push_back({"", "power", 1.5, 0.1, 2.0, 0.2, 7});
    ctx.result_files.emplace_back("profiles", ctx.job_dir + "/p.h5");
    return Status::ok();
  });
  ASSERT_TRUE(q.start().is_ok());
  auto job = q.submit("continuum", R"({"a":1})", false);
  ASSERT_TRUE(job.is_ok());
  const std::string id = job.value().id;
  ASSERT_TRUE(eventually([&] { return state_of(q, id) == "succeeded"; })) << state_of(q, id);
  q.stop();
  EXPECT_EQ(calls.load(), 1);
  auto db = storage::Catalog::open(dir + "/catalog.sqlite");
  ASSERT_TRUE(db.is_ok());
  const auto fits = db.value().fits("power");
  ASSERT_EQ(fits.size(), 1u);
  EXPECT_EQ(fits[0].job_id, id);
  EXPECT_DOUBLE_EQ(fits[0].A, 1.5);
  EXPECT_EQ(fits[0].n_samples, 7);
  EXPECT_EQ(db.value().result_file(id, "profiles").value_or(""), q.job_dir(id) + "/p.h5");
  std::filesystem::remove_all(dir);
}

TEST(JobQueue, ADependantWaitsForItsDependency) {
  const std::string dir = fresh_dir("wait");
  std::atomic<bool> release{false};
  std::vector<std::string> order;
  std::mutex m;
  JobQueue q({dir, 2, 10}, [&](const storage::JobRecord& job, JobContext&) {
    {
      std::lock_guard lock(m);
      order.push_back(job.scene_json);
    }
    if (job.scene_json == R"({"first":1})") {
      while (!release.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return Status::ok();
  });
  ASSERT_TRUE(q.start().is_ok());
  const auto a = q.submit("dem", R"({"first":1})", false).value();
  const auto b = q.submit("dem", R"({"second":1})", false, nullptr, {a.id}).value();
  ASSERT_TRUE(eventually([&] { return state_of(q, a.id) == "running"; }));
  // Two workers, one free: it must not take the dependant while its dependency runs.
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  EXPECT_EQ(state_of(q, b.id), "queued");
  release = true;
  ASSERT_TRUE(eventually([&] { return state_of(q, b.id) == "succeeded"; })) << state_of(q, b.id);
  q.stop();
  ASSERT_EQ(order.size(), 2u);
  EXPECT_EQ(order[0], R"({"first":1})");
  EXPECT_EQ(order[1], R"({"second":1})");
  std::filesystem::remove_all(dir);
}

TEST(JobQueue, AFailedDependencyFailsItsDependantWithTheReason) {
  const std::string dir = fresh_dir("faildep");
  std::atomic<int> dependant_runs{0};
  JobQueue q({dir, 1, 10}, [&](const storage::JobRecord& job, JobContext&) {
    if (job.scene_json == R"({"bad":1})") return Status(Code::kFailed, "diverged at step 12");
    ++dependant_runs;
    return Status::ok();
  });
  ASSERT_TRUE(q.start().is_ok());
  const auto a = q.submit("dem", R"({"bad":1})", false).value();
  const auto b = q.submit("dem", R"({"after":1})", false, nullptr, {a.id}).value();
  ASSERT_TRUE(eventually([&] { return state_of(q, b.id) == "failed"; })) << state_of(q, b.id);
  q.stop();
  EXPECT_EQ(q.get(a.id).value().error, "diverged at step 12");
  EXPECT_EQ(q.get(b.id).value().error, "dependency " + a.id + " did not succeed");
  EXPECT_EQ(dependant_runs.load(), 0);
  std::filesystem::remove_all(dir);
}

TEST(JobQueue, ShutdownLeavesAJobRunningAndTheNextStartResumesIt) {
  const std::string dir = fresh_dir("resume");
  std::string id;
  {
    JobQueue q({dir, 1, 10}, [&](const storage::JobRecord&, JobContext& ctx) {
      return run_until_cancelled(ctx);
    });
    ASSERT_TRUE(q.start().is_ok());
    id = q.submit("dem", R"({"long":1})", false).value().id;
    ASSERT_TRUE(eventually([&] { return state_of(q, id) == "running"; }));
    q.stop();  // what the daemon does on SIGTERM
    EXPECT_EQ(state_of(q, id), "running");
  }
  std::atomic<bool> resumed{false};
  JobQueue q({dir, 1, 10}, [&](const storage::JobRecord&, JobContext& ctx) {
    resumed = ctx.resumed;
    return Status::ok();
  });
  ASSERT_TRUE(q.start().is_ok());
  ASSERT_TRUE(eventually([&] { return state_of(q, id) == "succeeded"; })) << state_of(q, id);
  q.stop();
  EXPECT_TRUE(resumed.load());
  auto db = storage::Catalog::open(dir + "/catalog.sqlite");
  ASSERT_TRUE(db.is_ok());
  const auto ev = db.value().events(id);
  EXPECT_NE(std::find(ev.begin(), ev.end(), "resumed"), ev.end());
  std::filesystem::remove_all(dir);
}

TEST(JobQueue, CancelOnRequestEndsCancelledAndAQueuedOneNeverRuns) {
  const std::string dir = fresh_dir("cancel");
  std::atomic<int> runs{0};
  JobQueue q({dir, 1, 10}, [&](const storage::JobRecord&, JobContext& ctx) {
    ++runs;
    return run_until_cancelled(ctx);
  });
  ASSERT_TRUE(q.start().is_ok());
  const auto a = q.submit("dem", R"({"a":1})", false).value();
  const auto b = q.submit("dem", R"({"b":1})", false).value();  // waits: one worker
  ASSERT_TRUE(eventually([&] { return state_of(q, a.id) == "running"; }));
  ASSERT_TRUE(q.cancel(b.id).is_ok());
  EXPECT_EQ(state_of(q, b.id), "cancelled");
  ASSERT_TRUE(q.cancel(a.id).is_ok());
  ASSERT_TRUE(eventually([&] { return state_of(q, a.id) == "cancelled"; })) << state_of(q, a.id);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));  // a worker poll or two
  q.stop();
  EXPECT_EQ(runs.load(), 1);
  EXPECT_EQ(q.get(a.id).value().error, "cancelled on request");
  std::filesystem::remove_all(dir);
}

TEST(JobQueue, IdenticalScenesAreOneJobUnlessForced) {
  const std::string dir = fresh_dir("dedup");
  JobQueue q({dir, 0, 10}, [](const storage::JobRecord&, JobContext&) { return Status::ok(); });
  ASSERT_TRUE(q.start().is_ok());  // no workers: everything stays queued
  bool existed = true;
  const auto a = q.submit("dem", R"({"x":1})", false, &existed).value();
  EXPECT_FALSE(existed);
  const auto again = q.submit("dem", R"({"x":1})", false, &existed).value();
  EXPECT_TRUE(existed);
  EXPECT_EQ(again.id, a.id);
  const auto forced = q.submit("dem", R"({"x":1})", true, &existed).value();
  EXPECT_FALSE(existed);
  EXPECT_NE(forced.id, a.id);
  q.stop();
  std::filesystem::remove_all(dir);
}

TEST(JobQueue, AFullQueueRefusesAndKeepsWhatItHolds) {
  const std::string dir = fresh_dir("full");
  JobQueue q({dir, 0, 2}, [](const storage::JobRecord&, JobContext&) { return Status::ok(); });
  ASSERT_TRUE(q.start().is_ok());
  EXPECT_EQ(q.free_places(), 2);
  ASSERT_TRUE(q.submit("dem", R"({"n":1})", false).is_ok());
  EXPECT_EQ(q.free_places(), 1);
  ASSERT_TRUE(q.submit("dem", R"({"n":2})", false).is_ok());
  EXPECT_TRUE(q.queue_full());
  EXPECT_EQ(q.free_places(), 0);
  auto third = q.submit("dem", R"({"n":3})", false);
  ASSERT_FALSE(third.is_ok());
  EXPECT_EQ(third.status().message(), "queue full");
  EXPECT_EQ(q.list("queued", 10, "").size(), 2u);
  q.stop();
  std::filesystem::remove_all(dir);
}

TEST(JobQueue, AnExecutorThatThrowsFailsItsJobNotTheDaemon) {
  const std::string dir = fresh_dir("throw");
  JobQueue q({dir, 1, 10}, [](const storage::JobRecord& job, JobContext&) -> Status {
    if (job.scene_json == R"({"boom":1})") throw std::runtime_error("boom");
    return Status::ok();
  });
  ASSERT_TRUE(q.start().is_ok());
  const auto a = q.submit("dem", R"({"boom":1})", false).value();
  const auto b = q.submit("dem", R"({"fine":1})", false).value();
  ASSERT_TRUE(eventually([&] { return state_of(q, b.id) == "succeeded"; })) << state_of(q, b.id);
  q.stop();
  EXPECT_EQ(state_of(q, a.id), "failed");
  EXPECT_EQ(q.get(a.id).value().error, "internal error: boom");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace segscale::server
