// The daemon's persistent job queue and worker pool. Jobs live in the SQLite catalogue, so a
// restart finds every one: jobs that were running when the daemon died are queued again and
// resume (the executor continues dem jobs from their last snapshot). N workers each take the
// oldest queued job whose dependencies have succeeded; each job gets its own cancel token.
//
// The queue does not know how to run a scene: the api layer injects an executor, which keeps
// the dependency direction (api -> server -> storage -> engine).
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "engine/core/progress.h"
#include "storage/catalog.h"

namespace segscale::server {

struct JobContext {
  std::string job_dir;  // data_dir/jobs/<id>: the executor writes its files here
  const CancelToken* cancel = nullptr;
  ProgressSink progress;
  bool resumed = false;  // the job was running when the daemon stopped
  // Filled by the executor on success; the worker stores them in the catalogue so that fits
  // and validity ranges can be queried across jobs, and results found by job.
  std::vector<storage::FitRow> fits;
  std::vector<storage::ValidityRow> validity;
  std::vector<std::pair<std::string, std::string>> result_files;  // kind, path
  double particle_steps = 0;  // dem jobs: particles x shear steps, for the throughput metric
  double shear_wall_s = 0;
};

// Runs one job; returns ok, or the reason it failed (kCancelled when stopped on request).
using Executor = std::function<Status(const storage::JobRecord&, JobContext&)>;

struct QueueConfig {
  std::string data_dir = "segscale-data";
  int workers = 1;
  std::size_t max_queued = 1000;
};

struct QueueStats {
  std::map<std::string, long long> jobs_by_state;
  long long finished_jobs = 0;
  double finished_wall_s = 0;
  double particle_steps = 0, shear_wall_s = 0;  // over finished dem jobs
};

class JobQueue {
 public:
  JobQueue(QueueConfig cfg, Executor exec);
  ~JobQueue();

  // Opens the catalogue, re-queues interrupted jobs, starts the workers.
  Status start();
  // Stops taking jobs, cancels running ones (they stay `running` in the catalogue and resume
  // on the next start), joins the workers.
  void stop();

  // Inserts a job, or returns the existing one with the same scene hash unless `force`.
  // kUnavailable-like refusal (kFailed with "queue full") when max_queued jobs wait.
  // *existed tells whether an identical job was returned instead of a new one.
  Result<storage::JobRecord> submit(const std::string& kind, const std::string& scene_json,
                                    bool force, bool* existed = nullptr,
                                    const std::vector<std::string>& depends_on = {});
  Result<storage::JobRecord> get(const std::string& id);
  std::vector<storage::JobRecord> list(const std::string& state, int limit,
                                       const std::string& after);
  Status cancel(const std::string& id);
  Status add_campaign(const std::string& id, const std::string& name, const std::string& spec_json);
  Result<std::string> campaign_spec(const std::string& id);
  std::string new_campaign_id();
  std::string job_dir(const std::string& id) const;
  QueueStats stats();
  bool queue_full();
  // How many more jobs may be queued now (max_queued less the queued ones).
  long long free_places();

 private:
  void worker_loop(int index);
  std::optional<storage::JobRecord> claim(storage::Catalog& db);
  long long free_places_locked();  // with mu_ held

  QueueConfig cfg_;
  Executor exec_;
  std::mutex mu_;  // guards catalog_, cancels_, stopping_ and the finished_* counters
  std::condition_variable cv_;
  std::unique_ptr<storage::Catalog> catalog_;  // the front-end connection (HTTP threads)
  std::map<std::string, std::shared_ptr<CancelToken>> cancels_;  // running jobs
  bool stopping_ = false;
  long long finished_jobs_ = 0;
  double finished_wall_s_ = 0;
  double particle_steps_ = 0, shear_wall_s_ = 0;
  std::vector<std::thread> workers_;
};

}  // namespace segscale::server
