#include "server/queue_worker.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include "server/http_util.hpp"
#include "server/job_document.hpp"
#include "server/log.hpp"
#include "server/simulation_jobs.hpp"
#include "server/studies.hpp"

namespace gaitsynth::server {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

std::string default_name() {
  char host[256] = {0};
  if (gethostname(host, sizeof host - 1) != 0) std::snprintf(host, sizeof host, "host");
  return std::string(host) + ":" + std::to_string(static_cast<long>(getpid()));
}

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::chrono::milliseconds ms(double s) { return std::chrono::milliseconds(static_cast<long>(s * 1000.0)); }

}  // namespace

QueueWorker::QueueWorker(Storage& storage, QueueWorkerOptions options, Metrics* metrics)
    : storage_(storage), options_(std::move(options)), metrics_(metrics) {
  if (options_.name.empty()) options_.name = default_name();
}

QueueWorker::~QueueWorker() {
  if (!runners_.empty() || heartbeat_.joinable()) shutdown(ShutdownMode::kRequeue, 0);
}

void QueueWorker::start() {
  for (int i = 0; i < options_.threads; ++i) runners_.emplace_back([this, i] { runner_loop(i); });
  heartbeat_ = std::thread([this] { heartbeat_loop(); });
}

int QueueWorker::busy() const {
  std::lock_guard lock(mutex_);
  return static_cast<int>(running_.size());
}

void QueueWorker::runner_loop(int) {
  while (!stop_claiming_) {
    std::optional<ClaimedJob> claimed;
    try {
      claimed = storage_.claim(options_.name, options_.lease_s);
    } catch (const std::exception& e) {
      log_event(spdlog::level::err, "storage_error", {{"worker", options_.name}, {"what", e.what()}});
      std::this_thread::sleep_for(ms(options_.poll_s));  // the store is away: try again later
      continue;
    }
    if (!claimed) {
      // a NOTIFY wakes this early; a lost one costs at most poll_s
      try {
        storage_.wait_for_event(ms(options_.poll_s));
      } catch (const std::exception&) {
        std::this_thread::sleep_for(ms(options_.poll_s));
      }
      continue;
    }
    ++claims_;
    run(std::move(*claimed));
  }
}

void QueueWorker::stop_job(Running& job, Stop why) {
  Stop expected = Stop::kNone;
  if (job.stop.compare_exchange_strong(expected, why)) job.cancel.cancel();
}

void QueueWorker::run(ClaimedJob claimed) {
  auto job = std::make_shared<Running>();
  job->record = std::move(claimed.record);
  job->token = std::move(claimed.lease_token);
  job->started = job->last_persist = Clock::now();
  double budget_s = 365.0 * 86400;
  try {
    budget_s = job_time_budget_s(job->record, options_.limits, options_.deadline_margin_s);
  } catch (const std::exception&) {
    // execute_job reports the bad request as the failure
  }
  job->deadline = job->started + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(budget_s));
  {
    std::lock_guard lock(mutex_);
    running_[job->record.id] = job;
  }
  log_event(spdlog::level::info, "job",
            {{"id", job->record.id}, {"kind", to_string(job->record.kind)}, {"status", "running"}, {"from", "queued"},
             {"attempt", job->record.attempts}, {"worker", options_.name}});

  Running* raw = job.get();
  const ProgressCallback progress = [this, raw](const Progress& p) {
    if (Clock::now() - raw->last_persist < std::chrono::seconds(1)) return;
    raw->last_persist = Clock::now();
    try {
      if (!storage_.save_progress(raw->record.id, raw->token, progress_to_json(p, seconds_since(raw->started))))
        stop_job(*raw, Stop::kLeaseLost);
    } catch (const std::exception& e) {
      log_event(spdlog::level::warn, "storage_error", {{"id", raw->record.id}, {"what", e.what()}});
    }
  };
  // a simulation reports its own progress document (server/simulation_jobs.hpp)
  const SimulationProgressCallback simulation_progress = [this, raw](const json& p) {
    if (Clock::now() - raw->last_persist < std::chrono::seconds(1)) return;
    raw->last_persist = Clock::now();
    try {
      if (!storage_.save_progress(raw->record.id, raw->token, p)) stop_job(*raw, Stop::kLeaseLost);
    } catch (const std::exception& e) {
      log_event(spdlog::level::warn, "storage_error", {{"id", raw->record.id}, {"what", e.what()}});
    }
  };
  JobOutcome outcome =
      job->record.kind == JobKind::kSimulation
          ? execute_simulation(job->record, storage_, options_.limits, simulation_progress, &job->cancel)
      : job->record.kind == JobKind::kStudyCell
          ? execute_study_cell(storage_, job->record, options_.limits, progress, &job->cancel)
          : execute_job(job->record, options_.limits, progress, &job->cancel);
  const double elapsed = seconds_since(job->started);

  JobRecord record = job->record;
  record.status = outcome.status;
  record.error = outcome.error;
  record.finished_at = now_ms();
  record.progress = nullptr;
  const std::string* document = nullptr;
  bool release = false;
  switch (job->stop.load()) {
    case Stop::kNone:
    case Stop::kLeaseLost:  // try anyway: the store decides whether this lease still holds
      if (outcome.status == JobStatus::kSucceeded) {
        record.summary = outcome.summary;
        document = &outcome.result_document;
      }
      break;
    case Stop::kUser:
      record.status = JobStatus::kCancelled;
      record.error = "cancelled by request";
      break;
    case Stop::kDeadline: {
      char buf[160];
      std::snprintf(buf, sizeof buf, "stopped: still running %.0f s after its time limit", options_.deadline_margin_s);
      record.status = JobStatus::kFailed;
      record.error = buf;
      break;
    }
    case Stop::kCancel:
      record.status = JobStatus::kCancelled;
      record.error = "cancelled: the worker " + options_.name + " shut down while the job was running";
      break;
    case Stop::kRelease: release = true; break;
  }

  // The store may be away for a while (a restart): keep trying while the lease could still hold.
  bool written = false, refused = false;
  const auto give_up = Clock::now() + ms(std::max(10.0, 3 * options_.lease_s));
  while (!written && !refused) {
    try {
      if (release) written = storage_.release(record.id, job->token,
                                              "released: the worker " + options_.name + " stopped while running it");
      else written = storage_.complete(record, job->token, document);
      refused = !written;
    } catch (const std::exception& e) {
      log_event(spdlog::level::warn, "storage_error", {{"id", record.id}, {"what", e.what()}});
      if (Clock::now() > give_up) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
  }
  {
    std::lock_guard lock(mutex_);
    running_.erase(record.id);
  }
  idle_cv_.notify_all();
  if (refused) {
    ++refused_;
    log_event(spdlog::level::warn, "result_refused",
              {{"id", record.id}, {"worker", options_.name}, {"reason", "the lease is no longer this worker's"}});
    return;
  }
  if (!written) {
    log_event(spdlog::level::err, "result_lost", {{"id", record.id}, {"reason", "the store stayed unreachable; the lease will expire"}});
    return;
  }
  if (release) {
    log_event(spdlog::level::info, "job", {{"id", record.id}, {"status", "queued"}, {"from", "running"}, {"reason", "released"}});
    return;
  }
  if (metrics_) metrics_->job_finished(to_string(record.kind), to_string(record.status), elapsed);
  json fields = {{"id", record.id}, {"kind", to_string(record.kind)}, {"status", to_string(record.status)},
                 {"from", "running"}, {"attempt", record.attempts}, {"worker", options_.name}};
  if (!record.error.empty()) fields["reason"] = record.error;
  if (record.summary.is_object())
    for (const char* key : {"feasible", "criterion"})
      if (record.summary.contains(key)) fields[key] = record.summary[key];
  log_event(record.status == JobStatus::kFailed ? spdlog::level::warn : spdlog::level::info, "job", fields);
}

void QueueWorker::heartbeat_loop() {
  const auto period = ms(std::clamp(options_.lease_s / 3, 0.05, 5.0));
  auto last_reclaim = Clock::time_point{};
  std::unique_lock lock(mutex_);
  while (!stop_heartbeat_) {
    std::vector<std::shared_ptr<Running>> jobs;
    for (auto& [id, job] : running_) jobs.push_back(job);
    lock.unlock();
    for (auto& job : jobs) {
      if (Clock::now() > job->deadline) stop_job(*job, Stop::kDeadline);
      try {
        const LeaseState state = storage_.renew(job->record.id, job->token, options_.lease_s);
        if (!state.held) {
          log_event(spdlog::level::warn, "lease_lost", {{"id", job->record.id}, {"worker", options_.name}});
          stop_job(*job, Stop::kLeaseLost);
        } else if (state.cancel_requested) {
          stop_job(*job, Stop::kUser);
        }
      } catch (const std::exception& e) {
        // the lease may well still hold; the next beat tries again
        log_event(spdlog::level::warn, "storage_error", {{"id", job->record.id}, {"what", e.what()}});
      }
    }
    // Any live process takes back the jobs of dead ones; the store makes this safe to run everywhere.
    if (Clock::now() - last_reclaim >= ms(std::clamp(options_.lease_s / 2, 0.1, 5.0))) {
      last_reclaim = Clock::now();
      try {
        const RecoveryReport r = storage_.reclaim_expired(options_.max_attempts);
        for (const auto& id : r.requeued) log_event(spdlog::level::warn, "lease_expired", {{"id", id}, {"status", "queued"}});
        for (const auto& id : r.failed) log_event(spdlog::level::warn, "lease_expired", {{"id", id}, {"status", "failed"}});
        for (const auto& id : r.cancelled) log_event(spdlog::level::warn, "lease_expired", {{"id", id}, {"status", "cancelled"}});
      } catch (const std::exception& e) {
        log_event(spdlog::level::warn, "storage_error", {{"what", e.what()}});
      }
    }
    lock.lock();
    heartbeat_cv_.wait_for(lock, period, [&] { return stop_heartbeat_.load(); });
  }
}

void QueueWorker::shutdown(ShutdownMode mode, double grace_s) {
  stop_claiming_ = true;
  {
    std::unique_lock lock(mutex_);
    if (mode == ShutdownMode::kFinish && !running_.empty()) {
      log_event(spdlog::level::info, "shutdown_waiting", {{"running", running_.size()}, {"grace_s", grace_s}});
      idle_cv_.wait_for(lock, std::chrono::duration<double>(grace_s), [&] { return running_.empty(); });
    }
    for (auto& [id, job] : running_) stop_job(*job, mode == ShutdownMode::kCancel ? Stop::kCancel : Stop::kRelease);
  }
  for (std::thread& t : runners_) t.join();
  runners_.clear();
  {
    std::lock_guard lock(mutex_);
    stop_heartbeat_ = true;
  }
  heartbeat_cv_.notify_all();
  if (heartbeat_.joinable()) heartbeat_.join();
}

}  // namespace gaitsynth::server
