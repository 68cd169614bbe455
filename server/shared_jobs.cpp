#include "server/shared_jobs.hpp"

#include <functional>

#include "server/http_util.hpp"
#include "server/log.hpp"
#include "server/job_errors.hpp"

namespace gaitsynth::server {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

std::uint64_t version_of(const JobRecord& r) {
  if (is_finished(r.status)) return UINT64_MAX;
  const std::string seen = std::string(to_string(r.status)) + "|" + std::to_string(r.attempts) + "|" +
                           std::to_string(r.cancel_requested) + "|" + r.error + "|" +
                           r.progress.dump(-1, ' ', false, json::error_handler_t::replace);
  return std::hash<std::string>{}(seen) | 1;  // never 0, the "nothing seen yet" of a stream
}

}  // namespace

SharedJobs::SharedJobs(Storage& storage, const ServerConfig& config, Metrics& metrics)
    : storage_(storage), config_(config), metrics_(metrics) {}

SharedJobs::~SharedJobs() {
  if (worker_) worker_->shutdown(ShutdownMode::kRequeue, 0);
}

RecoveryReport SharedJobs::start() {
  // Only expired leases: the other processes sharing the store may be running jobs right now.
  const RecoveryReport report = storage_.reclaim_expired(config_.max_attempts);
  if (config_.workers > 0) {
    QueueWorkerOptions options;
    options.threads = config_.workers;
    options.lease_s = config_.lease_s;
    options.max_attempts = config_.max_attempts;
    options.deadline_margin_s = config_.job_deadline_margin_s;
    options.limits = config_.limits;
    worker_ = std::make_unique<QueueWorker>(storage_, options, &metrics_);
    worker_->start();
  }
  return report;
}

JobRecord SharedJobs::submit(const JobRequest& request, json warm_start_parameters) {
  if (queue_length() >= static_cast<std::size_t>(config_.queue_length)) {
    metrics_.queue_rejected++;
    throw JobError(JobErrorKind::kQueueFull, "queue_full",
                   "the job queue is full (" + std::to_string(config_.queue_length) + " waiting); try again later", "", 5);
  }
  JobRecord record;
  record.id = random_token();
  record.kind = request.kind;
  record.status = JobStatus::kQueued;
  record.request = request.document;
  record.warm_start_parameters = std::move(warm_start_parameters);
  record.created_at = now_ms();
  storage_.insert(record);  // and NOTIFY: an idle worker anywhere wakes
  log_event(spdlog::level::info, "job", {{"id", record.id}, {"kind", to_string(record.kind)}, {"status", "queued"}});
  return record;
}

std::optional<JobRecord> SharedJobs::get(const std::string& id) { return storage_.job(id); }

JobRecord SharedJobs::cancel(const std::string& id) {
  for (int round = 0; round < 3; ++round) {
    const auto stored = storage_.job(id);
    if (!stored) throw JobError(JobErrorKind::kNotFound, "not_found", "there is no job " + id);
    if (is_finished(stored->status))
      throw JobError(JobErrorKind::kConflict, "already_finished",
                     "job " + id + " has already " +
                         (stored->status == JobStatus::kCancelled ? std::string("been cancelled")
                                                                  : std::string("finished: ") + to_string(stored->status)));
    if (stored->status == JobStatus::kQueued) {
      if (storage_.cancel_queued(id, "cancelled by request before it started")) {
        metrics_.job_finished(to_string(stored->kind), "cancelled", 0);
        log_event(spdlog::level::info, "job", {{"id", id}, {"status", "cancelled"}, {"from", "queued"}});
        return *storage_.job(id);
      }
      continue;  // a worker claimed it meanwhile: cancel it as a running job
    }
    storage_.request_cancel(id);  // its worker sees the flag at the next lease renewal
    log_event(spdlog::level::info, "job_cancel_requested", {{"id", id}});
    JobRecord r = *stored;
    r.cancel_requested = true;
    return r;
  }
  throw JobError(JobErrorKind::kConflict, "conflict", "job " + id + " changed while being cancelled; try again");
}

void SharedJobs::remove(const std::string& id) {
  const auto stored = storage_.job(id);
  if (!stored) throw JobError(JobErrorKind::kNotFound, "not_found", "there is no job " + id);
  if (!is_finished(stored->status))
    throw JobError(JobErrorKind::kConflict, "job_active", "job " + id + " is " + to_string(stored->status) + "; cancel it before deleting it");
  if (!storage_.remove(id)) throw JobError(JobErrorKind::kNotFound, "not_found", "there is no job " + id);
  log_event(spdlog::level::info, "job_deleted", {{"id", id}});
}

void SharedJobs::wait_for_change(const std::string& id, std::uint64_t seen, std::chrono::milliseconds timeout,
                                 std::uint64_t& version, std::optional<JobRecord>& job, const std::atomic<bool>& stopping) {
  const auto deadline = Clock::now() + timeout;
  while (true) {
    job = storage_.job(id);
    version = job ? version_of(*job) : UINT64_MAX;
    if (!job || version != seen || stopping || Clock::now() >= deadline) return;
    // a NOTIFY about any job wakes this early; polling the row covers a lost one
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    storage_.wait_for_event(std::min(left, std::chrono::milliseconds(500)));
  }
}

void SharedJobs::shutdown(ShutdownMode mode, double grace_s) {
  if (worker_) worker_->shutdown(mode, grace_s);
  worker_.reset();
}

std::size_t SharedJobs::queue_length() { return static_cast<std::size_t>(storage_.count_queued().single_jobs); }

std::size_t SharedJobs::study_cells_waiting() { return static_cast<std::size_t>(storage_.count_queued().study_cells); }

int SharedJobs::busy_workers() const { return worker_ ? worker_->busy() : 0; }
long SharedJobs::claims() const { return worker_ ? worker_->claims() : 0; }

}  // namespace gaitsynth::server
