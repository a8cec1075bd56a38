#include "server/queue.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <random>

namespace segscale::server {
namespace {

std::string new_id() {
  // Time-ordered ids: the queue takes the lowest id first, so ids must ascend in the order of
  // submission, also within one millisecond (a random tail alone ordered a script's quick
  // submissions at random: JobQueue.CancelOnRequest... saw the second job run first). The
  // tail is a sequence number within the millisecond (12 bits; past 4096 the clock is moved
  // on by one) and 12 random bits against a clash with another process's ids.
  static std::mt19937_64 rng(std::random_device{}());
  static std::mutex m;
  static long long last_ms = 0, seq = 0;
  std::lock_guard lock(m);
  long long ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                     std::chrono::system_clock::now().time_since_epoch())
                     .count();
  if (ms <= last_ms) {
    ms = last_ms;
    if (++seq >= 4096) ++ms, seq = 0;
  } else {
    seq = 0;
  }
  last_ms = ms;
  char buf[40];
  std::snprintf(buf, sizeof buf, "j%013lld%03llx%03llx", ms, static_cast<unsigned long long>(seq),
                static_cast<unsigned long long>(rng() & 0xfff));
  return buf;
}

}  // namespace

JobQueue::JobQueue(QueueConfig cfg, Executor exec) : cfg_(std::move(cfg)), exec_(std::move(exec)) {}

JobQueue::~JobQueue() {
  stop();
}

std::string JobQueue::job_dir(const std::string& id) const {
  return cfg_.data_dir + "/jobs/" + id;
}

Status JobQueue::start() {
  std::error_code ec;
  std::filesystem::create_directories(cfg_.data_dir + "/jobs", ec);
  if (ec)
    return Status(Code::kFailed,
                  "cannot create data folder '" + cfg_.data_dir + "': " + ec.message());
  auto db = storage::Catalog::open(cfg_.data_dir + "/catalog.sqlite");
  if (!db.is_ok()) return db.status();
  catalog_ = std::make_unique<storage::Catalog>(std::move(db).value());
  for (int i = 0; i < cfg_.workers; ++i) workers_.emplace_back([this, i] { worker_loop(i); });
  return Status::ok();
}

void JobQueue::stop() {
  {
    std::lock_guard lock(mu_);
    if (stopping_ && workers_.empty()) return;
    stopping_ = true;
    for (auto& [id, c] : cancels_) c->store(true);
  }
  cv_.notify_all();
  for (auto& t : workers_) {
    if (t.joinable()) t.join();
  }
  workers_.clear();
}

long long JobQueue::free_places_locked() {
  return std::max(0LL, (long long)cfg_.max_queued - catalog_->count_jobs("queued"));
}

bool JobQueue::queue_full() {
  std::lock_guard lock(mu_);
  return free_places_locked() == 0;
}

long long JobQueue::free_places() {
  std::lock_guard lock(mu_);
  return free_places_locked();
}

Result<storage::JobRecord> JobQueue::submit(const std::string& kind, const std::string& scene_json,
                                            bool force, bool* existed,
                                            const std::vector<std::string>& deps) {
  const std::string hash = storage::sha256_hex(scene_json);
  storage::JobRecord rec;
  if (existed) *existed = false;
  {
    std::lock_guard lock(mu_);
    if (!force) {
      if (auto existing = catalog_->find_by_hash(hash);
          existing && existing->state != "failed" && existing->state != "cancelled") {
        if (existed) *existed = true;
        return *existing;
      }
    }
    if (free_places_locked() == 0) {
      return Status(Code::kFailed, "queue full");
    }
    rec.id = new_id();
    rec.kind = kind;
    rec.scene_json = scene_json;
    rec.scene_hash = hash;
    auto st = catalog_->transaction([&] {
      if (auto s = catalog_->insert_job(rec); !s.is_ok()) return s;
      for (const auto& d : deps) {
        if (auto s = catalog_->add_dependency(rec.id, d); !s.is_ok()) return s;
      }
      return catalog_->add_event(rec.id, "queued");
    });
    if (!st.is_ok()) return st;
    rec = catalog_->get_job(rec.id).value();
  }
  cv_.notify_one();
  return rec;
}

Result<storage::JobRecord> JobQueue::get(const std::string& id) {
  std::lock_guard lock(mu_);
  return catalog_->get_job(id);
}

std::vector<storage::JobRecord> JobQueue::list(const std::string& state, int limit,
                                               const std::string& after) {
  std::lock_guard lock(mu_);
  return catalog_->list_jobs(state, limit, after);
}

Status JobQueue::cancel(const std::string& id) {
  std::lock_guard lock(mu_);
  auto job = catalog_->get_job(id);
  if (!job.is_ok()) return job.status();
  const auto& st = job.value().state;
  if (st == "succeeded" || st == "failed" || st == "cancelled") return Status::ok();
  if (auto it = cancels_.find(id); it != cancels_.end()) {
    it->second->store(true);  // the worker records `cancelled` when the engine stops
    return catalog_->add_event(id, "cancel requested");
  }
  return catalog_->set_state(id, "cancelled", "cancelled before it started");
}

Status JobQueue::add_campaign(const std::string& id, const std::string& name,
                              const std::string& spec) {
  std::lock_guard lock(mu_);
  return catalog_->add_campaign(id, name, spec);
}

Result<std::string> JobQueue::campaign_spec(const std::string& id) {
  std::lock_guard lock(mu_);
  return catalog_->campaign_spec(id);
}

std::string JobQueue::new_campaign_id() {
  return "c" + new_id().substr(1);
}

QueueStats JobQueue::stats() {
  std::lock_guard lock(mu_);
  QueueStats s;
  const auto counts = catalog_->count_by_state();
  for (const char* st : {"queued", "running", "succeeded", "failed", "cancelled"}) {
    const auto it = counts.find(st);
    s.jobs_by_state[st] = it == counts.end() ? 0 : it->second;
  }
  s.finished_jobs = finished_jobs_;
  s.finished_wall_s = finished_wall_s_;
  s.particle_steps = particle_steps_;
  s.shear_wall_s = shear_wall_s_;
  return s;
}

std::optional<storage::JobRecord> JobQueue::claim(storage::Catalog& db) {
  // Interrupted jobs first (they were running when the daemon stopped), then the oldest
  // queued job whose dependencies all succeeded. A failed dependency fails its dependants.
  for (const char* state : {"running", "queued"}) {
    for (const auto& j : db.list_jobs(state, 1000, "")) {
      if (std::string(state) == "running") {
        std::lock_guard lock(mu_);
        if (cancels_.count(j.id)) continue;  // another worker has it
      }
      bool ready = true;
      std::string failed_dep;
      for (const auto& d : db.dependencies(j.id)) {
        auto dj = db.get_job(d);
        if (!dj.is_ok()) continue;
        if (dj.value().state == "failed" || dj.value().state == "cancelled") failed_dep = d;
        if (dj.value().state != "succeeded") ready = false;
      }
      if (!failed_dep.empty()) {
        (void)db.set_state(j.id, "failed", "dependency " + failed_dep + " did not succeed");
        continue;
      }
      if (!ready) continue;
      std::lock_guard lock(mu_);
      if (cancels_.count(j.id)) continue;
      // cancel() may have ended it since the list was read (it writes under mu_, so this
      // reads its write): a cancelled job must not start.
      if (auto now = db.get_job(j.id); !now.is_ok() || now.value().state != state) continue;
      cancels_[j.id] = std::make_shared<CancelToken>(false);
      auto r = j;
      r.state = state;  // remember whether it is a resumption
      return r;
    }
  }
  return std::nullopt;
}

void JobQueue::worker_loop(int) {
  auto opened = storage::Catalog::open(cfg_.data_dir + "/catalog.sqlite");
  if (!opened.is_ok()) return;
  auto db = std::move(opened).value();
  while (true) {
    {
      std::unique_lock lock(mu_);
      if (stopping_) return;
    }
    auto job = claim(db);
    if (!job) {
      std::unique_lock lock(mu_);
      cv_.wait_for(lock, std::chrono::milliseconds(200), [&] { return stopping_; });
      continue;
    }
    const bool resumed = job->state == "running";
    (void)db.set_state(job->id, "running");
    (void)db.add_event(job->id, resumed ? "resumed" : "started");
    std::shared_ptr<CancelToken> cancel;
    {
      std::lock_guard lock(mu_);
      cancel = cancels_[job->id];
    }
    JobContext ctx;
    ctx.job_dir = job_dir(job->id);
    std::filesystem::create_directories(ctx.job_dir);
    ctx.cancel = cancel.get();
    ctx.resumed = resumed;
    const auto t0 = std::chrono::steady_clock::now();
    auto last = t0;
    ctx.progress = [&](const ProgressEvent& e) {
      const auto now = std::chrono::steady_clock::now();
      if (now - last < std::chrono::milliseconds(500)) return;
      last = now;
      const double el = std::chrono::duration<double>(now - t0).count();
      (void)db.set_progress(job->id, e.fraction,
                            e.fraction > 0 ? el * (1 - e.fraction) / e.fraction : -1);
    };
    Status st;
    try {
      st = exec_(*job, ctx);
    } catch (const std::exception& e) {  // last resort: a job never takes the daemon down
      st = Status(Code::kInternal, std::string("internal error: ") + e.what());
    }
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    bool shutting_down;
    {
      std::lock_guard lock(mu_);
      shutting_down = stopping_;
    }
    if (st.is_ok()) {
      (void)db.transaction([&] {
        for (auto f : ctx.fits) {
          f.job_id = job->id;
          if (auto s = db.add_fit(f); !s.is_ok()) return s;
        }
        for (auto v : ctx.validity) {
          v.job_id = job->id;
          if (auto s = db.add_validity(v); !s.is_ok()) return s;
        }
        for (const auto& [kind, path] : ctx.result_files) {
          if (auto s = db.add_result_file(job->id, kind, path); !s.is_ok()) return s;
        }
        return db.set_state(job->id, "succeeded");
      });
    } else if (st.code() == Code::kCancelled) {
      // Stopped by the daemon's shutdown: stays running, resumes next start. Stopped on request:
      // cancelled.
      if (!shutting_down) (void)db.set_state(job->id, "cancelled", "cancelled on request");
    } else {
      (void)db.set_state(job->id, "failed", st.message());
    }
    (void)db.add_event(job->id, st.is_ok() ? "succeeded" : st.message());
    // Only now, with the job's end in the catalogue: until then it reads `running`, and
    // another worker that no longer saw it here took it for an interrupted job and ran it
    // again (JobQueue.ADependantWaitsForItsDependency caught it, two workers).
    std::lock_guard lock(mu_);
    cancels_.erase(job->id);
    finished_jobs_ += st.is_ok();
    finished_wall_s_ += st.is_ok() ? wall : 0;
    if (st.is_ok()) particle_steps_ += ctx.particle_steps, shear_wall_s_ += ctx.shear_wall_s;
  }
}

}  // namespace segscale::server
