// A job as the service stores and reports it (docs/api.md §4): what was asked, where it is in its life
// (queued → running → succeeded | failed | cancelled), its latest progress and, once finished, a
// summary of its result. The result document itself is stored apart (Storage::result).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace gaitsynth::server {

enum class JobStatus { kQueued, kRunning, kSucceeded, kFailed, kCancelled };
enum class JobKind { kOptimize, kSweep, kSimulation, kStudyCell };

inline constexpr std::array<JobStatus, 5> kAllStatuses = {JobStatus::kQueued, JobStatus::kRunning,
                                                          JobStatus::kSucceeded, JobStatus::kFailed,
                                                          JobStatus::kCancelled};

constexpr const char* to_string(JobStatus s) {
  switch (s) {
    case JobStatus::kQueued: return "queued";
    case JobStatus::kRunning: return "running";
    case JobStatus::kSucceeded: return "succeeded";
    case JobStatus::kFailed: return "failed";
    case JobStatus::kCancelled: return "cancelled";
  }
  return "?";
}

constexpr const char* to_string(JobKind k) {
  switch (k) {
    case JobKind::kSweep: return "sweep";
    case JobKind::kSimulation: return "simulation";  // a closed-loop run of another job's gait
    case JobKind::kStudyCell: return "study_cell";    // one combination of a study
    case JobKind::kOptimize: break;
  }
  return "optimize";
}

inline std::optional<JobStatus> parse_status(std::string_view s) {
  for (JobStatus st : kAllStatuses)
    if (s == to_string(st)) return st;
  return std::nullopt;
}

inline std::optional<JobKind> parse_kind(std::string_view s) {
  if (s == "optimize") return JobKind::kOptimize;
  if (s == "sweep") return JobKind::kSweep;
  if (s == "simulation") return JobKind::kSimulation;
  if (s == "study_cell") return JobKind::kStudyCell;
  return std::nullopt;
}

constexpr bool is_finished(JobStatus s) {
  return s == JobStatus::kSucceeded || s == JobStatus::kFailed || s == JobStatus::kCancelled;
}

// Milliseconds since the Unix epoch (UTC); 0 = not yet.
using TimestampMs = std::int64_t;

struct JobRecord {
  std::int64_t seq = 0;           // insertion order, assigned by the storage; the paging cursor
  std::string id;                 // 32 lowercase hex digits
  JobKind kind = JobKind::kOptimize;
  JobStatus status = JobStatus::kQueued;
  nlohmann::json request;         // the request body as submitted (validated)
  nlohmann::json warm_start_parameters;  // resolved at submission (null when none)
  TimestampMs created_at = 0, started_at = 0, finished_at = 0;
  int attempts = 0;               // times a worker started it (a restart may re-queue it)
  nlohmann::json progress;        // last progress (object or null)
  nlohmann::json summary;         // result summary of a succeeded job (object or null)
  std::string error;              // why it failed or was cancelled; a re-queue note while queued
  bool cancel_requested = false;
};

}  // namespace gaitsynth::server
