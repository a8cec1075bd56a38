// A short L2 job end to end through the shared runner and the result JSON: every section the
// scene has is present and finite where the physics defines it; an unstable scene is refused.
#include "server/jobs/dem_job.h"

#include <gtest/gtest.h>

#include <cmath>

#include "api/json/result_json.h"
#include "tests/support/small_cell.h"

namespace segscale::server {
namespace {

TEST(DemJob, IntruderJobHasEverySectionWithFiniteValues) {
  auto s = testing::small_cell("L2");
  s.height_m = 0.03;
  s.duration_s = 0.4;
  s.sample_every_s = 0.01;
  auto r = run_dem_job(s, 2, nullptr, {});
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  const auto j = api::dem_summary_json(r.value());
  for (const char* k : {"run", "stability", "profiles", "intruder", "error"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_FALSE(j.contains("concentration"));
  EXPECT_GT(j["run"]["particle_steps_per_s"].get<double>(), 0);
  // Interior bins (away from the walls and the lid) have grains: every profile value finite,
  // pressure positive, shear rate non-negative.
  const auto& p = j["profiles"];
  const std::size_t nb = p["z_m"].size();
  ASSERT_GT(nb, 10u);
  for (std::size_t k = 2; k + 3 < nb; ++k) {
    for (const char* f : {"vx_mps", "shear_rate_per_s", "pressure_pa", "shear_stress_pa",
                          "solids_fraction", "inertial_number"}) {
      ASSERT_TRUE(p[f][k].is_number()) << f << " bin " << k;
      EXPECT_TRUE(std::isfinite(p[f][k].get<double>())) << f << " bin " << k;
    }
    EXPECT_GT(p["pressure_pa"][k].get<double>(), 0);
    EXPECT_GT(p["solids_fraction"][k].get<double>(), 0.3);
  }
  // The lid drags the top: streamwise speed rises towards it.
  EXPECT_GT(p["vx_mps"][nb - 4].get<double>(), p["vx_mps"][3].get<double>());
  EXPECT_GT(j["intruder"]["z_m"].size(), 100u);
  for (const auto& c : j["intruder"]["checkpoints"]) {
    EXPECT_TRUE(std::isfinite(c["w_seg_mps"].get<double>()));
    EXPECT_TRUE(c["inertial_number"].is_number());
  }
}

TEST(DemJob, MixtureJobHasConcentrationAndNoIntruder) {
  auto s = testing::small_cell("M2");
  auto r = run_dem_job(s, 1, nullptr, {});
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  const auto j = api::dem_summary_json(r.value());
  EXPECT_FALSE(j.contains("intruder"));
  ASSERT_TRUE(j.contains("concentration"));
  const auto& c = j["concentration"];
  ASSERT_GT(c["t_s"].size(), 0u);
  // phibar_s = 0.5 by volume: the column's mean small fraction is near one half.
  double sum = 0;
  int n = 0;
  for (const auto& v : c["phi_small"][0]) {
    if (v.is_number()) sum += v.get<double>(), ++n;
  }
  EXPECT_NEAR(sum / n, 0.5, 0.15);
  EXPECT_LT(c["com_small_m"][0].get<double>(), c["z_m"].back().get<double>());
}

TEST(DemJob, UnstableSceneIsRefusedWithTheReason) {
  auto s = testing::small_cell("S1");
  s.dt_auto = false;
  s.dt_s = 5e-5;
  auto r = run_dem_job(s, 1, nullptr, {});
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), Code::kUnstable);
  EXPECT_NE(r.status().message().find("tangential spring"), std::string::npos);
}

}  // namespace
}  // namespace segscale::server

#include <optional>

#include "storage/snapshot_file.h"

namespace segscale::server {
namespace {

// The reference run on one thread, snapshotting every 1000 steps, of which it keeps the first
// only on disk at path, as if the process had died right after writing it; saved counts them.
Result<DemJobResult> run_keeping_first_snapshot(const DemScene& s, const std::string& path,
                                                int& saved) {
  DemJobOptions opts;
  opts.snapshot_every_steps = 1000;
  opts.save_snapshot = [&](const dem::ShearCellState& st) {
    return saved++ == 0 ? storage::write_snapshot(path, st, "tag") : Status::ok();
  };
  return run_dem_job(s, 1, nullptr, {}, opts);
}

// The same scene continued on `threads` threads from the snapshot at path.
Result<DemJobResult> resume_from(const DemScene& s, const std::string& path, int threads) {
  auto state = storage::read_snapshot(path, "tag");
  if (!state.is_ok()) return state.status();
  DemJobOptions resume;
  resume.resume = &state.value();
  return run_dem_job(s, threads, nullptr, {}, resume);
}

TEST(DemJob, ResumesFromADiskSnapshotOnTheSameTrajectory) {
  auto s = testing::small_cell("L2");
  s.duration_s = 0.05;
  const std::string path = ::testing::TempDir() + "job_snapshot.bin";
  int saved = 0;
  auto full = run_keeping_first_snapshot(s, path, saved);
  ASSERT_TRUE(full.is_ok());
  ASSERT_GE(saved, 2);
  auto resumed = resume_from(s, path, 1);
  ASSERT_TRUE(resumed.is_ok()) << resumed.status().message();
  EXPECT_EQ(full.value().raw.intruder.back().z_m, resumed.value().raw.intruder.back().z_m);
  EXPECT_EQ(full.value().raw.samples.back().plane_fz_n,
            resumed.value().raw.samples.back().plane_fz_n);
  EXPECT_EQ(full.value().profile.pressure_pa, resumed.value().profile.pressure_pa);
}

// A dem job's results do not depend on its thread count, bit for bit (every sum in the step
// is added in the order one thread adds it: System::bounds_), preparation and sampling
// included; so a snapshot taken on one thread resumes on three on the same trajectory, and a
// campaign gives the same numbers on a laptop and on a many-core server.
TEST(DemJob, AnyThreadCountGivesTheSameResultsAndResumesAcrossThreadCounts) {
  auto s = testing::small_cell("L2");
  s.duration_s = 0.05;
  const std::string path = ::testing::TempDir() + "job_snapshot_threads.bin";
  int saved = 0;
  auto one = run_keeping_first_snapshot(s, path, saved);
  ASSERT_TRUE(one.is_ok()) << one.status().message();
  ASSERT_GE(saved, 2);
  auto two = run_dem_job(s, 2, nullptr, {}, {});
  ASSERT_TRUE(two.is_ok()) << two.status().message();
  auto resumed = resume_from(s, path, 3);
  ASSERT_TRUE(resumed.is_ok()) << resumed.status().message();
  for (const auto* r : {&two.value(), &resumed.value()}) {
    ASSERT_EQ(one.value().raw.samples.size(), r->raw.samples.size());
    ASSERT_EQ(one.value().raw.intruder.size(), r->raw.intruder.size());
    EXPECT_EQ(one.value().raw.intruder.back().z_m, r->raw.intruder.back().z_m);
    EXPECT_EQ(one.value().raw.samples.back().plane_fz_n, r->raw.samples.back().plane_fz_n);
    EXPECT_EQ(one.value().raw.samples.back().lid_z_m, r->raw.samples.back().lid_z_m);
    EXPECT_EQ(one.value().profile.pressure_pa, r->profile.pressure_pa);
    EXPECT_EQ(one.value().profile.vx_mps, r->profile.vx_mps);
  }
}

// What the daemon's shutdown (SIGTERM) does to a running dem job: its cancel token is set,
// the job stops within 200 steps and saves the state it reached, and the next start resumes
// from that snapshot. The resumed run must end on the uninterrupted run's trajectory, bit for
// bit (the snapshot holds every particle, the list with its histories and the outputs so
// far), and nothing before the stop may be lost or counted twice.
TEST(DemJob, StoppedMidShearResumesFromItsSnapshotOnTheSameTrajectory) {
  auto s = testing::small_cell("L2");
  s.duration_s = 0.05;
  auto full = run_dem_job(s, 1, nullptr, {}, {});
  ASSERT_TRUE(full.is_ok()) << full.status().message();

  CancelToken cancel{false};
  long long stopped_after = -1;
  ProgressSink progress = [&](const ProgressEvent& e) {
    if (e.phase == "shear" && e.step >= 2000 && !cancel.load()) cancel = true;
  };
  std::optional<dem::ShearCellState> kept;
  DemJobOptions opts;
  opts.save_snapshot = [&](const dem::ShearCellState& st) {
    kept = st, stopped_after = st.phase_step;
    return Status::ok();
  };
  auto stopped = run_dem_job(s, 1, &cancel, progress, opts);
  ASSERT_FALSE(stopped.is_ok());
  EXPECT_EQ(stopped.status().code(), Code::kCancelled);
  ASSERT_TRUE(kept.has_value()) << "no snapshot at the stop";
  EXPECT_GE(stopped_after, 2000);
  EXPECT_LE(stopped_after, 2200);  // cancellation is polled every 200 steps
  ASSERT_LT(stopped_after, full.value().steps);

  DemJobOptions resume;
  resume.resume = &*kept;
  auto resumed = run_dem_job(s, 1, nullptr, {}, resume);
  ASSERT_TRUE(resumed.is_ok()) << resumed.status().message();
  const auto &a = full.value().raw, &b = resumed.value().raw;
  ASSERT_EQ(a.samples.size(), b.samples.size());
  ASSERT_EQ(a.intruder.size(), b.intruder.size());
  EXPECT_EQ(a.intruder.back().z_m, b.intruder.back().z_m);
  EXPECT_EQ(a.samples.back().plane_fz_n, b.samples.back().plane_fz_n);
  EXPECT_EQ(a.samples.back().lid_z_m, b.samples.back().lid_z_m);
  EXPECT_EQ(full.value().profile.pressure_pa, resumed.value().profile.pressure_pa);
}

}  // namespace
}  // namespace segscale::server
