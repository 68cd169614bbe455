// The embedded Storage: one SQLite file in WAL mode. One write connection, serialized by a mutex
// (every write of the service goes through it); readers take a connection of their own from a
// small pool, so reads never wait for a write (WAL).
#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <stdexcept>

#include "server/http_util.hpp"
#include "server/log.hpp"
#include "server/migrations.hpp"
#include "server/storage.hpp"

namespace gaitsynth::server {

namespace {

using json = nlohmann::json;

constexpr const char* kJobColumns =
    "seq, id, kind, status, request, warm_start_parameters, created_at, started_at, finished_at, attempts, progress, "
    "summary, error, cancel_requested";

// A cell: the job's columns (its request left out) and, last, its index in the study.
constexpr const char* kCellColumns =
    "j.seq, j.id, j.kind, j.status, NULL, j.warm_start_parameters, j.created_at, j.started_at, j.finished_at, "
    "j.attempts, j.progress, j.summary, j.error, j.cancel_requested, c.cell_index";

[[noreturn]] void fail(sqlite3* db, const std::string& what) {
  throw std::runtime_error("sqlite: " + what + ": " + (db ? sqlite3_errmsg(db) : "out of memory"));
}

void exec(sqlite3* db, const char* sql) {
  char* message = nullptr;
  if (sqlite3_exec(db, sql, nullptr, nullptr, &message) != SQLITE_OK) {
    const std::string text = message ? message : "unknown error";
    sqlite3_free(message);
    throw std::runtime_error(std::string("sqlite: ") + text);
  }
}

// A prepared statement, finalized on scope exit.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK) fail(db, "prepare");
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int i, std::int64_t v) {
    check(sqlite3_bind_int64(stmt_, i, v));
    return *this;
  }
  Statement& bind(int i, const std::string& v) {
    check(sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
    return *this;
  }
  Statement& bind_null(int i) {
    check(sqlite3_bind_null(stmt_, i));
    return *this;
  }
  // Text of a JSON value; SQL NULL for null.
  Statement& bind_json(int i, const json& v) {
    return v.is_null() ? bind_null(i) : bind(i, v.dump(-1, ' ', false, json::error_handler_t::replace));
  }
  Statement& bind_time(int i, TimestampMs t) { return t > 0 ? bind(i, t) : bind_null(i); }

  bool step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    fail(db_, "step");
  }
  void run() {
    while (step()) {
    }
  }
  // For the next run with new bindings.
  void reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }

  std::int64_t integer(int col) const { return sqlite3_column_int64(stmt_, col); }
  std::string text(int col) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, col));
    return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, col))) : std::string();
  }
  json json_column(int col) const {
    if (sqlite3_column_type(stmt_, col) == SQLITE_NULL) return nullptr;
    return json::parse(text(col), nullptr, /*allow_exceptions=*/false);
  }

 private:
  void check(int rc) {
    if (rc != SQLITE_OK) fail(db_, "bind");
  }
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

JobRecord job_from_row(const Statement& s) {
  JobRecord j;
  j.seq = s.integer(0);
  j.id = s.text(1);
  j.kind = parse_kind(s.text(2)).value_or(JobKind::kOptimize);
  j.status = parse_status(s.text(3)).value_or(JobStatus::kFailed);
  j.request = s.json_column(4);
  j.warm_start_parameters = s.json_column(5);
  j.created_at = s.integer(6);
  j.started_at = s.integer(7);
  j.finished_at = s.integer(8);
  j.attempts = static_cast<int>(s.integer(9));
  j.progress = s.json_column(10);
  j.summary = s.json_column(11);
  j.error = s.text(12);
  j.cancel_requested = s.integer(13) != 0;
  return j;
}

sqlite3* open_connection(const std::string& path, bool read_only) {
  sqlite3* db = nullptr;
  const int flags = (read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE) |
                    SQLITE_OPEN_NOMUTEX;  // each connection is used by one thread at a time
  if (sqlite3_open_v2(path.c_str(), &db, flags, nullptr) != SQLITE_OK) {
    const std::string message = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    throw std::runtime_error("cannot open " + path + ": " + message);
  }
  sqlite3_busy_timeout(db, 5000);
  exec(db, "PRAGMA foreign_keys = ON");
  return db;
}

class SqliteStorage final : public Storage {
 public:
  explicit SqliteStorage(const std::string& data_dir) {
    std::error_code ec;
    std::filesystem::create_directories(data_dir, ec);
    if (ec) throw std::runtime_error("cannot create the data directory " + data_dir + ": " + ec.message());
    lock_data_dir(data_dir);
    path_ = (std::filesystem::path(data_dir) / "gaitsynth.db").string();
    // SQLite takes a 0-byte file for a new database; it may as well be one cut short by accident
    if (std::filesystem::exists(path_, ec) && std::filesystem::file_size(path_, ec) == 0 && !ec)
      log_event(spdlog::level::warn, "store_empty_file",
                {{"path", path_},
                 {"advice", "the database file exists but is empty (0 bytes): starting with an empty store; "
                            "if it held jobs, stop and restore it from a backup"}});
    writer_ = open_connection(path_, false);
    check_integrity();
    exec(writer_, "PRAGMA journal_mode = WAL");
    exec(writer_, "PRAGMA synchronous = NORMAL");  // WAL: a crash of the process loses nothing committed
    migrate();
  }

  ~SqliteStorage() override {
    for (sqlite3* r : idle_readers_) sqlite3_close(r);
    if (writer_) sqlite3_close(writer_);
    if (lock_fd_ >= 0) close(lock_fd_);
  }

  int schema_version() const override { return kSchemaVersion; }

  void insert(JobRecord& job) override {
    std::lock_guard lock(write_mutex_);
    Statement s(writer_,
                "INSERT INTO jobs (id, kind, status, request, warm_start_parameters, created_at, started_at, "
                "finished_at, attempts, progress, summary, error, cancel_requested) "
                "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)");
    s.bind(1, job.id).bind(2, std::string(to_string(job.kind))).bind(3, std::string(to_string(job.status)));
    s.bind_json(4, job.request).bind_json(5, job.warm_start_parameters).bind(6, job.created_at);
    bind_mutable(s, job, 7);
    s.run();
    job.seq = sqlite3_last_insert_rowid(writer_);
    if (job.status == JobStatus::kQueued) signal_locked("queued");
  }

  void update(const JobRecord& job) override {
    std::lock_guard lock(write_mutex_);
    update_locked(job);
  }

  void save_progress(const std::string& id, const json& progress) override {
    std::lock_guard lock(write_mutex_);
    Statement s(writer_, "UPDATE jobs SET progress = ?1 WHERE id = ?2");
    s.bind_json(1, progress).bind(2, id).run();
  }

  void finish(const JobRecord& job, const std::string& result_document) override {
    std::lock_guard lock(write_mutex_);
    exec(writer_, "BEGIN IMMEDIATE");
    try {
      update_locked(job);
      Statement s(writer_, "INSERT OR REPLACE INTO results (job_id, document, etag) VALUES (?1, ?2, ?3)");
      s.bind(1, job.id).bind(2, result_document).bind(3, strong_etag(result_document)).run();
      exec(writer_, "COMMIT");
    } catch (...) {
      sqlite3_exec(writer_, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
  }

  void request_cancel(const std::string& id) override {
    std::lock_guard lock(write_mutex_);
    Statement s(writer_, "UPDATE jobs SET cancel_requested = 1 WHERE id = ?1 AND status = 'running'");
    s.bind(1, id).run();
  }

  bool remove(const std::string& id) override {
    std::lock_guard lock(write_mutex_);
    Statement s(writer_, "DELETE FROM jobs WHERE id = ?1");  // results follow (ON DELETE CASCADE)
    s.bind(1, id).run();
    return sqlite3_changes(writer_) > 0;
  }

  RecoveryReport recover_interrupted(int max_attempts, TimestampMs now) override {
    std::lock_guard lock(write_mutex_);
    RecoveryReport report;
    exec(writer_, "BEGIN IMMEDIATE");
    try {
      struct Interrupted {
        std::string id;
        int attempts;
        bool cancel;
      };
      std::vector<Interrupted> running;
      {
        Statement s(writer_, "SELECT id, attempts, cancel_requested FROM jobs WHERE status = 'running' ORDER BY seq");
        while (s.step()) running.push_back({s.text(0), static_cast<int>(s.integer(1)), s.integer(2) != 0});
      }
      for (const auto& [id, attempts, cancel] : running) {
        const std::string n = std::to_string(attempts) + " of " + std::to_string(max_attempts);
        if (cancel) {
          Statement s(writer_, "UPDATE jobs SET status = 'cancelled', finished_at = ?1, error = ?2 WHERE id = ?3");
          s.bind(1, now).bind(2, std::string("cancelled by request (the server stopped before the job did)"));
          s.bind(3, id).run();
          report.cancelled.push_back(id);
        } else if (attempts < max_attempts) {
          Statement s(writer_,
                      "UPDATE jobs SET status = 'queued', started_at = NULL, progress = NULL, error = ?1 WHERE id = ?2");
          s.bind(1, "interrupted: the server stopped while the job was running (attempt " + n + "); re-queued");
          s.bind(2, id).run();
          report.requeued.push_back(id);
        } else {
          Statement s(writer_, "UPDATE jobs SET status = 'failed', finished_at = ?1, error = ?2 WHERE id = ?3");
          s.bind(1, now);
          s.bind(2, "interrupted: the server stopped while the job was running (attempt " + n +
                        "); not retried, the attempts are used up");
          s.bind(3, id).run();
          report.failed.push_back(id);
        }
      }
      exec(writer_, "COMMIT");
    } catch (...) {
      sqlite3_exec(writer_, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
    return report;
  }

  void checkpoint() override {
    std::lock_guard lock(write_mutex_);
    sqlite3_wal_checkpoint_v2(writer_, nullptr, SQLITE_CHECKPOINT_TRUNCATE, nullptr, nullptr);
  }

  // --- the shared queue, in one process: the write mutex makes each step atomic -------------
  std::optional<ClaimedJob> claim(const std::string& worker, double lease_s) override {
    std::lock_guard lock(write_mutex_);
    const TimestampMs now = now_ms();
    std::string id;
    // single jobs before study cells (JobManager's queues do the same in one process), each by
    // its own partial index (named: SQLite's planner would rather scan the queued rows by status)
    for (const char* pick : {"SELECT id FROM jobs INDEXED BY jobs_queued_single WHERE status = 'queued' "
                             "AND kind <> 'study_cell' ORDER BY seq LIMIT 1",
                             "SELECT id FROM jobs INDEXED BY jobs_queued_cells WHERE status = 'queued' "
                             "AND kind = 'study_cell' ORDER BY seq LIMIT 1"}) {
      Statement s(writer_, pick);
      if (s.step()) {
        id = s.text(0);
        break;
      }
    }
    if (id.empty()) return std::nullopt;
    ClaimedJob claimed;
    claimed.lease_token = random_token();
    {
      Statement s(writer_,
                  "UPDATE jobs SET status = 'running', attempts = attempts + 1, started_at = ?1, progress = NULL, "
                  "lease_token = ?2, lease_expires_at = ?3, worker = ?4 WHERE id = ?5 AND status = 'queued'");
      s.bind(1, now).bind(2, claimed.lease_token).bind(3, now + lease_ms(lease_s)).bind(4, worker).bind(5, id).run();
    }
    Statement s(writer_, (std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?1").c_str());
    s.bind(1, id);
    s.step();
    claimed.record = job_from_row(s);
    return claimed;
  }

  LeaseState renew(const std::string& id, const std::string& token, double lease_s) override {
    std::lock_guard lock(write_mutex_);
    Statement s(writer_,
                "UPDATE jobs SET lease_expires_at = ?1 WHERE id = ?2 AND status = 'running' AND lease_token = ?3 "
                "RETURNING cancel_requested");
    s.bind(1, now_ms() + lease_ms(lease_s)).bind(2, id).bind(3, token);
    LeaseState state;
    if (s.step()) {
      state.held = true;
      state.cancel_requested = s.integer(0) != 0;
    }
    return state;
  }

  bool save_progress(const std::string& id, const std::string& token, const json& progress) override {
    std::lock_guard lock(write_mutex_);
    Statement s(writer_, "UPDATE jobs SET progress = ?1 WHERE id = ?2 AND status = 'running' AND lease_token = ?3");
    s.bind_json(1, progress).bind(2, id).bind(3, token).run();
    const bool held = sqlite3_changes(writer_) == 1;
    if (held) signal_locked("job:" + id);
    return held;
  }

  bool complete(const JobRecord& job, const std::string& token, const std::string* result_document) override {
    std::lock_guard lock(write_mutex_);
    exec(writer_, "BEGIN IMMEDIATE");
    try {
      Statement s(writer_,
                  "UPDATE jobs SET status = ?1, finished_at = ?2, progress = ?3, summary = ?4, error = ?5, "
                  "lease_token = NULL, lease_expires_at = NULL WHERE id = ?6 AND status = 'running' AND lease_token = ?7");
      s.bind(1, std::string(to_string(job.status))).bind_time(2, job.finished_at).bind_json(3, job.progress);
      s.bind_json(4, job.summary);
      if (job.error.empty()) s.bind_null(5);
      else s.bind(5, job.error);
      s.bind(6, job.id).bind(7, token).run();
      if (sqlite3_changes(writer_) != 1) {  // the lease is someone else's now: write nothing
        exec(writer_, "ROLLBACK");
        return false;
      }
      if (result_document) {
        Statement r(writer_, "INSERT OR REPLACE INTO results (job_id, document, etag) VALUES (?1, ?2, ?3)");
        r.bind(1, job.id).bind(2, *result_document).bind(3, strong_etag(*result_document)).run();
      }
      exec(writer_, "COMMIT");
    } catch (...) {
      sqlite3_exec(writer_, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
    signal_locked("job:" + job.id);
    return true;
  }

  bool release(const std::string& id, const std::string& token, const std::string& note) override {
    std::lock_guard lock(write_mutex_);
    Statement s(writer_,
                "UPDATE jobs SET status = 'queued', attempts = MAX(attempts - 1, 0), started_at = NULL, progress = NULL, "
                "error = ?1, lease_token = NULL, lease_expires_at = NULL, worker = NULL "
                "WHERE id = ?2 AND status = 'running' AND lease_token = ?3");
    s.bind(1, note).bind(2, id).bind(3, token).run();
    const bool held = sqlite3_changes(writer_) == 1;
    if (held) signal_locked("queued");
    return held;
  }

  bool cancel_queued(const std::string& id, const std::string& reason) override {
    std::lock_guard lock(write_mutex_);
    Statement s(writer_,
                "UPDATE jobs SET status = 'cancelled', cancel_requested = 1, finished_at = ?1, error = ?2 "
                "WHERE id = ?3 AND status = 'queued'");
    s.bind(1, now_ms()).bind(2, reason).bind(3, id).run();
    const bool done = sqlite3_changes(writer_) == 1;
    if (done) signal_locked("job:" + id);
    return done;
  }

  RecoveryReport reclaim_expired(int max_attempts) override {
    std::lock_guard lock(write_mutex_);
    RecoveryReport report;
    const TimestampMs now = now_ms();
    exec(writer_, "BEGIN IMMEDIATE");
    try {
      struct Expired {
        std::string id, worker;
        int attempts;
        bool cancel;
      };
      std::vector<Expired> expired;
      {
        Statement s(writer_,
                    "SELECT id, COALESCE(worker, ''), attempts, cancel_requested FROM jobs WHERE status = 'running' "
                    "AND (lease_expires_at IS NULL OR lease_expires_at < ?1) ORDER BY seq");
        s.bind(1, now);
        while (s.step()) expired.push_back({s.text(0), s.text(1), static_cast<int>(s.integer(2)), s.integer(3) != 0});
      }
      for (const Expired& e : expired) {
        const std::string why = "lease expired: worker " + (e.worker.empty() ? std::string("?") : e.worker) +
                                " stopped renewing it (attempt " + std::to_string(e.attempts) + " of " +
                                std::to_string(max_attempts) + ")";
        const char* status = e.cancel ? "cancelled" : e.attempts < max_attempts ? "queued" : "failed";
        Statement s(writer_,
                    "UPDATE jobs SET status = ?1, finished_at = ?2, started_at = ?3, progress = NULL, error = ?4, "
                    "lease_token = NULL, lease_expires_at = NULL, worker = NULL WHERE id = ?5");
        s.bind(1, std::string(status));
        if (e.cancel || e.attempts >= max_attempts) s.bind(2, now);
        else s.bind_null(2);
        s.bind_null(3);
        s.bind(4, why + (e.cancel ? "; it had been cancelled" : e.attempts < max_attempts ? "; re-queued"
                                                                                          : "; not retried, the attempts are used up"));
        s.bind(5, e.id).run();
        (e.cancel ? report.cancelled : e.attempts < max_attempts ? report.requeued : report.failed).push_back(e.id);
      }
      exec(writer_, "COMMIT");
    } catch (...) {
      sqlite3_exec(writer_, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
    leases_expired_ += static_cast<long>(report.requeued.size() + report.failed.size() + report.cancelled.size());
    if (!report.requeued.empty()) signal_locked("queued");
    return report;
  }

  void notify(const std::string& payload) override {
    std::lock_guard lock(write_mutex_);
    signal_locked(payload);
  }

  std::vector<std::string> wait_for_event(std::chrono::milliseconds timeout) override {
    // Like a LISTEN connection per thread: a thread sees every event since its first call.
    thread_local std::map<const SqliteStorage*, std::uint64_t> seen_by_thread;
    std::unique_lock lock(event_mutex_);
    const auto [it, first_call] = seen_by_thread.try_emplace(this, event_count_);
    std::uint64_t& seen = it->second;
    event_cv_.wait_for(lock, timeout, [&] { return event_count_ != seen; });
    const std::size_t fresh = static_cast<std::size_t>(std::min<std::uint64_t>(event_count_ - seen, events_.size()));
    seen = event_count_;
    return std::vector<std::string>(events_.end() - static_cast<std::ptrdiff_t>(fresh), events_.end());
  }

  long leases_expired() const override { return leases_expired_.load(); }
  const char* backend() const override { return "sqlite"; }

  std::optional<JobRecord> job(const std::string& id) override {
    Reader r(*this);
    Statement s(r.db, (std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?1").c_str());
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return job_from_row(s);
  }

  JobPage list(const JobFilter& filter) override {
    std::string sql = std::string("SELECT ") + kJobColumns + " FROM jobs WHERE 1";
    if (!filter.statuses.empty()) {
      sql += " AND status IN (";
      for (std::size_t i = 0; i < filter.statuses.size(); ++i) sql += i ? ", ?" : "?";
      sql += ")";
    }
    if (filter.before_seq) sql += " AND seq < ?";
    sql += " ORDER BY seq DESC LIMIT ?";
    Reader r(*this);
    Statement s(r.db, sql.c_str());
    int i = 1;
    for (JobStatus st : filter.statuses) s.bind(i++, std::string(to_string(st)));
    if (filter.before_seq) s.bind(i++, *filter.before_seq);
    s.bind(i, filter.limit + 1);
    JobPage page;
    while (s.step()) page.jobs.push_back(job_from_row(s));
    if (static_cast<int>(page.jobs.size()) > filter.limit) {
      page.jobs.pop_back();
      page.more = true;
    }
    return page;
  }

  std::vector<std::string> queued_ids() override {
    Reader r(*this);
    Statement s(r.db, "SELECT id FROM jobs WHERE status = 'queued' ORDER BY seq");
    std::vector<std::string> ids;
    while (s.step()) ids.push_back(s.text(0));
    return ids;
  }

  std::optional<StoredResult> result(const std::string& id) override {
    Reader r(*this);
    Statement s(r.db, "SELECT document, etag FROM results WHERE job_id = ?1");
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return StoredResult{s.text(0), s.text(1)};
  }

  std::string health_problem() override {
    try {
      Reader r(*this);
      Statement s(r.db, "SELECT seq FROM jobs ORDER BY seq DESC LIMIT 1");
      s.step();
      return "";
    } catch (const std::exception& e) {
      return e.what();
    }
  }

  // --- studies ----------------------------------------------------------------------------------
  void insert_study(StudyRecord& study, std::vector<JobRecord>& cells) override {
    std::lock_guard lock(write_mutex_);
    exec(writer_, "BEGIN IMMEDIATE");
    try {
      {
        Statement s(writer_, "INSERT INTO studies (id, spec, cells, created_at, cancel_requested) VALUES (?1, ?2, ?3, ?4, ?5)");
        s.bind(1, study.id).bind_json(2, study.spec).bind(3, study.cells).bind(4, study.created_at);
        s.bind(5, study.cancel_requested ? 1 : 0).run();
        study.seq = sqlite3_last_insert_rowid(writer_);
      }
      Statement job(writer_,
                    "INSERT INTO jobs (id, kind, status, request, warm_start_parameters, created_at, started_at, "
                    "finished_at, attempts, progress, summary, error, cancel_requested) "
                    "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)");
      Statement link(writer_, "INSERT INTO study_cells (job_id, study_id, cell_index) VALUES (?1, ?2, ?3)");
      for (std::size_t i = 0; i < cells.size(); ++i) {
        JobRecord& c = cells[i];
        job.bind(1, c.id).bind(2, std::string(to_string(c.kind))).bind(3, std::string(to_string(c.status)));
        job.bind_json(4, c.request).bind_json(5, c.warm_start_parameters).bind(6, c.created_at);
        bind_mutable(job, c, 7);
        job.run();
        job.reset();
        c.seq = sqlite3_last_insert_rowid(writer_);
        link.bind(1, c.id).bind(2, study.id).bind(3, static_cast<std::int64_t>(i));
        link.run();
        link.reset();
      }
      exec(writer_, "COMMIT");
    } catch (...) {
      sqlite3_exec(writer_, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
    signal_locked("queued");
  }

  std::optional<StudyRecord> study(const std::string& id) override {
    Reader r(*this);
    Statement s(r.db, "SELECT seq, id, spec, cells, created_at, cancel_requested FROM studies WHERE id = ?1");
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    StudyRecord st;
    st.seq = s.integer(0);
    st.id = s.text(1);
    st.spec = s.json_column(2);
    st.cells = static_cast<int>(s.integer(3));
    st.created_at = s.integer(4);
    st.cancel_requested = s.integer(5) != 0;
    return st;
  }

  std::vector<StudyCellJob> study_cells(const std::string& id, int first, int limit) override {
    Reader r(*this);
    Statement s(r.db, (std::string("SELECT ") + kCellColumns +
                       " FROM study_cells c JOIN jobs j ON j.id = c.job_id WHERE c.study_id = ?1 AND c.cell_index >= ?2 "
                       "ORDER BY c.cell_index LIMIT ?3")
                          .c_str());
    s.bind(1, id).bind(2, static_cast<std::int64_t>(first)).bind(3, static_cast<std::int64_t>(limit));
    std::vector<StudyCellJob> out;
    while (s.step()) out.push_back({static_cast<int>(s.integer(14)), job_from_row(s)});
    return out;
  }

  std::vector<StudyCellJob> succeeded_study_cells(const std::string& id, const std::vector<int>& indices) override {
    std::vector<StudyCellJob> out;
    if (indices.empty()) return out;
    std::string sql = std::string("SELECT ") + kCellColumns +
                      " FROM study_cells c JOIN jobs j ON j.id = c.job_id WHERE c.study_id = ?1 AND j.status = 'succeeded' "
                      "AND c.cell_index IN (";
    for (std::size_t i = 0; i < indices.size(); ++i) sql += i ? ", ?" : "?";
    sql += ") ORDER BY c.cell_index";
    Reader r(*this);
    Statement s(r.db, sql.c_str());
    s.bind(1, id);
    for (std::size_t i = 0; i < indices.size(); ++i) s.bind(static_cast<int>(i) + 2, static_cast<std::int64_t>(indices[i]));
    while (s.step()) out.push_back({static_cast<int>(s.integer(14)), job_from_row(s)});
    return out;
  }

  void request_study_cancel(const std::string& id) override {
    std::lock_guard lock(write_mutex_);
    Statement s(writer_, "UPDATE studies SET cancel_requested = 1 WHERE id = ?1");
    s.bind(1, id).run();
  }

  bool remove_study(const std::string& id) override {
    std::lock_guard lock(write_mutex_);
    exec(writer_, "BEGIN IMMEDIATE");
    bool removed = false;
    try {
      {
        Statement s(writer_, "DELETE FROM jobs WHERE id IN (SELECT job_id FROM study_cells WHERE study_id = ?1)");
        s.bind(1, id).run();
      }
      Statement s(writer_, "DELETE FROM studies WHERE id = ?1");
      s.bind(1, id).run();
      removed = sqlite3_changes(writer_) > 0;
      exec(writer_, "COMMIT");
    } catch (...) {
      sqlite3_exec(writer_, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
    return removed;
  }

  QueuedCounts count_queued() override {
    Reader r(*this);
    Statement s(r.db,
                "SELECT (SELECT COUNT(*) FROM jobs INDEXED BY jobs_queued_single WHERE status = 'queued' "
                "AND kind <> 'study_cell'), (SELECT COUNT(*) FROM jobs INDEXED BY jobs_queued_cells "
                "WHERE status = 'queued' AND kind = 'study_cell')");
    QueuedCounts counts;
    if (s.step()) counts = {static_cast<long>(s.integer(0)), static_cast<long>(s.integer(1))};
    return counts;
  }

  std::map<JobStatus, long> count_by_status() override {
    Reader r(*this);
    Statement s(r.db, "SELECT status, COUNT(*) FROM jobs GROUP BY status");
    std::map<JobStatus, long> counts;
    for (JobStatus st : kAllStatuses) counts[st] = 0;
    while (s.step())
      if (auto st = parse_status(s.text(0))) counts[*st] = static_cast<long>(s.integer(1));
    return counts;
  }

 private:
  // A read connection borrowed from the pool for one call.
  struct Reader {
    explicit Reader(SqliteStorage& owner) : owner(owner) {
      {
        std::lock_guard lock(owner.reader_mutex_);
        if (!owner.idle_readers_.empty()) {
          db = owner.idle_readers_.back();
          owner.idle_readers_.pop_back();
        }
      }
      if (!db) db = open_connection(owner.path_, true);
    }
    ~Reader() {
      std::lock_guard lock(owner.reader_mutex_);
      if (owner.idle_readers_.size() < 32) owner.idle_readers_.push_back(db);
      else sqlite3_close(db);
    }
    SqliteStorage& owner;
    sqlite3* db = nullptr;
  };

  // Another gaitsynth on the same data directory would corrupt nothing (SQLite locks) but would
  // run the same queued jobs twice; refuse to start instead. The kernel drops the lock on kill -9.
  void lock_data_dir(const std::string& data_dir) {
    const std::string lock_path = (std::filesystem::path(data_dir) / "gaitsynth.lock").string();
    lock_fd_ = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (lock_fd_ < 0) throw std::runtime_error("cannot open " + lock_path + ": " + std::strerror(errno));
    if (flock(lock_fd_, LOCK_EX | LOCK_NB) != 0)
      throw std::runtime_error("the data directory " + data_dir + " is in use by another gaitsynth serve");
  }

  // A damaged file would start "fine" and fail on the first listing or submission: refuse it
  // with the reason instead. quick_check reads every page but skips the index cross-checks.
  void check_integrity() {
    std::string problems;
    try {
      Statement s(writer_, "PRAGMA quick_check(5)");
      while (s.step()) {
        const std::string line = s.text(0);
        if (line == "ok") continue;
        problems += (problems.empty() ? "" : "; ") + line;
      }
    } catch (const std::exception& e) {  // e.g. "file is not a database"
      problems = e.what();
    }
    if (!problems.empty())
      throw std::runtime_error("the database " + path_ + " is damaged (PRAGMA quick_check: " + problems +
                               "); restore it from a backup, or move it away to start with an empty store");
  }

  void migrate() {
    int version = 0;
    {
      Statement s(writer_, "PRAGMA user_version");
      if (s.step()) version = static_cast<int>(s.integer(0));
    }
    if (version > kSchemaVersion)
      throw std::runtime_error("the database " + path_ + " has schema version " + std::to_string(version) +
                               ", newer than this gaitsynth's " + std::to_string(kSchemaVersion));
    if (version == 0) {
      Statement s(writer_, "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name NOT LIKE 'sqlite_%'");
      s.step();
      if (s.integer(0) != 0)
        throw std::runtime_error("the database " + path_ + " has tables but no gaitsynth schema version");
    }
    for (const Migration& m : migrations()) {
      if (m.version <= version) continue;
      if (m.sqlite_rebuilds_tables) exec(writer_, "PRAGMA foreign_keys = OFF");
      exec(writer_, "BEGIN IMMEDIATE");
      try {
        exec(writer_, std::string(m.sqlite).c_str());
        exec(writer_, ("PRAGMA user_version = " + std::to_string(m.version)).c_str());
        if (m.sqlite_rebuilds_tables) {
          Statement check(writer_, "PRAGMA foreign_key_check");
          if (check.step()) throw std::runtime_error("migration " + std::to_string(m.version) + " broke a reference");
        }
        exec(writer_, "COMMIT");
      } catch (...) {
        sqlite3_exec(writer_, "ROLLBACK", nullptr, nullptr, nullptr);
        if (m.sqlite_rebuilds_tables) sqlite3_exec(writer_, "PRAGMA foreign_keys = ON", nullptr, nullptr, nullptr);
        throw;
      }
      if (m.sqlite_rebuilds_tables) exec(writer_, "PRAGMA foreign_keys = ON");
    }
  }

  // Columns 7.. of INSERT, or the SET list of UPDATE, in one order.
  static void bind_mutable(Statement& s, const JobRecord& job, int first) {
    s.bind_time(first, job.started_at).bind_time(first + 1, job.finished_at).bind(first + 2, job.attempts);
    s.bind_json(first + 3, job.progress).bind_json(first + 4, job.summary);
    if (job.error.empty()) s.bind_null(first + 5);
    else s.bind(first + 5, job.error);
    s.bind(first + 6, job.cancel_requested ? 1 : 0);
  }

  void update_locked(const JobRecord& job) {
    Statement s(writer_,
                "UPDATE jobs SET status = ?1, started_at = ?2, finished_at = ?3, attempts = ?4, progress = ?5, "
                "summary = ?6, error = ?7, cancel_requested = ?8 WHERE id = ?9");
    s.bind(1, std::string(to_string(job.status)));
    bind_mutable(s, job, 2);
    s.bind(9, job.id).run();
  }

  static std::int64_t lease_ms(double lease_s) { return static_cast<std::int64_t>(lease_s * 1000.0); }

  // notify() in one process: the last few payloads and a counter that waiters compare.
  void signal_locked(const std::string& payload) {
    {
      std::lock_guard lock(event_mutex_);
      events_.push_back(payload);
      if (events_.size() > 64) events_.pop_front();
      ++event_count_;
    }
    event_cv_.notify_all();
  }

  std::mutex event_mutex_;
  std::condition_variable event_cv_;
  std::deque<std::string> events_;
  std::uint64_t event_count_ = 0;
  std::atomic<long> leases_expired_{0};

  std::string path_;
  int lock_fd_ = -1;
  sqlite3* writer_ = nullptr;
  std::mutex write_mutex_;
  std::mutex reader_mutex_;
  std::vector<sqlite3*> idle_readers_;
};

}  // namespace

std::unique_ptr<Storage> open_sqlite_storage(const std::string& data_dir) {
  return std::make_unique<SqliteStorage>(data_dir);
}

}  // namespace gaitsynth::server
