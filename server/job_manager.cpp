#include "server/job_manager.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "engine/io/documents.hpp"
#include "server/http_util.hpp"
#include "server/job_document.hpp"
#include "server/job_errors.hpp"
#include "server/log.hpp"
#include "server/shared_jobs.hpp"
#include "server/simulation_jobs.hpp"
#include "server/studies.hpp"

namespace gaitsynth::server {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

// 32 random hex digits, the same generator as the stores' lease tokens.
std::string new_job_id() { return random_token(); }

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

constexpr auto kNotifyInterval = std::chrono::milliseconds(100);
constexpr auto kPersistInterval = std::chrono::seconds(1);

}  // namespace

JobManager::JobManager(Storage& storage, const ServerConfig& config, Metrics& metrics, ArtifactCache& cache)
    : storage_(storage), config_(config), metrics_(metrics), cache_(cache) {
  if (!config.store.empty()) shared_ = std::make_unique<SharedJobs>(storage, config, metrics);
}

JobManager::~JobManager() {
  if (!workers_.empty() || watchdog_.joinable() || shared_) shutdown(ShutdownMode::kRequeue, 0);
}

RecoveryReport JobManager::start() {
  if (shared_) return shared_->start();
  const RecoveryReport report = storage_.recover_interrupted(config_.max_attempts, now_ms());
  metrics_.jobs_recovered += static_cast<long>(report.requeued.size() + report.failed.size() + report.cancelled.size());
  for (const auto& id : report.requeued) log_event(spdlog::level::warn, "job_recovered", {{"id", id}, {"status", "queued"}});
  for (const auto& id : report.failed) log_event(spdlog::level::warn, "job_recovered", {{"id", id}, {"status", "failed"}});
  for (const auto& id : report.cancelled)
    log_event(spdlog::level::warn, "job_recovered", {{"id", id}, {"status", "cancelled"}});
  {
    std::lock_guard lock(mutex_);
    for (const std::string& id : storage_.queued_ids()) {
      auto record = storage_.job(id);
      if (!record) continue;
      auto job = std::make_shared<ActiveJob>();
      job->record = std::move(*record);
      active_[id] = job;
      queue_for(job->record.kind).push_back(id);  // restored jobs may exceed queue_length: they were accepted before
    }
  }
  for (int i = 0; i < config_.workers; ++i) workers_.emplace_back([this, i] { worker_loop(i); });
  watchdog_ = std::thread([this] { watchdog_loop(); });
  return report;
}

namespace {

// The warm start names a job whose gait cannot be used.
JobError unusable_warm_start(const std::string& what) {
  return JobError(JobErrorKind::kBadRequest, "invalid_field", "warm_start: " + what, "warm_start");
}

}  // namespace

json JobManager::resolve_warm_start(const std::string& id) {
  const auto source = storage_.job(id);
  if (!source) throw unusable_warm_start("there is no job " + id);
  if (source->kind == JobKind::kSweep || source->kind == JobKind::kSimulation)
    throw unusable_warm_start("job " + id + " is a " + to_string(source->kind) + " job; warm starts take the gait of a single-speed job");
  if (!is_finished(source->status))
    throw JobError(JobErrorKind::kConflict, "warm_start_not_finished",
                   "warm_start: job " + id + " is " + to_string(source->status) + "; wait until it has succeeded",
                   "warm_start");
  if (source->status != JobStatus::kSucceeded)
    throw unusable_warm_start("job " + id + " " + to_string(source->status) + "; it has no gait to start from");
  const auto result = storage_.result(id);
  if (!result) throw unusable_warm_start("job " + id + " has no stored result");
  const json doc = json::parse(result->document, nullptr, false);
  if (!doc.is_object() || !doc.value("defined", false) || !doc.contains("parameters"))
    throw unusable_warm_start("the gait of job " + id + " is undefined (no half step exists there)");
  return doc["parameters"];
}

JobRecord JobManager::submit(const JobRequest& request) {
  json warm = request.warm_start.empty() ? json(nullptr) : resolve_warm_start(request.warm_start);
  if (shared_) {
    if (stopping_)
      throw JobError(JobErrorKind::kUnavailable, "shutting_down",
                     "the server is shutting down; submit again after it restarts", "", 10);
    return shared_->submit(request, std::move(warm));
  }
  std::lock_guard submit_lock(submit_mutex_);
  {
    std::lock_guard lock(mutex_);
    if (stopping_) {
      throw JobError(JobErrorKind::kUnavailable, "shutting_down",
                     "the server is shutting down; submit again after it restarts", "", 10);
    }
    if (queue_.size() >= static_cast<std::size_t>(config_.queue_length)) {
      metrics_.queue_rejected++;
      throw JobError(JobErrorKind::kQueueFull, "queue_full",
                     "the job queue is full (" + std::to_string(config_.queue_length) + " waiting); try again later", "",
                     retry_after_s());
    }
  }
  JobRecord record;
  record.id = new_job_id();
  record.kind = request.kind;
  record.status = JobStatus::kQueued;
  record.request = request.document;
  record.warm_start_parameters = warm;
  record.created_at = now_ms();
  storage_.insert(record);
  auto job = std::make_shared<ActiveJob>();
  job->record = record;
  {
    std::lock_guard lock(mutex_);
    active_[record.id] = job;
    queue_.push_back(record.id);
  }
  queue_cv_.notify_one();
  transition_log(record, nullptr);
  return record;
}

void JobManager::submit_study(StudyRecord& study, std::vector<JobRecord>& cells) {
  if (stopping_)
    throw JobError(JobErrorKind::kUnavailable, "shutting_down", "the server is shutting down; submit again after it restarts",
                   "", 10);
  if (shared_) {
    storage_.insert_study(study, cells);  // and NOTIFY: idle workers anywhere wake
    return;
  }
  std::lock_guard submit_lock(submit_mutex_);
  storage_.insert_study(study, cells);
  {
    std::lock_guard lock(mutex_);
    for (const JobRecord& record : cells) {
      auto job = std::make_shared<ActiveJob>();
      job->record = record;
      active_[record.id] = job;
      cell_queue_.push_back(record.id);
    }
  }
  queue_cv_.notify_all();
}

JobRecord JobManager::snapshot_locked(const ActiveJob& job) const {
  JobRecord r = job.record;
  if (job.has_progress) r.progress = progress_to_json(job.progress, seconds_since(job.started));
  if (job.simulation_progress.is_object()) r.progress = job.simulation_progress;
  return r;
}

std::optional<JobRecord> JobManager::get(const std::string& id) {
  if (shared_) return shared_->get(id);
  std::uint64_t deletions;
  {
    std::lock_guard lock(mutex_);
    if (const auto it = active_.find(id); it != active_.end()) return snapshot_locked(*it->second);
    if (const auto it = finished_.find(id); it != finished_.end()) return it->second;
    deletions = deletions_.load();
  }
  auto record = storage_.job(id);
  if (record && is_finished(record->status)) {
    std::lock_guard lock(mutex_);
    if (deletions_.load() == deletions && !active_.count(id)) {
      if (finished_.size() >= 4096) finished_.clear();  // a bound, not a policy: it refills from the storage
      finished_[id] = *record;
    }
  }
  return record;
}

JobPage JobManager::list(const ListQuery& query) {
  JobFilter filter;
  filter.statuses = query.statuses;
  filter.before_seq = query.before_seq;
  filter.limit = query.page_size;
  JobPage page = storage_.list(filter);
  std::lock_guard lock(mutex_);
  for (JobRecord& r : page.jobs)
    if (const auto it = active_.find(r.id); it != active_.end()) r = snapshot_locked(*it->second);
  return page;
}

JobRecord JobManager::cancel(const std::string& id) {
  if (shared_) return shared_->cancel(id);
  std::unique_lock lock(mutex_);
  const auto it = active_.find(id);
  if (it == active_.end()) {
    lock.unlock();
    const auto stored = storage_.job(id);
    if (!stored) throw JobError(JobErrorKind::kNotFound, "not_found", "there is no job " + id);
    throw JobError(JobErrorKind::kConflict, "already_finished", "job " + id + " has already " +
                                                (stored->status == JobStatus::kCancelled ? std::string("been cancelled")
                                                                                         : std::string("finished: ") +
                                                                                               to_string(stored->status)));
  }
  const std::shared_ptr<ActiveJob> job = it->second;
  // still in the queue: it ends here; taken from it by a worker that is storing its start, it is
  // stopped like a running job (its token is checked before the first evaluation)
  std::deque<std::string>& waiting = queue_for(job->record.kind);
  const auto queued = std::find(waiting.begin(), waiting.end(), id);
  if (job->record.status == JobStatus::kQueued && queued != waiting.end()) {
    waiting.erase(queued);
    job->record.status = JobStatus::kCancelled;
    job->record.cancel_requested = true;
    job->record.finished_at = now_ms();
    job->record.error = "cancelled by request before it started";
    const JobRecord record = job->record;
    storage_.update(record);  // under the lock: no reader sees it gone from memory but queued on disk
    active_.erase(it);
    lock.unlock();
    change_cv_.notify_all();
    metrics_.job_finished(to_string(record.kind), "cancelled", 0);
    transition_log(record, "queued");
    return record;
  }
  if (!job->record.cancel_requested) {
    job->record.cancel_requested = true;
    job->stop = StopReason::kUser;
    job->token.cancel();
    ++job->version;
    log_event(spdlog::level::info, "job_cancel_requested", {{"id", id}});
  }
  JobRecord record = snapshot_locked(*job);
  lock.unlock();
  change_cv_.notify_all();
  storage_.request_cancel(id);
  return record;
}

void JobManager::remove(const std::string& id) {
  if (shared_) {
    shared_->remove(id);
    ++deletions_;
    cache_.erase_prefix(id + "/");
    return;
  }
  std::lock_guard submit_lock(submit_mutex_);
  {
    std::lock_guard lock(mutex_);
    if (const auto it = active_.find(id); it != active_.end())
      throw JobError(JobErrorKind::kConflict, "job_active",
                     "job " + id + " is " + to_string(it->second->record.status) + "; cancel it before deleting it");
  }
  if (!storage_.remove(id)) throw JobError(JobErrorKind::kNotFound, "not_found", "there is no job " + id);
  {
    std::lock_guard lock(mutex_);
    ++deletions_;
    finished_.erase(id);
  }
  cache_.erase_prefix(id + "/");
  change_cv_.notify_all();
  log_event(spdlog::level::info, "job_deleted", {{"id", id}});
}

JobSnapshot JobManager::wait_for_change(const std::string& id, std::uint64_t seen, std::chrono::milliseconds timeout) {
  if (shared_) {
    JobSnapshot snap;
    shared_->wait_for_change(id, seen, timeout, snap.version, snap.job, stopping_);
    return snap;
  }
  const auto deadline = Clock::now() + timeout;
  std::unique_lock lock(mutex_);
  while (true) {
    const auto it = active_.find(id);
    if (it == active_.end()) break;  // finished (or deleted): read the storage below
    if (it->second->version != seen || stopping_ || Clock::now() >= deadline)
      return JobSnapshot{it->second->version, snapshot_locked(*it->second)};
    change_cv_.wait_until(lock, std::min(deadline, Clock::now() + std::chrono::milliseconds(500)));
  }
  lock.unlock();
  // A job out of memory never changes again, except by being deleted.
  return JobSnapshot{UINT64_MAX, get(id)};
}

std::size_t JobManager::queue_length() const {
  if (shared_) return shared_->queue_length();
  std::lock_guard lock(mutex_);
  return queue_.size();
}

std::size_t JobManager::study_cells_waiting() const {
  if (shared_) return shared_->study_cells_waiting();
  std::lock_guard lock(mutex_);
  return cell_queue_.size();
}

long JobManager::claims() const { return shared_ ? shared_->claims() : 0; }

int JobManager::busy_workers() const {
  if (shared_) return shared_->busy_workers();
  std::lock_guard lock(mutex_);
  return running_;
}

int JobManager::retry_after_s() const {
  // caller may hold mutex_: read without locking again (a racy estimate is fine)
  const double wait = mean_job_s_ * (static_cast<double>(queue_.size()) + 1) / std::max(1, config_.workers);
  return std::clamp(static_cast<int>(std::ceil(wait)), 1, 600);
}

void JobManager::worker_loop(int index) {
  while (true) {
    std::shared_ptr<ActiveJob> job;
    {
      std::unique_lock lock(mutex_);
      queue_cv_.wait(lock, [&] { return workers_stop_.load() || !queue_.empty() || !cell_queue_.empty(); });
      if (workers_stop_) return;
      std::deque<std::string>& next = queue_.empty() ? cell_queue_ : queue_;
      const std::string id = next.front();
      next.pop_front();
      const auto it = active_.find(id);
      if (it == active_.end()) continue;
      job = it->second;
    }
    run(job);
  }
}

void JobManager::watchdog_loop() {
  std::unique_lock lock(mutex_);
  while (!workers_stop_) {
    const auto now = Clock::now();
    for (auto& [id, job] : active_) {
      if (job->record.status == JobStatus::kRunning && job->stop == StopReason::kNone && now > job->deadline) {
        job->stop = StopReason::kDeadline;
        job->token.cancel();
        log_event(spdlog::level::warn, "job_deadline", {{"id", id}});
      }
    }
    idle_cv_.wait_for(lock, std::chrono::milliseconds(250));
  }
}

void JobManager::on_progress(ActiveJob& job, const Progress& p) {
  const auto now = Clock::now();
  json persisted;
  {
    std::lock_guard lock(mutex_);
    job.progress = p;
    job.has_progress = true;
    job.convergence.add(p);
    if (now - job.last_notify >= kNotifyInterval) {
      job.last_notify = now;
      ++job.version;
      change_cv_.notify_all();
    }
    if (now - job.last_persist >= kPersistInterval) {
      job.last_persist = now;
      persisted = progress_to_json(p, seconds_since(job.started));
    }
  }
  if (!persisted.is_null()) {
    try {
      storage_.save_progress(job.record.id, persisted);
    } catch (const std::exception& e) {
      log_event(spdlog::level::err, "storage_error", {{"id", job.record.id}, {"what", e.what()}});
    }
  }
}

JobOutcome JobManager::run_simulation(const std::shared_ptr<ActiveJob>& job, const JobRecord& record) {
  {
    std::lock_guard lock(mutex_);
    job->deadline = job->started + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                                       simulation_time_budget_s(record) + config_.job_deadline_margin_s));
  }
  ActiveJob* raw = job.get();
  return execute_simulation(record, storage_, config_.limits,
                            [this, raw](const json& p) { on_simulation_progress(*raw, p); }, &job->token);
}

void JobManager::on_simulation_progress(ActiveJob& job, const json& progress) {
  const auto now = Clock::now();
  bool persist = false;
  {
    std::lock_guard lock(mutex_);
    job.simulation_progress = progress;
    if (now - job.last_notify >= kNotifyInterval) {
      job.last_notify = now;
      ++job.version;
      change_cv_.notify_all();
    }
    if (now - job.last_persist >= kPersistInterval) {
      job.last_persist = now;
      persist = true;
    }
  }
  if (!persist) return;
  try {
    storage_.save_progress(job.record.id, progress);
  } catch (const std::exception& e) {
    log_event(spdlog::level::err, "storage_error", {{"id", job.record.id}, {"what", e.what()}});
  }
}

void JobManager::run(const std::shared_ptr<ActiveJob>& job) {
  // The start is stored before anyone is told: a client that saw `running` finds it so after a
  // crash too (re-queued with the interruption noted), not `queued` as if it had never started.
  JobRecord record;
  {
    std::lock_guard lock(mutex_);
    record = job->record;
    ++running_;
  }
  record.status = JobStatus::kRunning;
  record.started_at = now_ms();
  record.attempts += 1;  // `error` keeps a re-queue note until the job ends
  record.progress = nullptr;
  try {
    storage_.update(record);
  } catch (const std::exception& e) {
    log_event(spdlog::level::err, "storage_error", {{"id", record.id}, {"what", e.what()}});
  }
  {
    std::lock_guard lock(mutex_);
    job->record.status = record.status;
    job->record.started_at = record.started_at;
    job->record.attempts = record.attempts;
    job->record.progress = nullptr;
    job->convergence = ConvergenceHistory();
    job->simulation_progress = nullptr;
    job->started = Clock::now();
    job->deadline = job->started + std::chrono::hours(24 * 365);  // set once the request is read
    job->last_notify = job->last_persist = job->started;
    ++job->version;
    record = job->record;  // with a cancel that came in meanwhile
  }
  change_cv_.notify_all();
  transition_log(record, "queued");

  JobStatus status = JobStatus::kSucceeded;
  std::string error, result_text;
  json summary;
  if (record.kind == JobKind::kSimulation) {
    JobOutcome outcome = run_simulation(job, record);  // never throws
    status = outcome.status;
    error = std::move(outcome.error);
    result_text = std::move(outcome.result_document);
    summary = std::move(outcome.summary);
  } else
  try {
    JobRequest request = job_request_from_json(record.request, record.kind, config_.limits);
    if (record.warm_start_parameters.is_object()) {
      json p = record.warm_start_parameters;
      p["schema"] = io::kParametersSchema;
      request.request.warm_start = io::parameters_from_json(p, "warm_start");
    }
    // a sweep optimizes each speed once, and again from scratch when the warm start did not carry over
    const double optimizations = record.kind == JobKind::kSweep ? 2.0 * static_cast<double>(request.speeds.size())
                                 : record.kind == JobKind::kStudyCell ? 2.0  // warm, then cold when that fails
                                                                      : 1.0;
    {
      std::lock_guard lock(mutex_);
      job->deadline = job->started + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                                         request.request.solver.time_limit_s * optimizations + config_.job_deadline_margin_s));
    }
    ActiveJob* raw = job.get();
    const ProgressCallback progress = [this, raw](const Progress& p) { on_progress(*raw, p); };
    json doc;
    if (record.kind == JobKind::kStudyCell) {
      doc = run_study_cell(storage_, record, request, progress, &job->token);
    } else if (record.kind == JobKind::kOptimize) {
      const OptimizeResult r = optimize(request.request, progress, &job->token);
      doc = io::result_to_json(request.request, r);
    } else {
      // one chain of warm-started speeds per worker that is free now (this one included)
      const int chains = std::max(1, config_.workers - busy_workers() + 1);
      const std::vector<OptimizeResult> results = sweep(request.request, request.speeds, progress, &job->token, chains);
      std::vector<json> points;
      for (std::size_t i = 0; i < results.size() && i < request.speeds.size(); ++i) {
        OptimizeRequest at = request.request;
        at.speed = request.speeds[i];
        points.push_back(io::result_to_json(at, results[i]));
      }
      doc = io::sweep_to_json(request.request.coulomb_friction, points);
    }
    result_text = doc.dump(-1, ' ', false, json::error_handler_t::replace);
    summary = result_summary(doc, record.kind);
  } catch (const ApiError& e) {
    status = JobStatus::kFailed;
    error = std::string("the stored request is not valid on this server: ") + e.what();
  } catch (const io::DocumentError& e) {
    status = JobStatus::kFailed;
    error = std::string("invalid request: ") + e.what();
  } catch (const std::invalid_argument& e) {
    status = JobStatus::kFailed;
    error = std::string("invalid request: ") + e.what();
  } catch (const std::exception& e) {
    status = JobStatus::kFailed;
    error = std::string("internal error: ") + e.what();
  } catch (...) {
    status = JobStatus::kFailed;
    error = "internal error";
  }

  StopReason stop;
  double limit_s;
  {
    std::lock_guard lock(mutex_);
    stop = job->stop;
    limit_s = std::chrono::duration<double>(job->deadline - job->started).count() - config_.job_deadline_margin_s;
    record = snapshot_locked(*job);
    if (summary.is_object() && record.kind != JobKind::kSimulation) summary["convergence"] = job->convergence.to_json();
  }
  const double elapsed = seconds_since(job->started);
  switch (stop) {
    case StopReason::kNone: break;
    case StopReason::kUser:
      status = JobStatus::kCancelled;
      error = "cancelled by request";
      break;
    case StopReason::kShutdownCancel:
      status = JobStatus::kCancelled;
      error = "cancelled: the server shut down while the job was running";
      break;
    case StopReason::kShutdownRequeue:
      status = JobStatus::kQueued;
      error = "re-queued: the server shut down while the job was running";
      break;
    case StopReason::kDeadline: {
      char buf[160];
      std::snprintf(buf, sizeof buf, "stopped: still running %.0f s after its time limit of %.3g s", config_.job_deadline_margin_s,
                    limit_s);
      status = JobStatus::kFailed;
      error = buf;
      break;
    }
  }

  record.status = status;
  record.error = error;
  if (status == JobStatus::kQueued) {
    // a graceful stop does not count as an attempt (attempts detect crash loops)
    record.attempts = std::max(0, record.attempts - 1);
    record.started_at = 0;
    record.progress = nullptr;
  } else {
    record.finished_at = now_ms();
  }
  if (status == JobStatus::kSucceeded) record.summary = summary;
  try {
    if (status == JobStatus::kSucceeded) storage_.finish(record, result_text);
    else storage_.update(record);
  } catch (const std::exception& e) {
    log_event(spdlog::level::err, "storage_error", {{"id", record.id}, {"what", e.what()}});
    record.status = JobStatus::kFailed;
    record.error = std::string("storage error: ") + e.what();
    record.summary = nullptr;
    try {
      storage_.update(record);
    } catch (const std::exception&) {
      // the row stays `running`; the next start-up re-queues it
    }
  }
  {
    std::lock_guard lock(mutex_);
    active_.erase(record.id);
    --running_;
    if (status != JobStatus::kQueued) mean_job_s_ = 0.8 * mean_job_s_ + 0.2 * elapsed;
  }
  change_cv_.notify_all();
  idle_cv_.notify_all();
  if (status != JobStatus::kQueued) metrics_.job_finished(to_string(record.kind), to_string(record.status), elapsed);
  transition_log(record, "running");
}

void JobManager::shutdown(ShutdownMode mode, double grace_s) {
  stopping_ = true;
  if (shared_) {
    shared_->shutdown(mode, grace_s);
    return;
  }
  {
    std::lock_guard lock(mutex_);
    workers_stop_ = true;
  }
  queue_cv_.notify_all();
  change_cv_.notify_all();
  idle_cv_.notify_all();
  {
    std::unique_lock lock(mutex_);
    if (mode == ShutdownMode::kFinish && running_ > 0) {
      log_event(spdlog::level::info, "shutdown_waiting", {{"running", running_}, {"grace_s", grace_s}});
      idle_cv_.wait_for(lock, std::chrono::duration<double>(grace_s), [&] { return running_ == 0; });
    }
    for (auto& [id, job] : active_) {
      if (job->record.status != JobStatus::kRunning) continue;
      if (job->stop == StopReason::kNone || job->stop == StopReason::kDeadline)
        job->stop = mode == ShutdownMode::kCancel ? StopReason::kShutdownCancel : StopReason::kShutdownRequeue;
      job->token.cancel();
    }
  }
  for (std::thread& t : workers_) t.join();
  workers_.clear();
  idle_cv_.notify_all();
  if (watchdog_.joinable()) watchdog_.join();
}

void JobManager::transition_log(const JobRecord& job, const char* from) {
  json fields = {{"id", job.id}, {"kind", to_string(job.kind)}, {"status", to_string(job.status)}};
  if (from) fields["from"] = from;
  if (job.attempts) fields["attempt"] = job.attempts;
  if (!job.error.empty()) fields["reason"] = job.error;
  if (job.status == JobStatus::kSucceeded && job.summary.is_object()) {
    for (const char* key : {"feasible", "criterion", "status", "points"})
      if (job.summary.contains(key)) fields[key == std::string("status") ? "solver_status" : key] = job.summary[key];
  }
  log_event(job.status == JobStatus::kFailed ? spdlog::level::warn : spdlog::level::info, "job", fields);
}

}  // namespace gaitsynth::server
