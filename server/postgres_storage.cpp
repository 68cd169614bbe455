// The networked Storage: PostgreSQL 15 through libpqxx 6.4, shared by any number of `serve` and
// `worker` processes on any machines (docs/scale-out.md). libpqxx does no locking, so every
// thread gets a connection of its own (made on first use, dropped and made again when the server
// went away); a thread that waits for notifications holds a second one that LISTENs.
//
// The queue follows the usual PostgreSQL pattern (a CTE picking the oldest queued row with
// FOR UPDATE SKIP LOCKED, then an UPDATE), with the final write fenced by the lease token: the
// UPDATE names the token and its row count decides whether the result is stored at all.
#include <pqxx/pqxx>

#include <array>
#include <atomic>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "server/http_util.hpp"
#include "server/migrations.hpp"
#include "server/storage.hpp"

namespace gaitsynth::server {

namespace {

using json = nlohmann::json;

constexpr const char* kChannel = "gaitsynth_jobs";
// Lease times on the server's clock, so that workers on machines with skewed clocks agree.
#define GS_NOW_MS "(EXTRACT(EPOCH FROM clock_timestamp()) * 1000)::BIGINT"

constexpr const char* kJobColumns =
    "seq, id, kind, status, request, warm_start_parameters, created_at, started_at, finished_at, attempts, progress, "
    "summary, error, cancel_requested";

// A cell: the job's columns (its request left out) and, last, its index in the study.
constexpr const char* kCellColumns =
    "j.seq, j.id, j.kind, j.status, NULL, j.warm_start_parameters, j.created_at, j.started_at, j.finished_at, "
    "j.attempts, j.progress, j.summary, j.error, j.cancel_requested, c.cell_index";

// SQL NULL for an empty text (libpqxx binds a null `const char*` as NULL).
const char* nullable(const std::string& s) { return s.empty() ? nullptr : s.c_str(); }
std::string json_text(const json& v) {
  return v.is_null() ? std::string() : v.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string text(const pqxx::field& f) { return f.is_null() ? std::string() : f.as<std::string>(); }
std::int64_t integer(const pqxx::field& f) { return f.is_null() ? 0 : f.as<std::int64_t>(); }
json json_field(const pqxx::field& f) {
  if (f.is_null()) return nullptr;
  return json::parse(f.as<std::string>(), nullptr, /*allow_exceptions=*/false);
}

JobRecord job_from_row(const pqxx::row& r) {
  JobRecord j;
  j.seq = integer(r[0]);
  j.id = text(r[1]);
  j.kind = parse_kind(text(r[2])).value_or(JobKind::kOptimize);
  j.status = parse_status(text(r[3])).value_or(JobStatus::kFailed);
  j.request = json_field(r[4]);
  j.warm_start_parameters = json_field(r[5]);
  j.created_at = integer(r[6]);
  j.started_at = integer(r[7]);
  j.finished_at = integer(r[8]);
  j.attempts = static_cast<int>(integer(r[9]));
  j.progress = json_field(r[10]);
  j.summary = json_field(r[11]);
  j.error = text(r[12]);
  j.cancel_requested = integer(r[13]) != 0;
  return j;
}

std::int64_t lease_ms(double lease_s) { return static_cast<std::int64_t>(lease_s * 1000.0); }

// Receives NOTIFY payloads on a listening connection.
class Receiver final : public pqxx::notification_receiver {
 public:
  Receiver(pqxx::connection_base& c, std::vector<std::string>& out) : pqxx::notification_receiver(c, kChannel), out_(out) {}
  void operator()(const std::string& payload, int) override { out_.push_back(payload); }

 private:
  std::vector<std::string>& out_;
};

struct Listener {
  std::vector<std::string> received;
  std::unique_ptr<pqxx::connection> connection;
  std::unique_ptr<Receiver> receiver;  // destroyed before the connection (declared after it)
};

class PostgresStorage final : public Storage {
 public:
  explicit PostgresStorage(std::string url) : url_(with_defaults(std::move(url))) {
    try {
      with_connection([&](pqxx::connection& c) {
        migrate(c);
        return 0;
      });
    } catch (const pqxx::failure& e) {
      throw std::runtime_error(std::string("postgresql: ") + e.what());
    }
  }

  int schema_version() const override { return kSchemaVersion; }
  const char* backend() const override { return "postgresql"; }
  long leases_expired() const override { return leases_expired_.load(); }

  void insert(JobRecord& job) override {
    job.seq = with_connection([&](pqxx::connection& c) {
      pqxx::work w(c);
      const pqxx::result r = w.exec_params(
          "INSERT INTO jobs (id, kind, status, request, warm_start_parameters, created_at, started_at, finished_at, "
          "attempts, progress, summary, error, cancel_requested) VALUES ($1, $2, $3, $4, $5, $6, NULLIF($7::BIGINT, 0), "
          "NULLIF($8::BIGINT, 0), $9, $10, $11, $12, $13) RETURNING seq",
          job.id, to_string(job.kind), to_string(job.status), json_text(job.request),
          nullable_json(job.warm_start_parameters), job.created_at, job.started_at, job.finished_at, job.attempts,
          nullable_json(job.progress), nullable_json(job.summary), nullable(job.error), job.cancel_requested ? 1 : 0);
      if (job.status == JobStatus::kQueued) w.exec_params("SELECT pg_notify($1, 'queued')", kChannel);
      w.commit();
      return integer(r[0][0]);
    });
  }

  void update(const JobRecord& job) override {
    with_connection([&](pqxx::connection& c) {
      pqxx::work w(c);
      update_in(w, job);
      w.commit();
      return 0;
    });
  }

  void save_progress(const std::string& id, const json& progress) override {
    exec_notify("UPDATE jobs SET progress = $2 WHERE id = $1", id, nullable_json(progress));
  }

  void finish(const JobRecord& job, const std::string& result_document) override {
    with_connection([&](pqxx::connection& c) {
      pqxx::work w(c);
      update_in(w, job);
      insert_result(w, job.id, result_document);
      w.commit();
      return 0;
    });
  }

  void request_cancel(const std::string& id) override {
    exec_notify("UPDATE jobs SET cancel_requested = 1 WHERE id = $1 AND status = 'running'", id);
  }

  bool remove(const std::string& id) override {
    return with_connection([&](pqxx::connection& c) {
      pqxx::work w(c);
      const pqxx::result r = w.exec_params("DELETE FROM jobs WHERE id = $1", id);  // results follow (CASCADE)
      w.exec_params("SELECT pg_notify($1, $2)", kChannel, "job:" + id);
      w.commit();
      return r.affected_rows() > 0;
    });
  }

  // Other processes may be running jobs right now: only expired leases are taken back.
  RecoveryReport recover_interrupted(int max_attempts, TimestampMs) override { return reclaim_expired(max_attempts); }

  void checkpoint() override {}

  std::optional<ClaimedJob> claim(const std::string& worker, double lease_s) override {
    ClaimedJob claimed;
    claimed.lease_token = random_token();
    return with_connection([&](pqxx::connection& c) -> std::optional<ClaimedJob> {
      pqxx::work w(c);
      // single jobs before study cells (JobManager's queues do the same in one process), each by
      // its own partial index; the cells' lookup is skipped (a one-time filter) when a single job
      // was found, so one statement claims either
      const pqxx::result r = w.exec_params(
          std::string("WITH single AS (SELECT seq FROM jobs WHERE status = 'queued' AND kind <> 'study_cell' "
                      "ORDER BY seq LIMIT 1 FOR UPDATE SKIP LOCKED), "
                      "cell AS (SELECT seq FROM jobs WHERE status = 'queued' AND kind = 'study_cell' "
                      "AND NOT EXISTS (SELECT 1 FROM single) ORDER BY seq LIMIT 1 FOR UPDATE SKIP LOCKED), "
                      "next AS (SELECT seq FROM single UNION ALL SELECT seq FROM cell) "
                      "UPDATE jobs SET status = 'running', attempts = jobs.attempts + 1, started_at = " GS_NOW_MS
                      ", progress = NULL, lease_token = $1, lease_expires_at = " GS_NOW_MS " + $2::BIGINT, worker = $3 "
                      "FROM next WHERE jobs.seq = next.seq RETURNING ") +
              prefixed_columns(),
          claimed.lease_token, lease_ms(lease_s), worker);
      w.commit();
      if (r.empty()) return std::nullopt;
      claimed.record = job_from_row(r[0]);
      return claimed;
    });
  }

  LeaseState renew(const std::string& id, const std::string& token, double lease_s) override {
    return with_connection([&](pqxx::connection& c) {
      pqxx::work w(c);
      const pqxx::result r = w.exec_params(
          "UPDATE jobs SET lease_expires_at = " GS_NOW_MS " + $3::BIGINT "
          "WHERE id = $1 AND status = 'running' AND lease_token = $2 RETURNING cancel_requested",
          id, token, lease_ms(lease_s));
      w.commit();
      LeaseState state;
      if (!r.empty()) {
        state.held = true;
        state.cancel_requested = integer(r[0][0]) != 0;
      }
      return state;
    });
  }

  bool save_progress(const std::string& id, const std::string& token, const json& progress) override {
    return exec_notify("UPDATE jobs SET progress = $3 WHERE id = $1 AND status = 'running' AND lease_token = $2", id,
                       token, nullable_json(progress)) == 1;
  }

  bool complete(const JobRecord& job, const std::string& token, const std::string* result_document) override {
    return with_connection([&](pqxx::connection& c) {
      pqxx::work w(c);
      const pqxx::result r = w.exec_params(
          "UPDATE jobs SET status = $3, finished_at = NULLIF($4::BIGINT, 0), progress = $5, summary = $6, error = $7, "
          "lease_token = NULL, lease_expires_at = NULL WHERE id = $1 AND status = 'running' AND lease_token = $2",
          job.id, token, to_string(job.status), job.finished_at, nullable_json(job.progress), nullable_json(job.summary),
          nullable(job.error));
      if (r.affected_rows() != 1) return false;  // a stale writer: the transaction is dropped unwritten
      if (result_document) insert_result(w, job.id, *result_document);
      w.exec_params("SELECT pg_notify($1, $2)", kChannel, "job:" + job.id);
      w.commit();
      return true;
    });
  }

  bool release(const std::string& id, const std::string& token, const std::string& note) override {
    return with_connection([&](pqxx::connection& c) {
      pqxx::work w(c);
      const pqxx::result r = w.exec_params(
          "UPDATE jobs SET status = 'queued', attempts = GREATEST(attempts - 1, 0), started_at = NULL, progress = NULL, "
          "error = $3, lease_token = NULL, lease_expires_at = NULL, worker = NULL "
          "WHERE id = $1 AND status = 'running' AND lease_token = $2",
          id, token, note);
      if (r.affected_rows() != 1) return false;
      w.exec_params("SELECT pg_notify($1, 'queued')", kChannel);
      w.commit();
      return true;
    });
  }

  bool cancel_queued(const std::string& id, const std::string& reason) override {
    return exec_notify("UPDATE jobs SET status = 'cancelled', cancel_requested = 1, finished_at = " GS_NOW_MS
                       ", error = $2 WHERE id = $1 AND status = 'queued'",
                       id, reason) == 1;
  }

  RecoveryReport reclaim_expired(int max_attempts) override {
    return with_connection([&](pqxx::connection& c) {
      pqxx::work w(c);
      // SKIP LOCKED: a lease being renewed or completed right now is not expired.
      const pqxx::result r = w.exec_params(
          "WITH expired AS (SELECT seq, cancel_requested <> 0 AS cancel, attempts < $1::INTEGER AS retry, "
          "'lease expired: worker ' || COALESCE(worker, '?') || ' stopped renewing it (attempt ' || attempts || "
          "' of ' || $1::INTEGER || ')' AS why FROM jobs WHERE status = 'running' AND "
          "(lease_expires_at IS NULL OR lease_expires_at < " GS_NOW_MS ") FOR UPDATE SKIP LOCKED) "
          "UPDATE jobs SET status = CASE WHEN cancel THEN 'cancelled' WHEN retry THEN 'queued' ELSE 'failed' END, "
          "finished_at = CASE WHEN retry AND NOT cancel THEN NULL ELSE " GS_NOW_MS " END, started_at = NULL, "
          "progress = NULL, error = why || CASE WHEN cancel THEN '; it had been cancelled' WHEN retry THEN "
          "'; re-queued' ELSE '; not retried, the attempts are used up' END, "
          "lease_token = NULL, lease_expires_at = NULL, worker = NULL "
          "FROM expired WHERE jobs.seq = expired.seq RETURNING jobs.id, jobs.status",
          max_attempts);
      RecoveryReport report;
      for (const pqxx::row& row : r) {
        const std::string status = text(row[1]);
        (status == "queued" ? report.requeued : status == "failed" ? report.failed : report.cancelled)
            .push_back(text(row[0]));
      }
      if (!report.requeued.empty()) w.exec_params("SELECT pg_notify($1, 'queued')", kChannel);
      w.commit();
      leases_expired_ += static_cast<long>(r.size());
      return report;
    });
  }

  void notify(const std::string& payload) override {
    with_connection([&](pqxx::connection& c) {
      pqxx::work w(c);
      w.exec_params("SELECT pg_notify($1, $2)", kChannel, payload);
      w.commit();
      return 0;
    });
  }

  std::vector<std::string> wait_for_event(std::chrono::milliseconds timeout) override {
    Listener* l = listener();
    if (!l) {
      std::this_thread::sleep_for(timeout);  // the server is away; the caller polls after this
      return {};
    }
    try {
      l->connection->get_notifs();
      if (l->received.empty()) {
        const long ms = static_cast<long>(timeout.count());
        l->connection->await_notification(ms / 1000, (ms % 1000) * 1000);
      }
    } catch (const pqxx::broken_connection&) {
      drop_listener();
      return {"reconnected"};  // notifications sent meanwhile are lost: the caller re-polls
    }
    std::vector<std::string> out;
    out.swap(l->received);
    return out;
  }

  std::optional<JobRecord> job(const std::string& id) override {
    return with_connection([&](pqxx::connection& c) -> std::optional<JobRecord> {
      pqxx::read_transaction t(c);
      const pqxx::result r = t.exec_params(std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = $1", id);
      if (r.empty()) return std::nullopt;
      return job_from_row(r[0]);
    });
  }

  JobPage list(const JobFilter& filter) override {
    std::string statuses;
    const std::string before = filter.before_seq ? std::to_string(*filter.before_seq) : std::string();
    for (JobStatus st : filter.statuses) statuses += (statuses.empty() ? "" : ",") + std::string(to_string(st));
    return with_connection([&](pqxx::connection& c) {
      pqxx::read_transaction t(c);
      const pqxx::result r = t.exec_params(
          std::string("SELECT ") + kJobColumns +
              " FROM jobs WHERE ($1::TEXT IS NULL OR status = ANY (string_to_array($1, ','))) "
              "AND ($2::BIGINT IS NULL OR seq < $2) ORDER BY seq DESC LIMIT $3",
          nullable(statuses), nullable(before),
          filter.limit + 1);
      JobPage page;
      for (const pqxx::row& row : r) page.jobs.push_back(job_from_row(row));
      if (static_cast<int>(page.jobs.size()) > filter.limit) {
        page.jobs.pop_back();
        page.more = true;
      }
      return page;
    });
  }

  std::vector<std::string> queued_ids() override {
    return with_connection([&](pqxx::connection& c) {
      pqxx::read_transaction t(c);
      std::vector<std::string> ids;
      for (const pqxx::row& row : t.exec("SELECT id FROM jobs WHERE status = 'queued' ORDER BY seq"))
        ids.push_back(text(row[0]));
      return ids;
    });
  }

  std::optional<StoredResult> result(const std::string& id) override {
    return with_connection([&](pqxx::connection& c) -> std::optional<StoredResult> {
      pqxx::read_transaction t(c);
      const pqxx::result r = t.exec_params("SELECT document, etag FROM results WHERE job_id = $1", id);
      if (r.empty()) return std::nullopt;
      return StoredResult{text(r[0][0]), text(r[0][1])};
    });
  }

  QueuedCounts count_queued() override {
    return with_connection([&](pqxx::connection& c) {
      pqxx::read_transaction t(c);
      const pqxx::row row =
          t.exec1("SELECT (SELECT COUNT(*) FROM jobs WHERE status = 'queued' AND kind <> 'study_cell'), "
                  "(SELECT COUNT(*) FROM jobs WHERE status = 'queued' AND kind = 'study_cell')");
      return QueuedCounts{static_cast<long>(integer(row[0])), static_cast<long>(integer(row[1]))};
    });
  }

  std::map<JobStatus, long> count_by_status() override {
    return with_connection([&](pqxx::connection& c) {
      pqxx::read_transaction t(c);
      std::map<JobStatus, long> counts;
      for (JobStatus st : kAllStatuses) counts[st] = 0;
      for (const pqxx::row& row : t.exec("SELECT status, COUNT(*) FROM jobs GROUP BY status"))
        if (auto st = parse_status(text(row[0]))) counts[*st] = static_cast<long>(integer(row[1]));
      return counts;
    });
  }

  // --- studies ----------------------------------------------------------------------------------
  void insert_study(StudyRecord& study, std::vector<JobRecord>& cells) override {
    with_connection([&](pqxx::connection& c) {
      pqxx::work w(c);
      study.seq = integer(w.exec_params("INSERT INTO studies (id, spec, cells, created_at, cancel_requested) VALUES "
                                        "($1, $2, $3, $4, $5) RETURNING seq",
                                        study.id, json_text(study.spec), study.cells, study.created_at,
                                        study.cancel_requested ? 1 : 0)[0][0]);
      for (std::size_t i = 0; i < cells.size(); ++i) {
        JobRecord& job = cells[i];
        job.seq = integer(w.exec_params(
            "INSERT INTO jobs (id, kind, status, request, warm_start_parameters, created_at, attempts, cancel_requested) "
            "VALUES ($1, $2, $3, $4, $5, $6, 0, 0) RETURNING seq",
            job.id, to_string(job.kind), to_string(job.status), json_text(job.request),
            nullable_json(job.warm_start_parameters), job.created_at)[0][0]);
        w.exec_params("INSERT INTO study_cells (job_id, study_id, cell_index) VALUES ($1, $2, $3)", job.id, study.id,
                      static_cast<int>(i));
      }
      w.exec_params("SELECT pg_notify($1, 'queued')", kChannel);
      w.commit();
      return 0;
    });
  }

  std::optional<StudyRecord> study(const std::string& id) override {
    return with_connection([&](pqxx::connection& c) -> std::optional<StudyRecord> {
      pqxx::read_transaction t(c);
      const pqxx::result r =
          t.exec_params("SELECT seq, id, spec, cells, created_at, cancel_requested FROM studies WHERE id = $1", id);
      if (r.empty()) return std::nullopt;
      StudyRecord st;
      st.seq = integer(r[0][0]);
      st.id = text(r[0][1]);
      st.spec = json_field(r[0][2]);
      st.cells = static_cast<int>(integer(r[0][3]));
      st.created_at = integer(r[0][4]);
      st.cancel_requested = integer(r[0][5]) != 0;
      return st;
    });
  }

  std::vector<StudyCellJob> study_cells(const std::string& id, int first, int limit) override {
    return with_connection([&](pqxx::connection& c) {
      pqxx::read_transaction t(c);
      std::vector<StudyCellJob> out;
      for (const pqxx::row& row : t.exec_params(std::string("SELECT ") + kCellColumns +
                                                    " FROM study_cells c JOIN jobs j ON j.id = c.job_id WHERE c.study_id = $1 "
                                                    "AND c.cell_index >= $2 ORDER BY c.cell_index LIMIT $3",
                                                id, first, limit))
        out.push_back({static_cast<int>(integer(row[14])), job_from_row(row)});
      return out;
    });
  }

  std::vector<StudyCellJob> succeeded_study_cells(const std::string& id, const std::vector<int>& indices) override {
    std::string list;
    for (int i : indices) list += (list.empty() ? "" : ",") + std::to_string(i);
    return with_connection([&](pqxx::connection& c) {
      pqxx::read_transaction t(c);
      std::vector<StudyCellJob> out;
      if (list.empty()) return out;
      for (const pqxx::row& row :
           t.exec_params(std::string("SELECT ") + kCellColumns +
                             " FROM study_cells c JOIN jobs j ON j.id = c.job_id WHERE c.study_id = $1 AND j.status = "
                             "'succeeded' AND c.cell_index = ANY (string_to_array($2, ',')::INTEGER[]) ORDER BY c.cell_index",
                         id, list))
        out.push_back({static_cast<int>(integer(row[14])), job_from_row(row)});
      return out;
    });
  }

  void request_study_cancel(const std::string& id) override {
    exec_notify("UPDATE studies SET cancel_requested = 1 WHERE id = $1", id);
  }

  bool remove_study(const std::string& id) override {
    return with_connection([&](pqxx::connection& c) {
      pqxx::work w(c);
      w.exec_params("DELETE FROM jobs WHERE id IN (SELECT job_id FROM study_cells WHERE study_id = $1)", id);
      const pqxx::result r = w.exec_params("DELETE FROM studies WHERE id = $1", id);
      w.exec_params("SELECT pg_notify($1, $2)", kChannel, "study:" + id);
      w.commit();
      return r.affected_rows() > 0;
    });
  }

 private:
  // A JSON column's text, NULL for null. The strings live in a thread-local ring so that the
  // pointers stay valid for the statement that binds them.
  static const char* nullable_json(const json& v) {
    if (v.is_null()) return nullptr;
    thread_local std::array<std::string, 8> ring;
    thread_local std::size_t next = 0;
    std::string& slot = ring[next++ % ring.size()];
    slot = json_text(v);
    return slot.c_str();
  }

  static std::string prefixed_columns() {
    std::string out;
    std::string cols = kJobColumns;
    std::size_t start = 0;
    while (start < cols.size()) {
      std::size_t end = cols.find(',', start);
      if (end == std::string::npos) end = cols.size();
      std::string name = cols.substr(start, end - start);
      while (!name.empty() && name.front() == ' ') name.erase(0, 1);
      out += (out.empty() ? "jobs." : ", jobs.") + name;
      start = end + 1;
    }
    return out;
  }

  // Runs `f` on this thread's connection. A connection the server dropped (a restart, a network
  // cut) is made again and `f` run once more: a transaction that broke before its commit was
  // rolled back by the server, so running it again is safe. An unknown commit outcome
  // (pqxx::in_doubt_error) is not retried; leases make that safe too.
  template <class F>
  auto with_connection(F&& f) -> decltype(f(std::declval<pqxx::connection&>())) {
    for (int attempt = 0;; ++attempt) {
      try {
        return f(connection());
      } catch (const pqxx::broken_connection& e) {
        drop_connection();
        if (attempt >= 1) throw std::runtime_error(std::string("postgresql: connection lost: ") + e.what());
      } catch (const pqxx::in_doubt_error& e) {
        drop_connection();
        throw std::runtime_error(std::string("postgresql: commit outcome unknown: ") + e.what());
      } catch (const pqxx::sql_error& e) {
        // A server shutting down ends its sessions with SQLSTATE 57P01..03, which the next use of
        // the connection reports as an SQL error; class 08 is a connection failure.
        const std::string state = e.sqlstate();
        if (state.rfind("57P", 0) != 0 && state.rfind("08", 0) != 0)
          throw std::runtime_error(std::string("postgresql: ") + e.what());
        drop_connection();
        if (attempt >= 1) throw std::runtime_error(std::string("postgresql: connection lost: ") + e.what());
      }
    }
  }

  // One UPDATE ... plus a notification about its job (payload job:<first parameter>); returns
  // the row count.
  template <class... Args>
  std::size_t exec_notify(const std::string& sql, const std::string& id, Args&&... args) {
    return with_connection([&](pqxx::connection& c) {
      pqxx::work w(c);
      const pqxx::result r = w.exec_params(sql, id, args...);
      w.exec_params("SELECT pg_notify($1, $2)", kChannel, id.size() == 32 ? "job:" + id : id);
      w.commit();
      return static_cast<std::size_t>(r.affected_rows());
    });
  }

  static void update_in(pqxx::work& w, const JobRecord& job) {
    w.exec_params(
        "UPDATE jobs SET status = $2, started_at = NULLIF($3::BIGINT, 0), finished_at = NULLIF($4::BIGINT, 0), "
        "attempts = $5, progress = $6, summary = $7, error = $8, cancel_requested = $9 WHERE id = $1",
        job.id, to_string(job.status), job.started_at, job.finished_at, job.attempts, nullable_json(job.progress),
        nullable_json(job.summary), nullable(job.error), job.cancel_requested ? 1 : 0);
    w.exec_params("SELECT pg_notify($1, $2)", kChannel, job.status == JobStatus::kQueued ? "queued" : "job:" + job.id);
  }

  static void insert_result(pqxx::work& w, const std::string& id, const std::string& document) {
    w.exec_params(
        "INSERT INTO results (job_id, document, etag) VALUES ($1, $2, $3) "
        "ON CONFLICT (job_id) DO UPDATE SET document = EXCLUDED.document, etag = EXCLUDED.etag",
        id, document, strong_etag(document));
  }

  void migrate(pqxx::connection& c) {
    pqxx::work w(c);
    // one process at a time applies migrations; the others wait here and then find nothing to do
    w.exec("SELECT pg_advisory_xact_lock(746169747379)");
    w.exec("CREATE TABLE IF NOT EXISTS gaitsynth_schema (version INTEGER PRIMARY KEY, what TEXT NOT NULL, "
           "applied_at TIMESTAMPTZ NOT NULL DEFAULT now())");
    const int version = static_cast<int>(integer(w.exec("SELECT COALESCE(MAX(version), 0) FROM gaitsynth_schema")[0][0]));
    if (version > kSchemaVersion)
      throw std::runtime_error("the database has schema version " + std::to_string(version) + ", newer than this gaitsynth's " +
                               std::to_string(kSchemaVersion));
    if (version == 0 &&
        integer(w.exec("SELECT COUNT(*) FROM information_schema.tables WHERE table_schema = current_schema() AND "
                       "table_name IN ('jobs', 'results')")[0][0]) != 0)
      throw std::runtime_error("the database has gaitsynth-like tables but no gaitsynth schema version");
    for (const Migration& m : migrations()) {
      if (m.version <= version) continue;
      w.exec(std::string(m.postgres));
      w.exec_params("INSERT INTO gaitsynth_schema (version, what) VALUES ($1, $2)", m.version, std::string(m.what));
    }
    w.commit();
  }

  // Connecting happens outside the lock: a server that does not answer delays only this thread.
  pqxx::connection& connection() {
    {
      std::lock_guard lock(mutex_);
      const auto it = connections_.find(std::this_thread::get_id());
      if (it != connections_.end()) return *it->second;
    }
    auto fresh = std::make_unique<pqxx::connection>(url_);
    std::lock_guard lock(mutex_);
    auto& slot = connections_[std::this_thread::get_id()];
    slot = std::move(fresh);
    return *slot;
  }

  void drop_connection() {
    std::unique_ptr<pqxx::connection> old;
    std::lock_guard lock(mutex_);
    const auto it = connections_.find(std::this_thread::get_id());
    if (it != connections_.end()) {
      old = std::move(it->second);
      connections_.erase(it);
    }
  }

  Listener* listener() {
    {
      std::lock_guard lock(mutex_);
      const auto it = listeners_.find(std::this_thread::get_id());
      if (it != listeners_.end()) return it->second.get();
    }
    auto l = std::make_unique<Listener>();
    try {
      l->connection = std::make_unique<pqxx::connection>(url_);
      l->receiver = std::make_unique<Receiver>(*l->connection, l->received);
    } catch (const std::exception&) {
      return nullptr;
    }
    std::lock_guard lock(mutex_);
    auto& slot = listeners_[std::this_thread::get_id()];
    slot = std::move(l);
    return slot.get();
  }

  void drop_listener() {
    std::unique_ptr<Listener> old;
    std::lock_guard lock(mutex_);
    const auto it = listeners_.find(std::this_thread::get_id());
    if (it != listeners_.end()) {
      old = std::move(it->second);
      listeners_.erase(it);
    }
  }

  // A server that does not answer (a cut link) fails a connect after 5 s instead of hanging, and
  // TCP keepalives notice a dead peer of an idle connection; the URL's own settings win.
  static std::string with_defaults(std::string url) {
    for (const char* setting : {"connect_timeout=5", "keepalives_idle=10", "keepalives_interval=5", "keepalives_count=3"}) {
      const std::string key = std::string(setting).substr(0, std::string(setting).find('=') + 1);
      if (url.find(key) != std::string::npos) continue;
      url += (url.find('?') == std::string::npos ? '?' : '&');
      url += setting;
    }
    return url;
  }

  const std::string url_;
  std::mutex mutex_;  // guards the two maps, never a connection's use
  std::map<std::thread::id, std::unique_ptr<pqxx::connection>> connections_;
  std::map<std::thread::id, std::unique_ptr<Listener>> listeners_;
  std::atomic<long> leases_expired_{0};
};

}  // namespace

std::unique_ptr<Storage> open_postgres_storage(const std::string& url) { return std::make_unique<PostgresStorage>(url); }

}  // namespace gaitsynth::server
