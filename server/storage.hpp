// Where jobs live between requests and across restarts. A small interface so that a networked
// database can stand in for the embedded SQLite one (sqlite_storage.cpp) when several machines
// share the work. Only the JobManager writes (one place); the HTTP layer only reads.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "server/job.hpp"

namespace gaitsynth::server {

struct JobFilter {
  std::vector<JobStatus> statuses;        // empty: every status
  std::optional<std::int64_t> before_seq;  // only jobs inserted before this one
  int limit = 20;
};

struct JobPage {
  std::vector<JobRecord> jobs;  // newest first
  bool more = false;            // older jobs match the filter too
};

struct StoredResult {
  std::string document;  // gaitsynth.result/1 or gaitsynth.sweep/1, exactly as served
  std::string etag;      // strong ETag of `document`, quoted
};

// What start-up found of jobs that were running when the previous process died.
struct RecoveryReport {
  std::vector<std::string> requeued;
  std::vector<std::string> failed;
  std::vector<std::string> cancelled;
};

class Storage {
 public:
  virtual ~Storage() = default;

  // --- writes ---------------------------------------------------------------------------------
  // Stores a new job and sets its `seq`.
  virtual void insert(JobRecord& job) = 0;
  // Rewrites the mutable columns (status, times, attempts, progress, summary, error, cancel flag).
  virtual void update(const JobRecord& job) = 0;
  // Only the progress column (frequent, small).
  virtual void save_progress(const std::string& id, const nlohmann::json& progress) = 0;
  // `update` plus the result document, in one transaction.
  virtual void finish(const JobRecord& job, const std::string& result_document) = 0;
  // Sets the cancel flag of a running job only (so that a restart cancels it instead of re-queueing).
  virtual void request_cancel(const std::string& id) = 0;
  // Removes a job and its result; false when there was no such job.
  virtual bool remove(const std::string& id) = 0;
  // Jobs left `running` by a process that died: cancelled when a cancel had been asked for,
  // re-queued while attempts < max_attempts, else failed with the reason. Run once at start-up,
  // before any worker starts.
  virtual RecoveryReport recover_interrupted(int max_attempts, TimestampMs now) = 0;
  // Flushes the write-ahead log into the database file (shutdown).
  virtual void checkpoint() = 0;

  // --- reads (any thread) ---------------------------------------------------------------------
  virtual std::optional<JobRecord> job(const std::string& id) = 0;
  virtual JobPage list(const JobFilter& filter) = 0;
  virtual std::vector<std::string> queued_ids() = 0;  // in submission order
  virtual std::optional<StoredResult> result(const std::string& id) = 0;
  virtual std::map<JobStatus, long> count_by_status() = 0;

  virtual int schema_version() const = 0;

  // The store's state for /healthz: empty when it answers reads, else what is wrong.
  virtual std::string health_problem() { return ""; }
};

// Opens (creating if needed) `<data_dir>/gaitsynth.db`. Throws std::runtime_error with the reason
// (unwritable directory, a database from a newer gaitsynth, a file that fails PRAGMA quick_check
// or is no database...). An existing file of 0 bytes is taken as a new store, with a warning.
std::unique_ptr<Storage> open_sqlite_storage(const std::string& data_dir);

// The schema version this build writes (PRAGMA user_version).
inline constexpr int kSchemaVersion = 1;

}  // namespace gaitsynth::server
