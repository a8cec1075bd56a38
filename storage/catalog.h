// The job catalogue: one SQLite database (WAL mode, foreign keys on, prepared statements
// only) holding jobs, campaigns and job dependencies, the index of result files, fit and
// validity rows queryable across jobs, and an events log. The schema carries a version;
// opening an older database migrates it in place, one step at a time, inside transactions.
//
// Thread safety: a Catalog is one connection and is not shared between threads; open one per
// thread (SQLite serialises writers; WAL lets readers run while a writer commits).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "engine/core/status.h"

struct sqlite3;

namespace segscale::storage {

inline constexpr int kSchemaVersion = 2;

struct JobRecord {
  std::string id;
  std::string kind;
  std::string scene_json;  // canonical form
  std::string scene_hash;  // SHA-256 of scene_json, hex
  std::string state = "queued";
  double progress = 0;
  double eta_s = -1;
  std::string created_at, started_at, finished_at;  // ISO 8601 UTC, "" when not yet
  std::string error;
  int attempts = 0;
  std::string campaign_id;
};

struct FitRow {
  std::string job_id, law;
  double A, A_err, B, B_err;
  int n_samples;
};

struct ValidityRow {
  std::string job_id, law;
  double I_lo, I_hi, tolerance;
};

class Catalog {
 public:
  // Opens (creating or migrating) the database at path.
  static Result<Catalog> open(const std::string& path);
  Catalog(Catalog&& o) noexcept;
  Catalog& operator=(Catalog&& o) noexcept;
  Catalog(const Catalog&) = delete;
  Catalog& operator=(const Catalog&) = delete;
  ~Catalog();

  int schema_version() const;

  Status insert_job(const JobRecord& job);
  Result<JobRecord> get_job(const std::string& id) const;
  // The newest job with this scene hash, if any (deduplication of identical submissions).
  std::optional<JobRecord> find_by_hash(const std::string& hash) const;
  // Jobs ordered by creation, optionally of one state, after `after_id` (a cursor), at most limit.
  std::vector<JobRecord> list_jobs(const std::string& state, int limit,
                                   const std::string& after_id) const;
  // How many jobs are in each state (a state with none is absent), and in one state: counted
  // by the database, without reading the jobs (their scenes) as list_jobs does.
  std::map<std::string, long long> count_by_state() const;
  long long count_jobs(const std::string& state) const;
  Status set_state(const std::string& id, const std::string& state, const std::string& error = "");
  Status set_progress(const std::string& id, double fraction, double eta_s);

  Status add_campaign(const std::string& id, const std::string& name, const std::string& spec_json);
  // The campaign's stored spec JSON (kNotFound if there is none).
  Result<std::string> campaign_spec(const std::string& id) const;
  Status add_dependency(const std::string& job_id, const std::string& depends_on);
  std::vector<std::string> dependencies(const std::string& job_id) const;

  Status add_result_file(const std::string& job_id, const std::string& kind,
                         const std::string& path);
  std::optional<std::string> result_file(const std::string& job_id, const std::string& kind) const;

  Status add_fit(const FitRow& row);
  Status add_validity(const ValidityRow& row);
  std::vector<FitRow> fits(const std::string& law) const;  // across jobs
  std::vector<ValidityRow> validity(const std::string& law) const;

  Status add_event(const std::string& job_id, const std::string& what);
  std::vector<std::string> events(const std::string& job_id) const;

  // Runs f inside one transaction (BEGIN IMMEDIATE ... COMMIT, rolled back if f fails).
  template <class F>
  Status transaction(F&& f) {
    if (auto st = exec("BEGIN IMMEDIATE"); !st.is_ok()) return st;
    Status st = f();
    if (!st.is_ok()) {
      (void)exec("ROLLBACK");
      return st;
    }
    return exec("COMMIT");
  }

  Status exec(const std::string& sql);

 private:
  explicit Catalog(sqlite3* db) : db_(db) {}
  Status migrate();
  sqlite3* db_ = nullptr;
};

// SHA-256 of the text, lower-case hex.
std::string sha256_hex(const std::string& text);
// Current UTC time as ISO 8601 with milliseconds.
std::string now_iso8601();

}  // namespace segscale::storage
