// Workers that take jobs from the shared queue in the Storage (docs/scale-out.md): claim with a
// lease, renew it while the engine runs, write the result fenced by the lease token. Any number of
// these, in `serve` processes and `gaitsynth worker` processes on any machines, share one store.
// Nothing here matters once the process is gone: a job whose worker died is taken back when its
// lease expires (by whichever process looks first) and runs again.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "server/config.hpp"
#include "server/job_execution.hpp"
#include "server/metrics.hpp"
#include "server/storage.hpp"

namespace gaitsynth::server {

struct QueueWorkerOptions {
  int threads = 1;               // jobs run at once
  double lease_s = 30;           // renewed every lease_s / 3
  int max_attempts = 2;          // a job whose lease expired this many times is failed
  double deadline_margin_s = 30; // a job still running this long past its time limit is stopped
  double poll_s = 1.5;           // idle workers look at the queue at least this often
  std::string name;              // in the jobs table and the log; default host:pid
  RequestLimits limits = worker_limits();
};

class QueueWorker {
 public:
  QueueWorker(Storage& storage, QueueWorkerOptions options, Metrics* metrics = nullptr);
  ~QueueWorker();
  QueueWorker(const QueueWorker&) = delete;
  QueueWorker& operator=(const QueueWorker&) = delete;

  void start();
  // Stops claiming. kFinish lets running jobs end within grace_s, then releases the rest to the
  // queue; kRequeue releases them now; kCancel cancels them. Returns when every thread is done.
  void shutdown(ShutdownMode mode, double grace_s);

  int busy() const;
  long claims() const { return claims_.load(); }
  long results_refused() const { return refused_.load(); }
  const std::string& name() const { return options_.name; }

 private:
  enum class Stop { kNone, kUser, kDeadline, kLeaseLost, kRelease, kCancel };
  struct Running {
    JobRecord record;
    std::string token;
    CancelToken cancel;
    std::atomic<Stop> stop{Stop::kNone};
    std::chrono::steady_clock::time_point started, deadline, last_persist;
  };

  void runner_loop(int index);
  void heartbeat_loop();
  void run(ClaimedJob claimed);
  void stop_job(Running& job, Stop why);

  Storage& storage_;
  QueueWorkerOptions options_;
  Metrics* metrics_;
  std::atomic<bool> stop_claiming_{false}, stop_heartbeat_{false};
  std::atomic<long> claims_{0}, refused_{0};
  mutable std::mutex mutex_;
  std::condition_variable idle_cv_, heartbeat_cv_;
  std::map<std::string, std::shared_ptr<Running>> running_;
  std::vector<std::thread> runners_;
  std::thread heartbeat_;
};

}  // namespace gaitsynth::server
