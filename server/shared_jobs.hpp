// The JobManager's half for a shared store (--store postgresql://...): nothing about a job lives
// in this process. Submissions go straight into the queue table, reads and SSE come from the
// store (woken by NOTIFY, polled as well), cancellation is a flag the job's worker sees at its next
// lease renewal, and the jobs run in QueueWorker threads here (--workers N) and in any number of
// `gaitsynth worker` processes. Several `serve` processes behind one load balancer answer alike.
#pragma once

#include <chrono>
#include <memory>
#include <optional>
#include <string>

#include "server/config.hpp"
#include "server/job.hpp"
#include "server/metrics.hpp"
#include "server/queue_worker.hpp"
#include "server/requests.hpp"
#include "server/storage.hpp"

namespace gaitsynth::server {

struct JobSnapshot;

class SharedJobs {
 public:
  SharedJobs(Storage& storage, const ServerConfig& config, Metrics& metrics);
  ~SharedJobs();

  RecoveryReport start();
  JobRecord submit(const JobRequest& request, nlohmann::json warm_start_parameters);
  std::optional<JobRecord> get(const std::string& id);
  JobRecord cancel(const std::string& id);
  void remove(const std::string& id);
  // Version: a hash of what an SSE client sees; UINT64_MAX once the job has finished.
  void wait_for_change(const std::string& id, std::uint64_t seen, std::chrono::milliseconds timeout,
                       std::uint64_t& version, std::optional<JobRecord>& job, const std::atomic<bool>& stopping);
  void shutdown(ShutdownMode mode, double grace_s);
  std::size_t queue_length();  // single jobs waiting
  std::size_t study_cells_waiting();
  int busy_workers() const;
  long claims() const;

 private:
  Storage& storage_;
  const ServerConfig& config_;
  Metrics& metrics_;
  std::unique_ptr<QueueWorker> worker_;
};

}  // namespace gaitsynth::server
