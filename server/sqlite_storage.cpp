// The embedded Storage: one SQLite file in WAL mode. One write connection, serialized by a mutex
// (every write of the service goes through it); readers take a connection of their own from a
// small pool, so reads never wait for a write (WAL).
#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <mutex>
#include <stdexcept>

#include "server/http_util.hpp"
#include "server/log.hpp"
#include "server/storage.hpp"

namespace gaitsynth::server {

namespace {

using json = nlohmann::json;

constexpr const char* kSchemaV1 = R"sql(
CREATE TABLE jobs (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT NOT NULL UNIQUE,
  kind TEXT NOT NULL CHECK (kind IN ('optimize', 'sweep')),
  status TEXT NOT NULL CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  request TEXT NOT NULL,
  warm_start_parameters TEXT,
  created_at INTEGER NOT NULL,
  started_at INTEGER,
  finished_at INTEGER,
  attempts INTEGER NOT NULL DEFAULT 0,
  progress TEXT,
  summary TEXT,
  error TEXT,
  cancel_requested INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX jobs_by_status ON jobs (status, seq);
CREATE TABLE results (
  job_id TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  document TEXT NOT NULL,
  etag TEXT NOT NULL
);
PRAGMA user_version = 1;
)sql";

constexpr const char* kJobColumns =
    "seq, id, kind, status, request, warm_start_parameters, created_at, started_at, finished_at, attempts, progress, "
    "summary, error, cancel_requested";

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
      exec(writer_, "BEGIN IMMEDIATE");
      try {
        exec(writer_, kSchemaV1);
        exec(writer_, "COMMIT");
      } catch (...) {
        sqlite3_exec(writer_, "ROLLBACK", nullptr, nullptr, nullptr);
        throw;
      }
    }
    // Later versions: `if (version < 2) { ALTER ...; PRAGMA user_version = 2; }` in one transaction.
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
