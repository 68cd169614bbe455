// Where jobs live between requests and across restarts. A small interface so that a networked
// database can stand in for the embedded SQLite one (sqlite_storage.cpp) when several machines
// share the work. Only the JobManager writes (one place); the HTTP layer only reads.
#pragma once

#include <chrono>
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

// A job taken from the queue by a worker: the record as claimed and the lease it holds.
struct ClaimedJob {
  JobRecord record;
  std::string lease_token;  // 32 hex digits, new at every claim
};

struct LeaseState {
  bool held = false;
  bool cancel_requested = false;
};

// A study (server/studies.cpp): its document as submitted and how many cells it has. The cells
// are jobs of kind study_cell, linked to the study by their index in its grid.
struct StudyRecord {
  std::int64_t seq = 0;
  std::string id;
  nlohmann::json spec;  // the study document as submitted
  int cells = 0;
  TimestampMs created_at = 0;
  bool cancel_requested = false;
};

// A cell as a study reads it: its index and its job (the request column left out).
struct StudyCellJob {
  int index = 0;
  JobRecord job;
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
  // Queued jobs by kind, each counted by its own partial index: the single jobs (what
  // --queue-length bounds) and the study cells waiting behind them.
  struct QueuedCounts {
    long single_jobs = 0, study_cells = 0;
  };
  virtual QueuedCounts count_queued() = 0;

  virtual int schema_version() const = 0;

  // The store's state for /healthz: empty when it answers reads, else what is wrong.
  virtual std::string health_problem() { return ""; }
  // --- the shared queue (docs/scale-out.md) --------------------------------------------------
  // The jobs table is the queue: any number of workers, in this process or on other machines,
  // take jobs from it. A claim gives the worker a lease (an expiry and a random token) that it
  // renews while it works; a job whose lease expired is taken back by reclaim_expired(). Every
  // write a worker makes about its job names the token and is refused (false) once the lease has
  // gone to someone else, so a paused or cut-off worker cannot overwrite its successor. Lease
  // times are kept on the store's clock (the PostgreSQL server's), never the worker's.

  // Takes the oldest queued job: running, attempts + 1, a fresh lease of `lease_s` held by
  // `worker`. nullopt when nothing is queued. Never hands one job to two callers.
  virtual std::optional<ClaimedJob> claim(const std::string& worker, double lease_s) = 0;
  // Extends the lease; `held` false when the lease is no longer this token's (expired and taken
  // again, finished, deleted). Also reports a cancel request so that the worker can stop.
  virtual LeaseState renew(const std::string& id, const std::string& token, double lease_s) = 0;
  // The job's progress, only while `token` holds the lease.
  virtual bool save_progress(const std::string& id, const std::string& token, const nlohmann::json& progress) = 0;
  // Ends the job (status, finished_at, error, summary of `job`) and, when `result_document` is not
  // null, stores the result in the same transaction; only while `token` holds the lease (false:
  // a stale writer, nothing written).
  virtual bool complete(const JobRecord& job, const std::string& token, const std::string* result_document) = 0;
  // Hands the job back to the queue (a worker stopping): queued, the attempt not counted.
  virtual bool release(const std::string& id, const std::string& token, const std::string& note) = 0;
  // Cancels a job that is still queued (atomically: false when a worker claimed it meanwhile).
  virtual bool cancel_queued(const std::string& id, const std::string& reason) = 0;
  // Jobs whose lease expired: cancelled when a cancel had been asked for, re-queued while
  // attempts < max_attempts, else failed with the reason.
  virtual RecoveryReport reclaim_expired(int max_attempts) = 0;
  // Wakes wait_for_event() in every process sharing this store (PostgreSQL NOTIFY); `payload` is a
  // job id or another short word. A hint only: a waiter always polls as well.
  virtual void notify(const std::string& payload) = 0;
  // Waits up to `timeout` for a notify() from any process; returns the payloads seen (possibly
  // none). Each calling thread gets its own listening connection.
  virtual std::vector<std::string> wait_for_event(std::chrono::milliseconds timeout) = 0;
  // How many leases reclaim_expired() took back since this process opened the store.
  virtual long leases_expired() const = 0;
  // "sqlite" or "postgresql"
  virtual const char* backend() const = 0;

  // --- studies (server/studies.cpp) ------------------------------------------------------------
  // Stores the study, its cells (queued jobs, whose `seq` it sets) and their links in one
  // transaction; `cells[i]` is cell i.
  virtual void insert_study(StudyRecord& study, std::vector<JobRecord>& cells) = 0;
  virtual std::optional<StudyRecord> study(const std::string& id) = 0;
  // Cells with index in [first, first + limit), in index order, without their request.
  virtual std::vector<StudyCellJob> study_cells(const std::string& id, int first, int limit) = 0;
  // The cells of these indices that succeeded (with their summaries), in index order.
  virtual std::vector<StudyCellJob> succeeded_study_cells(const std::string& id, const std::vector<int>& indices) = 0;
  virtual void request_study_cancel(const std::string& id) = 0;
  // Removes the study, its cells and their results; false when there was no such study.
  virtual bool remove_study(const std::string& id) = 0;
};

// Opens (creating if needed) `<data_dir>/gaitsynth.db`. Throws std::runtime_error with the reason
// (unwritable directory, a database from a newer gaitsynth, a file that fails PRAGMA quick_check
// or is no database...). An existing file of 0 bytes is taken as a new store, with a warning.
std::unique_ptr<Storage> open_sqlite_storage(const std::string& data_dir);

// Connects to `url` (postgresql://user@host:port/db?…), applies the migrations and checks the
// schema. Throws std::runtime_error with the reason (unreachable server, a newer schema...).
std::unique_ptr<Storage> open_postgres_storage(const std::string& url);

// Opens the store a --store / --data pair names: PostgreSQL when `store_url` is set, else SQLite
// in `data_dir`.
std::unique_ptr<Storage> open_storage(const std::string& store_url, const std::string& data_dir);

// 32 random hex digits (lease tokens).
std::string random_token();

// The schema version this build writes (the last migration of server/migrations.cpp).
inline constexpr int kSchemaVersion = 5;

}  // namespace gaitsynth::server
