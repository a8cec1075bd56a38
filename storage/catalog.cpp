#include "storage/catalog.h"

#include <openssl/evp.h>
#include <sqlite3.h>

#include <chrono>
#include <cstdio>
#include <ctime>

namespace segscale::storage {
namespace {

// Schema history. Each step moves the database from version i to i + 1; a database is never
// rebuilt, so data written by an older segscale survives an upgrade.
const char* const kMigrations[] = {
    // 0 -> 1: jobs, campaigns, dependencies, events.
    R"sql(
    CREATE TABLE campaigns (
      id TEXT PRIMARY KEY, name TEXT NOT NULL, spec_json TEXT NOT NULL, created_at TEXT NOT NULL);
    CREATE TABLE jobs (
      id TEXT PRIMARY KEY, kind TEXT NOT NULL, scene_json TEXT NOT NULL, scene_hash TEXT NOT NULL,
      state TEXT NOT NULL CHECK (state IN ('queued','running','succeeded','failed','cancelled')),
      progress REAL NOT NULL DEFAULT 0, eta_s REAL NOT NULL DEFAULT -1,
      created_at TEXT NOT NULL, started_at TEXT NOT NULL DEFAULT '', finished_at TEXT NOT NULL DEFAULT '',
      error TEXT NOT NULL DEFAULT '',
      campaign_id TEXT REFERENCES campaigns(id));
    CREATE INDEX jobs_by_hash ON jobs(scene_hash);
    CREATE INDEX jobs_by_state ON jobs(state, created_at);
    CREATE TABLE job_deps (
      job_id TEXT NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
      depends_on TEXT NOT NULL REFERENCES jobs(id),
      PRIMARY KEY (job_id, depends_on));
    CREATE TABLE events (
      seq INTEGER PRIMARY KEY AUTOINCREMENT, job_id TEXT NOT NULL REFERENCES jobs(id),
      at TEXT NOT NULL, what TEXT NOT NULL);
    )sql",
    // 1 -> 2: attempts, result-file index, fit and validity rows.
    R"sql(
    ALTER TABLE jobs ADD COLUMN attempts INTEGER NOT NULL DEFAULT 0;
    CREATE TABLE result_files (
      job_id TEXT NOT NULL REFERENCES jobs(id), kind TEXT NOT NULL, path TEXT NOT NULL,
      PRIMARY KEY (job_id, kind));
    CREATE TABLE fits (
      job_id TEXT NOT NULL REFERENCES jobs(id), law TEXT NOT NULL,
      A REAL, A_err REAL, B REAL, B_err REAL, n_samples INTEGER,
      PRIMARY KEY (job_id, law));
    CREATE TABLE validity (
      job_id TEXT NOT NULL REFERENCES jobs(id), law TEXT NOT NULL,
      I_lo REAL, I_hi REAL, tolerance REAL,
      PRIMARY KEY (job_id, law));
    )sql",
};

// A prepared statement, finalised on scope exit.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    rc_ = sqlite3_prepare_v2(db, sql, -1, &s_, nullptr);
  }
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  bool ok() const { return rc_ == SQLITE_OK; }
  Stmt& bind(int i, const std::string& v) {
    sqlite3_bind_text(s_, i, v.c_str(), int(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& bind(int i, double v) {
    sqlite3_bind_double(s_, i, v);
    return *this;
  }
  Stmt& bind_int(int i, long long v) {
    sqlite3_bind_int64(s_, i, v);
    return *this;
  }
  Stmt& bind_null(int i) {
    sqlite3_bind_null(s_, i);
    return *this;
  }
  int step() { return sqlite3_step(s_); }
  std::string text(int c) const {
    const auto* p = sqlite3_column_text(s_, c);
    return p ? reinterpret_cast<const char*>(p) : "";
  }
  double real(int c) const { return sqlite3_column_double(s_, c); }
  long long integer(int c) const { return sqlite3_column_int64(s_, c); }
  Status done(const char* what) {
    const int rc = step();
    if (rc == SQLITE_DONE) return Status::ok();
    return Status(Code::kFailed, std::string(what) + ": " + sqlite3_errmsg(db_));
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* s_ = nullptr;
  int rc_;
};

constexpr const char* kJobColumns =
    "id, kind, scene_json, scene_hash, state, progress, eta_s, created_at, started_at, "
    "finished_at, error, attempts, IFNULL(campaign_id, '')";

JobRecord read_job(const Stmt& s) {
  JobRecord j;
  j.id = s.text(0), j.kind = s.text(1), j.scene_json = s.text(2), j.scene_hash = s.text(3);
  j.state = s.text(4), j.progress = s.real(5), j.eta_s = s.real(6);
  j.created_at = s.text(7), j.started_at = s.text(8), j.finished_at = s.text(9);
  j.error = s.text(10), j.attempts = int(s.integer(11)), j.campaign_id = s.text(12);
  return j;
}

}  // namespace

std::string sha256_hex(const std::string& text) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_Digest(text.data(), text.size(), md, &len, EVP_sha256(), nullptr);
  std::string hex;
  char b[3];
  for (unsigned int i = 0; i < len; ++i) {
    std::snprintf(b, sizeof b, "%02x", md[i]);
    hex += b;
  }
  return hex;
}

std::string now_iso8601() {
  const auto now = std::chrono::system_clock::now();
  const auto t = std::chrono::system_clock::to_time_t(now);
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, int(ms));
  return buf;
}

Result<Catalog> Catalog::open(const std::string& path) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) !=
      SQLITE_OK) {
    std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    return Status(Code::kFailed, "cannot open catalogue '" + path + "': " + msg);
  }
  // Wait for a concurrent writer instead of failing with SQLITE_BUSY.
  sqlite3_busy_timeout(db, 10000);
  Catalog c(db);
  for (const char* pragma :
       {"PRAGMA journal_mode=WAL", "PRAGMA foreign_keys=ON", "PRAGMA synchronous=NORMAL"}) {
    if (auto st = c.exec(pragma); !st.is_ok()) return st;
  }
  if (auto st = c.migrate(); !st.is_ok()) return st;
  return c;
}

Catalog::Catalog(Catalog&& o) noexcept : db_(o.db_) {
  o.db_ = nullptr;
}
Catalog& Catalog::operator=(Catalog&& o) noexcept {
  if (this != &o) {
    sqlite3_close(db_);
    db_ = o.db_;
    o.db_ = nullptr;
  }
  return *this;
}
Catalog::~Catalog() {
  sqlite3_close(db_);
}

Status Catalog::exec(const std::string& sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = err ? err : "unknown error";
    sqlite3_free(err);
    return Status(Code::kFailed, "catalogue: " + msg);
  }
  return Status::ok();
}

int Catalog::schema_version() const {
  Stmt s(db_, "PRAGMA user_version");
  return s.step() == SQLITE_ROW ? int(s.integer(0)) : -1;
}

Status Catalog::migrate() {
  const int have = schema_version();
  if (have > kSchemaVersion) {
    return Status(Code::kFailed, "the catalogue has schema version " + std::to_string(have) +
                                     ", newer than this segscale understands (" +
                                     std::to_string(kSchemaVersion) + ")");
  }
  for (int v = have; v < kSchemaVersion; ++v) {
    auto st = transaction([&] {
      if (auto s = exec(kMigrations[v]); !s.is_ok()) return s;
      return exec("PRAGMA user_version=" + std::to_string(v + 1));
    });
    if (!st.is_ok()) return st;
  }
  return Status::ok();
}

Status Catalog::insert_job(const JobRecord& j) {
  Stmt s(db_,
         "INSERT INTO jobs (id, kind, scene_json, scene_hash, state, progress, eta_s, created_at, "
         "error, attempts, campaign_id) VALUES (?,?,?,?,?,?,?,?,?,?,?)");
  s.bind(1, j.id).bind(2, j.kind).bind(3, j.scene_json).bind(4, j.scene_hash).bind(5, j.state);
  s.bind(6, j.progress).bind(7, j.eta_s);
  s.bind(8, j.created_at.empty() ? now_iso8601() : j.created_at).bind(9, j.error);
  s.bind_int(10, j.attempts);
  if (j.campaign_id.empty())
    s.bind_null(11);
  else
    s.bind(11, j.campaign_id);
  return s.done("insert job");
}

Result<JobRecord> Catalog::get_job(const std::string& id) const {
  Stmt s(db_, (std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?").c_str());
  s.bind(1, id);
  if (s.step() != SQLITE_ROW) return Status(Code::kNotFound, "no job with id '" + id + "'");
  return read_job(s);
}

std::optional<JobRecord> Catalog::find_by_hash(const std::string& hash) const {
  Stmt s(db_, (std::string("SELECT ") + kJobColumns +
               " FROM jobs WHERE scene_hash = ? ORDER BY created_at DESC, id DESC LIMIT 1")
                  .c_str());
  s.bind(1, hash);
  if (s.step() != SQLITE_ROW) return std::nullopt;
  return read_job(s);
}

std::vector<JobRecord> Catalog::list_jobs(const std::string& state, int limit,
                                          const std::string& after_id) const {
  Stmt s(db_, (std::string("SELECT ") + kJobColumns +
               " FROM jobs WHERE (?1 = '' OR state = ?1) AND (?2 = '' OR id > ?2) "
               "ORDER BY id LIMIT ?3")
                  .c_str());
  s.bind(1, state).bind(2, after_id).bind_int(3, limit);
  std::vector<JobRecord> out;
  while (s.step() == SQLITE_ROW) out.push_back(read_job(s));
  return out;
}

std::map<std::string, long long> Catalog::count_by_state() const {
  Stmt s(db_, "SELECT state, COUNT(*) FROM jobs GROUP BY state");
  std::map<std::string, long long> out;
  while (s.step() == SQLITE_ROW) out[s.text(0)] = s.integer(1);
  return out;
}

long long Catalog::count_jobs(const std::string& state) const {
  Stmt s(db_, "SELECT COUNT(*) FROM jobs WHERE state = ?");
  s.bind(1, state);
  return s.step() == SQLITE_ROW ? s.integer(0) : 0;
}

Status Catalog::set_state(const std::string& id, const std::string& state,
                          const std::string& error) {
  // started_at is set on the first move to running, finished_at on reaching an end state.
  Stmt s(db_,
         "UPDATE jobs SET state = ?2, error = ?3, "
         "attempts = attempts + (?2 = 'running'), "
         "started_at = CASE WHEN ?2 = 'running' AND started_at = '' THEN ?4 ELSE started_at END, "
         "finished_at = CASE WHEN ?2 IN ('succeeded','failed','cancelled') THEN ?4 ELSE "
         "finished_at END, "
         "progress = CASE WHEN ?2 = 'succeeded' THEN 1 ELSE progress END "
         "WHERE id = ?1");
  s.bind(1, id).bind(2, state).bind(3, error).bind(4, now_iso8601());
  return s.done("set job state");
}

Status Catalog::set_progress(const std::string& id, double fraction, double eta_s) {
  Stmt s(db_, "UPDATE jobs SET progress = ?, eta_s = ? WHERE id = ?");
  s.bind(1, fraction).bind(2, eta_s).bind(3, id);
  return s.done("set progress");
}

Status Catalog::add_campaign(const std::string& id, const std::string& name,
                             const std::string& spec) {
  Stmt s(db_, "INSERT INTO campaigns (id, name, spec_json, created_at) VALUES (?,?,?,?)");
  s.bind(1, id).bind(2, name).bind(3, spec).bind(4, now_iso8601());
  return s.done("insert campaign");
}

Result<std::string> Catalog::campaign_spec(const std::string& id) const {
  Stmt s(db_, "SELECT spec_json FROM campaigns WHERE id = ?");
  s.bind(1, id);
  if (s.step() != SQLITE_ROW) return Status(Code::kNotFound, "no campaign with id '" + id + "'");
  return s.text(0);
}

Status Catalog::add_dependency(const std::string& job_id, const std::string& depends_on) {
  Stmt s(db_, "INSERT OR IGNORE INTO job_deps (job_id, depends_on) VALUES (?,?)");
  s.bind(1, job_id).bind(2, depends_on);
  return s.done("insert dependency");
}

std::vector<std::string> Catalog::dependencies(const std::string& job_id) const {
  Stmt s(db_, "SELECT depends_on FROM job_deps WHERE job_id = ? ORDER BY depends_on");
  s.bind(1, job_id);
  std::vector<std::string> out;
  while (s.step() == SQLITE_ROW) out.push_back(s.text(0));
  return out;
}

Status Catalog::add_result_file(const std::string& job_id, const std::string& kind,
                                const std::string& path) {
  Stmt s(db_, "INSERT OR REPLACE INTO result_files (job_id, kind, path) VALUES (?,?,?)");
  s.bind(1, job_id).bind(2, kind).bind(3, path);
  return s.done("index result file");
}

std::optional<std::string> Catalog::result_file(const std::string& job_id,
                                                const std::string& kind) const {
  Stmt s(db_, "SELECT path FROM result_files WHERE job_id = ? AND kind = ?");
  s.bind(1, job_id).bind(2, kind);
  if (s.step() != SQLITE_ROW) return std::nullopt;
  return s.text(0);
}

Status Catalog::add_fit(const FitRow& r) {
  Stmt s(db_,
         "INSERT OR REPLACE INTO fits (job_id, law, A, A_err, B, B_err, n_samples) VALUES "
         "(?,?,?,?,?,?,?)");
  s.bind(1, r.job_id).bind(2, r.law).bind(3, r.A).bind(4, r.A_err).bind(5, r.B).bind(6, r.B_err);
  s.bind_int(7, r.n_samples);
  return s.done("insert fit");
}

Status Catalog::add_validity(const ValidityRow& r) {
  Stmt s(db_,
         "INSERT OR REPLACE INTO validity (job_id, law, I_lo, I_hi, tolerance) VALUES (?,?,?,?,?)");
  s.bind(1, r.job_id).bind(2, r.law).bind(3, r.I_lo).bind(4, r.I_hi).bind(5, r.tolerance);
  return s.done("insert validity");
}

std::vector<FitRow> Catalog::fits(const std::string& law) const {
  Stmt s(
      db_,
      "SELECT job_id, law, A, A_err, B, B_err, n_samples FROM fits WHERE law = ? ORDER BY job_id");
  s.bind(1, law);
  std::vector<FitRow> out;
  while (s.step() == SQLITE_ROW) {
    out.push_back(
        {s.text(0), s.text(1), s.real(2), s.real(3), s.real(4), s.real(5), int(s.integer(6))});
  }
  return out;
}

std::vector<ValidityRow> Catalog::validity(const std::string& law) const {
  Stmt s(db_,
         "SELECT job_id, law, I_lo, I_hi, tolerance FROM validity WHERE law = ? ORDER BY job_id");
  s.bind(1, law);
  std::vector<ValidityRow> out;
  while (s.step() == SQLITE_ROW)
    out.push_back({s.text(0), s.text(1), s.real(2), s.real(3), s.real(4)});
  return out;
}

Status Catalog::add_event(const std::string& job_id, const std::string& what) {
  Stmt s(db_, "INSERT INTO events (job_id, at, what) VALUES (?,?,?)");
  s.bind(1, job_id).bind(2, now_iso8601()).bind(3, what);
  return s.done("insert event");
}

std::vector<std::string> Catalog::events(const std::string& job_id) const {
  Stmt s(db_, "SELECT what FROM events WHERE job_id = ? ORDER BY seq");
  s.bind(1, job_id);
  std::vector<std::string> out;
  while (s.step() == SQLITE_ROW) out.push_back(s.text(0));
  return out;
}

}  // namespace segscale::storage
