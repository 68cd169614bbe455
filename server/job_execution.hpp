// Running one stored job: the request as stored, through the engine, to a result document. Used
// by the queue workers (server/queue_worker.cpp) in `serve` and in `gaitsynth worker`, so that a
// job gives the same document wherever it runs.
#pragma once

#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/optimizer.hpp"
#include "server/job.hpp"
#include "server/requests.hpp"

namespace gaitsynth::server {

struct JobOutcome {
  JobStatus status = JobStatus::kSucceeded;  // succeeded or failed (stops are the caller's)
  std::string error;
  std::string result_document;               // when succeeded
  nlohmann::json summary;
};

// Seconds the job may run before a watchdog stops it: its time limit per optimization (a sweep
// runs up to two per speed) plus `margin_s`. Throws like job_request_from_json.
double job_time_budget_s(const JobRecord& record, const RequestLimits& limits, double margin_s);

// Runs `work` on an outcome that starts as succeeded; whatever it throws becomes a failed outcome
// whose error says which kind of failure it was (a stored request this server no longer accepts, a
// bad document, an internal error). Every kind of job runs through it, so none can throw.
JobOutcome guarded_outcome(const std::function<void(JobOutcome&)>& work);

// Runs the job to its end (or until `cancel` fires). Never throws: a bad stored request or an
// engine error is a failed outcome with the reason.
JobOutcome execute_job(const JobRecord& record, const RequestLimits& limits, const ProgressCallback& progress,
                       CancelToken* cancel);

// Limits for a worker that runs what an API process accepted: the caps are the API's business,
// so a worker takes every request within the widest settings.
RequestLimits worker_limits();

}  // namespace gaitsynth::server
