// The job service: submission into a bounded queue, our own pool of worker threads running the
// engine (never the HTTP threads), live progress, cancellation, deadlines, and every write to the
// Storage (the one place that writes). Queued and running jobs live in memory as well as in the
// storage; finished ones only in the storage.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "engine/optimizer.hpp"
#include "server/cache.hpp"
#include "server/config.hpp"
#include "server/convergence.hpp"
#include "server/job_errors.hpp"
#include "server/job_execution.hpp"
#include "server/job.hpp"
#include "server/metrics.hpp"
#include "server/requests.hpp"
#include "server/storage.hpp"

namespace gaitsynth::server {

class SharedJobs;

// A job as an SSE stream sees it: `version` changes whenever the job does.
struct JobSnapshot {
  std::uint64_t version = 0;
  std::optional<JobRecord> job;  // nullopt: no such job (deleted)
};

class JobManager {
 public:
  JobManager(Storage& storage, const ServerConfig& config, Metrics& metrics, ArtifactCache& cache);
  ~JobManager();
  JobManager(const JobManager&) = delete;
  JobManager& operator=(const JobManager&) = delete;

  // Recovers jobs interrupted by a crash, queues every queued job and starts the workers.
  RecoveryReport start();

  // Stores and queues a validated request. Throws JobError: kQueueFull or kUnavailable (with a
  // retry time) when the queue is full or the service is stopping, kBadRequest / kConflict for an
  // unusable warm start.
  JobRecord submit(const JobRequest& request);

  // Stores a study and its cells (jobs of kind study_cell) and queues the cells, in index order.
  // Throws JobError kUnavailable when the service is stopping.
  void submit_study(StudyRecord& study, std::vector<JobRecord>& cells);

  // The job with live progress, nullopt when unknown.
  std::optional<JobRecord> get(const std::string& id);
  JobPage list(const ListQuery& query);

  // Cancels a queued job at once, or asks a running one to stop (it becomes `cancelled` when its
  // worker returns, within one evaluation). Throws JobError kNotFound / kConflict (already finished).
  JobRecord cancel(const std::string& id);
  // Deletes a finished job and its result. Throws JobError kNotFound / kConflict (queued or running).
  void remove(const std::string& id);

  // Waits until the job's version differs from `seen`, `timeout` passes or the manager stops.
  JobSnapshot wait_for_change(const std::string& id, std::uint64_t seen, std::chrono::milliseconds timeout);

  // Stops taking jobs from the queue and handles running ones per `mode`; returns when every
  // worker has stored its job. Queued jobs stay queued in the storage.
  void shutdown(ShutdownMode mode, double grace_s);

  bool stopping() const { return stopping_.load(); }
  // Counts deletions: a cache filled while this changed may hold a deleted job's data.
  std::uint64_t deletions() const { return deletions_.load(); }
  std::size_t queue_length() const;          // single jobs waiting (what --queue-length bounds)
  std::size_t study_cells_waiting() const;   // study cells waiting behind them
  int busy_workers() const;
  // Seconds a client should wait before submitting again when the queue is full.
  int retry_after_s() const;
  // Jobs this process's workers took from a shared store's queue (0 with SQLite).
  long claims() const;

 private:
  enum class StopReason { kNone, kUser, kDeadline, kShutdownRequeue, kShutdownCancel };

  struct ActiveJob {
    JobRecord record;
    CancelToken token;
    StopReason stop = StopReason::kNone;
    std::uint64_t version = 1;
    Progress progress;
    bool has_progress = false;
    ConvergenceHistory convergence;  // kept with the summary of a succeeded job
    nlohmann::json simulation_progress;  // a simulation's progress (server/simulation_jobs.hpp), else null
    std::chrono::steady_clock::time_point started;
    std::chrono::steady_clock::time_point deadline;
    std::chrono::steady_clock::time_point last_persist, last_notify;
  };

  void worker_loop(int index);
  void watchdog_loop();
  void run(const std::shared_ptr<ActiveJob>& job);
  void on_progress(ActiveJob& job, const Progress& p);
  // A simulation job (server/simulation_jobs.hpp): its deadline, its run, its progress.
  JobOutcome run_simulation(const std::shared_ptr<ActiveJob>& job, const JobRecord& record);
  void on_simulation_progress(ActiveJob& job, const nlohmann::json& progress);
  // The record with its live progress (caller holds mutex_).
  JobRecord snapshot_locked(const ActiveJob& job) const;
  void transition_log(const JobRecord& job, const char* from);
  nlohmann::json resolve_warm_start(const std::string& id);

  Storage& storage_;
  const ServerConfig& config_;
  Metrics& metrics_;
  ArtifactCache& cache_;

  mutable std::mutex mutex_;
  std::condition_variable queue_cv_;    // workers: a job was queued, or stop
  std::condition_variable change_cv_;   // SSE streams: some job changed
  std::condition_variable idle_cv_;     // shutdown: a running job ended
  std::map<std::string, std::shared_ptr<ActiveJob>> active_;  // queued and running
  // Waiting jobs, oldest first: the single jobs (optimizations, sweeps, simulations) and, behind
  // them, the cells of the studies: a worker takes a single job whenever one waits, so that a
  // study of thousands of cells does not hold back a gait someone is waiting for at the page, and
  // only single jobs count toward --queue-length.
  std::deque<std::string> queue_;
  std::deque<std::string> cell_queue_;
  std::deque<std::string>& queue_for(JobKind kind) { return kind == JobKind::kStudyCell ? cell_queue_ : queue_; }
  std::atomic<std::uint64_t> deletions_{0};  // bumped (under mutex_) when a job is deleted
  // Records of finished jobs (immutable until deleted), so that polling does not read the storage.
  std::map<std::string, JobRecord> finished_;
  int running_ = 0;
  double mean_job_s_ = 5;               // running mean of job durations, for Retry-After
  std::mutex submit_mutex_;             // check-then-insert of submissions
  std::atomic<bool> stopping_{false};
  std::atomic<bool> workers_stop_{false};
  std::vector<std::thread> workers_;
  std::thread watchdog_;
  // With a shared store (--store) every call goes there instead (server/shared_jobs.hpp).
  std::unique_ptr<SharedJobs> shared_;
};

}  // namespace gaitsynth::server
