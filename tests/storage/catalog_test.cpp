// The SQLite catalogue: jobs and their life cycle, deduplication by scene hash, pagination,
// dependencies, counts by state, fits and validity across jobs, events, migration from schema
// version 1, and readers running while a writer commits.
#include "storage/catalog.h"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <atomic>
#include <filesystem>
#include <thread>

namespace segscale::storage {
namespace {

std::string fresh_db(const std::string& name) {
  const std::string p = ::testing::TempDir() + name + ".sqlite";
  for (const char* ext : {"", "-wal", "-shm"}) std::filesystem::remove(p + ext);
  return p;
}

JobRecord job(const std::string& id, const std::string& scene = "{}") {
  JobRecord j;
  j.id = id;
  j.kind = "dem";
  j.scene_json = scene;
  j.scene_hash = sha256_hex(scene);
  return j;
}

TEST(Catalog, JobLifeCycle) {
  auto c = Catalog::open(fresh_db("life")).value();
  EXPECT_EQ(c.schema_version(), kSchemaVersion);
  ASSERT_TRUE(c.insert_job(job("a")).is_ok());
  EXPECT_FALSE(c.insert_job(job("a")).is_ok());  // ids are unique
  ASSERT_TRUE(c.set_state("a", "running").is_ok());
  ASSERT_TRUE(c.set_progress("a", 0.5, 12).is_ok());
  auto r = c.get_job("a").value();
  EXPECT_EQ(r.state, "running");
  EXPECT_EQ(r.attempts, 1);
  EXPECT_FALSE(r.started_at.empty());
  EXPECT_DOUBLE_EQ(r.progress, 0.5);
  ASSERT_TRUE(c.set_state("a", "failed", "numerical blow-up").is_ok());
  r = c.get_job("a").value();
  EXPECT_EQ(r.error, "numerical blow-up");
  EXPECT_FALSE(r.finished_at.empty());
  EXPECT_FALSE(c.set_state("a", "exploded").is_ok());  // CHECK constraint on states
  EXPECT_EQ(c.get_job("zzz").status().code(), Code::kNotFound);
}

TEST(Catalog, DeduplicationPaginationDependenciesEvents) {
  auto c = Catalog::open(fresh_db("dedup")).value();
  for (int i = 0; i < 25; ++i)
    ASSERT_TRUE(
        c.insert_job(job("j" + std::to_string(100 + i), "{\"i\":" + std::to_string(i) + "}"))
            .is_ok());
  EXPECT_EQ(c.find_by_hash(sha256_hex("{\"i\":7}"))->id, "j107");
  EXPECT_FALSE(c.find_by_hash(sha256_hex("{\"i\":99}")).has_value());
  auto page1 = c.list_jobs("", 10, "");
  ASSERT_EQ(page1.size(), 10u);
  auto page3 = c.list_jobs("", 10, c.list_jobs("", 10, page1.back().id).back().id);
  EXPECT_EQ(page3.size(), 5u);
  EXPECT_EQ(c.list_jobs("running", 10, "").size(), 0u);
  ASSERT_TRUE(c.add_dependency("j110", "j100").is_ok());
  ASSERT_TRUE(c.add_dependency("j110", "j101").is_ok());
  EXPECT_EQ(c.dependencies("j110"), (std::vector<std::string>{"j100", "j101"}));
  EXPECT_FALSE(c.add_dependency("j110", "nope").is_ok());  // foreign keys are on
  ASSERT_TRUE(c.add_event("j100", "queued").is_ok());
  ASSERT_TRUE(c.add_event("j100", "started").is_ok());
  EXPECT_EQ(c.events("j100"), (std::vector<std::string>{"queued", "started"}));
}

TEST(Catalog, CountsJobsByStateWithoutListingThem) {
  auto c = Catalog::open(fresh_db("counts")).value();
  EXPECT_TRUE(c.count_by_state().empty());
  EXPECT_EQ(c.count_jobs("queued"), 0);
  for (int i = 0; i < 7; ++i) ASSERT_TRUE(c.insert_job(job("q" + std::to_string(i))).is_ok());
  ASSERT_TRUE(c.set_state("q0", "running").is_ok());
  ASSERT_TRUE(c.set_state("q1", "failed", "why").is_ok());
  ASSERT_TRUE(c.set_state("q2", "failed", "why").is_ok());
  const auto n = c.count_by_state();
  EXPECT_EQ(n.size(), 3u);  // no succeeded or cancelled jobs: absent
  EXPECT_EQ(n.at("queued"), 4);
  EXPECT_EQ(n.at("running"), 1);
  EXPECT_EQ(n.at("failed"), 2);
  // The same as counting the lists.
  for (const char* st : {"queued", "running", "failed", "succeeded"})
    EXPECT_EQ(c.count_jobs(st), (long long)c.list_jobs(st, 100, "").size()) << st;
}

TEST(Catalog, FitsAndValidityQueryAcrossJobs) {
  auto c = Catalog::open(fresh_db("fits")).value();
  ASSERT_TRUE(c.insert_job(job("an1")).is_ok());
  ASSERT_TRUE(c.insert_job(job("an2", "{\"x\":1}")).is_ok());
  ASSERT_TRUE(c.add_fit({"an1", "pressure", 7.7, 0.3, 0.19, 0.05, 120}).is_ok());
  ASSERT_TRUE(c.add_fit({"an2", "pressure", 7.9, 0.2, 0.2, 0.04, 200}).is_ok());
  ASSERT_TRUE(c.add_fit({"an2", "inertial", 1.1, 0.03, 0.18, 0.04, 200}).is_ok());
  ASSERT_TRUE(c.add_validity({"an2", "pressure", 0.01, 0.1, 0.3}).is_ok());
  EXPECT_EQ(c.fits("pressure").size(), 2u);
  EXPECT_EQ(c.fits("inertial").size(), 1u);
  EXPECT_DOUBLE_EQ(c.validity("pressure").at(0).I_hi, 0.1);
  ASSERT_TRUE(c.add_result_file("an1", "h5", "/data/an1/result.h5").is_ok());
  EXPECT_EQ(*c.result_file("an1", "h5"), "/data/an1/result.h5");
}

TEST(Catalog, MigratesAVersionOneDatabase) {
  const auto path = fresh_db("v1");
  {
    // A database as segscale's schema version 1 left it.
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    const char* v1 = R"sql(
      CREATE TABLE campaigns (id TEXT PRIMARY KEY, name TEXT NOT NULL, spec_json TEXT NOT NULL, created_at TEXT NOT NULL);
      CREATE TABLE jobs (id TEXT PRIMARY KEY, kind TEXT NOT NULL, scene_json TEXT NOT NULL, scene_hash TEXT NOT NULL,
        state TEXT NOT NULL CHECK (state IN ('queued','running','succeeded','failed','cancelled')),
        progress REAL NOT NULL DEFAULT 0, eta_s REAL NOT NULL DEFAULT -1, created_at TEXT NOT NULL,
        started_at TEXT NOT NULL DEFAULT '', finished_at TEXT NOT NULL DEFAULT '', error TEXT NOT NULL DEFAULT '',
        campaign_id TEXT REFERENCES campaigns(id));
      CREATE INDEX jobs_by_hash ON jobs(scene_hash);
      CREATE INDEX jobs_by_state ON jobs(state, created_at);
      CREATE TABLE job_deps (job_id TEXT NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
        depends_on TEXT NOT NULL REFERENCES jobs(id), PRIMARY KEY (job_id, depends_on));
      CREATE TABLE events (seq INTEGER PRIMARY KEY AUTOINCREMENT, job_id TEXT NOT NULL REFERENCES jobs(id),
        at TEXT NOT NULL, what TEXT NOT NULL);
      INSERT INTO jobs (id, kind, scene_json, scene_hash, state, created_at)
        VALUES ('old', 'dem', '{"kind":"dem"}', 'h', 'succeeded', '2026-01-01T00:00:00.000Z');
      PRAGMA user_version = 1;)sql";
    ASSERT_EQ(sqlite3_exec(db, v1, nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  auto c = Catalog::open(path).value();
  EXPECT_EQ(c.schema_version(), 2);
  const auto old = c.get_job("old").value();
  EXPECT_EQ(old.state, "succeeded");
  EXPECT_EQ(old.attempts, 0);  // the column added by migration 2, with its default
  EXPECT_TRUE(c.add_fit({"old", "pressure", 1, 0, 0, 0, 1}).is_ok());  // new tables exist
}

TEST(Catalog, ReadersProceedWhileAWriterCommits) {
  const auto path = fresh_db("concurrent");
  { ASSERT_TRUE(Catalog::open(path).is_ok()); }
  std::atomic<bool> done{false};
  std::atomic<int> read_errors{0}, reads{0};
  auto reader = [&] {
    auto c = Catalog::open(path).value();
    std::size_t last = 0;
    while (!done) {
      const auto n = c.list_jobs("", 100000, "").size();
      if (n < last) ++read_errors;  // a committed job never disappears
      last = n;
      ++reads;
    }
  };
  std::thread r1(reader), r2(reader);
  {
    auto w = Catalog::open(path).value();
    for (int i = 0; i < 200; ++i) {
      const std::string id = "w" + std::to_string(1000 + i);
      ASSERT_TRUE(w.transaction([&] {
                     if (auto st = w.insert_job(job(id, id)); !st.is_ok()) return st;
                     return w.add_event(id, "queued");
                   }).is_ok());
    }
  }
  done = true;
  r1.join();
  r2.join();
  EXPECT_EQ(read_errors.load(), 0);
  EXPECT_GT(reads.load(), 2);
  EXPECT_EQ(Catalog::open(path).value().list_jobs("", 1000, "").size(), 200u);
}

TEST(Catalog, Sha256OfKnownText) {
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

}  // namespace
}  // namespace segscale::storage
