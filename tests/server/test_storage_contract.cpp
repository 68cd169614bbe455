// One contract, two stores: every test here runs against the embedded SQLite store and against a
// real PostgreSQL 15 (each test in a database of its own). The PostgreSQL half needs the URL of a
// server in GAITSYNTH_TEST_PG_URL; the CTest driver tests/scripts/pg_storage.sh starts a private
// server and always sets it, so the PostgreSQL cases are skipped only when this binary is run on
// its own without one.
#include <sqlite3.h>

#include <pqxx/pqxx>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <future>
#include <mutex>
#include <set>
#include <thread>

#include "server/http_util.hpp"
#include "server/migrations.hpp"
#include "server/storage.hpp"
#include "tests/server/server_process.hpp"

namespace gaitsynth::server::test {
namespace {

JobRecord queued_job(int i) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%032x", i);
  JobRecord r;
  r.id = buf;
  r.kind = JobKind::kOptimize;
  r.status = JobStatus::kQueued;
  r.request = {{"speed", 0.3}, {"n", i}};
  r.created_at = 1700000000000 + i;
  return r;
}

// A study over `speeds` (one axis-less cell each), its cells queued jobs 100, 101, ...
struct QueuedStudy {
  StudyRecord study;
  std::vector<JobRecord> cells;
};
QueuedStudy queued_study(const std::vector<double>& speeds) {
  QueuedStudy q;
  q.study.id = random_token();
  q.study.spec = {{"axes", json::array()}, {"speeds", speeds}};
  q.study.cells = static_cast<int>(speeds.size());
  q.study.created_at = 1700000000000;
  for (int i = 0; i < q.study.cells; ++i) {
    JobRecord c = queued_job(100 + i);
    c.kind = JobKind::kStudyCell;
    c.request["study"] = {{"id", q.study.id}, {"index", i}};
    q.cells.push_back(c);
  }
  return q;
}

// Replaces the database name of a postgresql:// URL.
std::string with_database(const std::string& url, const std::string& db) {
  const std::size_t query = url.find('?');
  const std::string base = url.substr(0, query);
  const std::size_t slash = base.rfind('/');
  return base.substr(0, slash + 1) + db + (query == std::string::npos ? "" : url.substr(query));
}

class StorageContract : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    if (GetParam() == "postgresql") {
      const char* url = std::getenv("GAITSYNTH_TEST_PG_URL");
      if (!url || !*url)
        GTEST_SKIP() << "GAITSYNTH_TEST_PG_URL is not set: the PostgreSQL half of the storage contract runs under "
                        "tests/scripts/pg_storage.sh (ctest -R pg_storage), which starts its own PostgreSQL 15";
      admin_url_ = url;
      database_ = "contract_" + random_token().substr(0, 12);
      pqxx::connection c(admin_url_);
      pqxx::nontransaction n(c);
      n.exec("CREATE DATABASE " + database_);
      url_ = with_database(admin_url_, database_);
    } else {
      dir_ = std::make_unique<TempDir>();
    }
  }
  void TearDown() override {
    store_.reset();
    if (!database_.empty()) {
      pqxx::connection c(admin_url_);
      pqxx::nontransaction n(c);
      n.exec("DROP DATABASE IF EXISTS " + database_ + " WITH (FORCE)");
    }
  }
  std::unique_ptr<Storage> open_store() {
    return GetParam() == "postgresql" ? open_postgres_storage(url_) : open_sqlite_storage(dir_->path().string());
  }
  Storage& store() {
    if (!store_) store_ = open_store();
    return *store_;
  }
  void insert_jobs(int n) {
    for (int i = 1; i <= n; ++i) {
      JobRecord r = queued_job(i);
      store().insert(r);
    }
  }
  // Raw SQL on the store's database, outside the Storage (to build old schemas).
  void raw_sql(const std::string& sql) {
    if (GetParam() == "postgresql") {
      pqxx::connection c(url_);
      pqxx::work w(c);
      w.exec(sql);
      w.commit();
    } else {
      std::filesystem::create_directories(dir_->path());
      sqlite3* db = nullptr;
      ASSERT_EQ(sqlite3_open((dir_->path() / "gaitsynth.db").c_str(), &db), SQLITE_OK);
      char* message = nullptr;
      const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &message);
      const std::string text = message ? message : "";
      sqlite3_free(message);
      sqlite3_close(db);
      ASSERT_EQ(rc, SQLITE_OK) << text;
    }
  }

  std::unique_ptr<TempDir> dir_;
  std::string admin_url_, database_, url_;
  std::unique_ptr<Storage> store_;
};

INSTANTIATE_TEST_SUITE_P(Stores, StorageContract, ::testing::Values("sqlite", "postgresql"),
                         [](const auto& info) { return info.param; });

TEST_P(StorageContract, TheSchemaIsTheLastMigration) {
  EXPECT_EQ(store().schema_version(), kSchemaVersion);
  EXPECT_EQ(migrations().back().version, kSchemaVersion);
  for (std::size_t i = 0; i < migrations().size(); ++i) EXPECT_EQ(migrations()[i].version, static_cast<int>(i) + 1);
  EXPECT_EQ(std::string(store().backend()), GetParam());
  insert_jobs(1);
  store_.reset();  // opening again applies nothing and keeps the data
  EXPECT_EQ(store().job(queued_job(1).id)->request["n"], 1);
}

TEST_P(StorageContract, AVersionOneDatabaseIsMigratedWithItsJobsAndResults) {
  const Migration& v1 = migrations().front();
  const std::string insert =
      "INSERT INTO jobs (id, kind, status, request, created_at, attempts, summary) VALUES "
      "('0123456789abcdef0123456789abcdef', 'optimize', 'succeeded', '{\"speed\":0.3}', 1700000000000, 1, "
      "'{\"feasible\":true}');"
      "INSERT INTO results (job_id, document, etag) VALUES ('0123456789abcdef0123456789abcdef', '{\"a\":1}', '\"e\"');";
  if (GetParam() == "postgresql")
    raw_sql(std::string(v1.postgres) +
            "CREATE TABLE gaitsynth_schema (version INTEGER PRIMARY KEY, what TEXT NOT NULL, applied_at TIMESTAMPTZ "
            "NOT NULL DEFAULT now()); INSERT INTO gaitsynth_schema (version, what) VALUES (1, 'v1');" + insert);
  else
    raw_sql(std::string(v1.sqlite) + "PRAGMA user_version = 1;" + insert);
  EXPECT_EQ(store().schema_version(), kSchemaVersion);
  const auto job = store().job("0123456789abcdef0123456789abcdef");
  ASSERT_TRUE(job);
  EXPECT_EQ(job->status, JobStatus::kSucceeded);
  EXPECT_EQ(job->summary["feasible"], true);
  ASSERT_TRUE(store().result(job->id));
  EXPECT_EQ(store().result(job->id)->document, "{\"a\":1}");
  // the new kind and the lease columns exist: a study cell is claimed with a lease
  JobRecord cell = queued_job(7);
  cell.kind = JobKind::kOptimize;
  store().insert(cell);
  const auto claimed = store().claim("w", 30);
  ASSERT_TRUE(claimed);
  EXPECT_EQ(claimed->record.id, cell.id);
  // deleting the old job still takes its result along (the foreign key survived the rebuild)
  EXPECT_TRUE(store().remove(job->id));
  EXPECT_FALSE(store().result(job->id));
  // and the simulation kind is accepted and read back
  JobRecord simulation = queued_job(8);
  simulation.kind = JobKind::kSimulation;
  store().insert(simulation);
  EXPECT_EQ(store().job(simulation.id)->kind, JobKind::kSimulation);
}

TEST_P(StorageContract, ADatabaseFromANewerSchemaIsRefused) {
  { store(); }
  store_.reset();
  if (GetParam() == "postgresql") raw_sql("INSERT INTO gaitsynth_schema (version, what) VALUES (99, 'future')");
  else raw_sql("PRAGMA user_version = 99");
  try {
    open_store();
    ADD_FAILURE() << "opened";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("newer"), std::string::npos) << e.what();
  }
}

TEST_P(StorageContract, ClaimsTheOldestQueuedJobWithAFreshLease) {
  insert_jobs(3);
  const auto first = store().claim("worker-a", 30);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->record.id, queued_job(1).id);
  EXPECT_EQ(first->record.status, JobStatus::kRunning);
  EXPECT_EQ(first->record.attempts, 1);
  EXPECT_GT(first->record.started_at, 0);
  EXPECT_EQ(first->record.request["n"], 1);
  EXPECT_EQ(first->lease_token.size(), 32u);
  const auto second = store().claim("worker-b", 30);
  ASSERT_TRUE(second);
  EXPECT_EQ(second->record.id, queued_job(2).id);
  EXPECT_NE(second->lease_token, first->lease_token);
  EXPECT_EQ(store().job(first->record.id)->status, JobStatus::kRunning);
  EXPECT_EQ(store().queued_ids(), std::vector<std::string>{queued_job(3).id});
  store().claim("worker-c", 30);
  EXPECT_FALSE(store().claim("worker-d", 30));
}

// A study of thousands of cells must not hold back a single job submitted after it: single jobs
// are claimed first, and only they count toward --queue-length.
TEST_P(StorageContract, SingleJobsGoBeforeOlderStudyCellsAndAloneCountTowardTheQueue) {
  auto [study, cells] = queued_study({0.2, 0.3});
  store().insert_study(study, cells);
  EXPECT_EQ(store().count_queued().single_jobs, 0);
  EXPECT_EQ(store().count_queued().study_cells, 2);
  JobRecord single = queued_job(1);
  store().insert(single);
  EXPECT_EQ(store().count_queued().single_jobs, 1);
  EXPECT_EQ(store().count_by_status().at(JobStatus::kQueued), 3);
  const auto first = store().claim("worker-a", 30);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->record.id, single.id);
  EXPECT_EQ(store().count_queued().single_jobs, 0);
  EXPECT_EQ(store().count_queued().study_cells, 2);
  const auto second = store().claim("worker-a", 30), third = store().claim("worker-a", 30);
  ASSERT_TRUE(second && third);
  EXPECT_EQ(second->record.id, cells[0].id);
  EXPECT_EQ(third->record.id, cells[1].id);
}

TEST_P(StorageContract, ConcurrentClaimersNeverShareAJob) {
  constexpr int kJobs = 60, kThreads = 4;
  insert_jobs(kJobs);
  Storage& s = store();
  std::mutex m;
  std::vector<std::string> claimed;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] {
      while (auto job = s.claim("worker-" + std::to_string(t), 30)) {
        std::lock_guard lock(m);
        claimed.push_back(job->record.id);
      }
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(claimed.size(), static_cast<std::size_t>(kJobs));
  EXPECT_EQ(std::set<std::string>(claimed.begin(), claimed.end()).size(), static_cast<std::size_t>(kJobs));
  EXPECT_EQ(s.count_by_status().at(JobStatus::kRunning), kJobs);
}

TEST_P(StorageContract, OnlyTheLeaseHolderCompletesAndTheResultComesWithTheStatus) {
  insert_jobs(1);
  const auto claimed = store().claim("worker-a", 30);
  ASSERT_TRUE(claimed);
  JobRecord done = claimed->record;
  done.status = JobStatus::kSucceeded;
  done.finished_at = now_ms();
  done.summary = {{"feasible", true}, {"criterion", 12.5}};
  const std::string document = R"({"schema":"gaitsynth.result/1","criterion":12.5})";
  EXPECT_FALSE(store().complete(done, "ffffffffffffffffffffffffffffffff", &document));  // not the holder
  EXPECT_EQ(store().job(done.id)->status, JobStatus::kRunning);
  EXPECT_FALSE(store().result(done.id));
  EXPECT_TRUE(store().renew(done.id, claimed->lease_token, 30).held);
  EXPECT_FALSE(store().renew(done.id, "ffffffffffffffffffffffffffffffff", 30).held);
  EXPECT_TRUE(store().save_progress(done.id, claimed->lease_token, json{{"level", 3}}));
  EXPECT_EQ(store().job(done.id)->progress["level"], 3);
  EXPECT_TRUE(store().complete(done, claimed->lease_token, &document));
  const auto stored = store().job(done.id);
  EXPECT_EQ(stored->status, JobStatus::kSucceeded);
  EXPECT_EQ(stored->summary["criterion"], 12.5);
  ASSERT_TRUE(store().result(done.id));
  EXPECT_EQ(store().result(done.id)->document, document);
  EXPECT_EQ(store().result(done.id)->etag, strong_etag(document));
  // the lease ended with the job: a second completion, a renewal or progress are refused
  EXPECT_FALSE(store().complete(done, claimed->lease_token, &document));
  EXPECT_FALSE(store().renew(done.id, claimed->lease_token, 30).held);
  EXPECT_FALSE(store().save_progress(done.id, claimed->lease_token, json{{"level", 4}}));
  EXPECT_EQ(store().job(done.id)->progress, nullptr);
}

TEST_P(StorageContract, AnExpiredLeaseIsReclaimedAndTheLateWriterRefused) {
  insert_jobs(1);
  const auto slow = store().claim("slow", 0.2);
  ASSERT_TRUE(slow);
  EXPECT_TRUE(store().reclaim_expired(3).requeued.empty());  // still held
  std::this_thread::sleep_for(std::chrono::milliseconds(400));  // the lease runs out
  const RecoveryReport report = store().reclaim_expired(3);
  EXPECT_EQ(report.requeued, std::vector<std::string>{slow->record.id});
  EXPECT_EQ(store().leases_expired(), 1);
  const auto requeued = store().job(slow->record.id);
  EXPECT_EQ(requeued->status, JobStatus::kQueued);
  EXPECT_NE(requeued->error.find("lease expired: worker slow"), std::string::npos) << requeued->error;
  EXPECT_NE(requeued->error.find("attempt 1 of 3"), std::string::npos) << requeued->error;

  const auto fresh = store().claim("fresh", 30);
  ASSERT_TRUE(fresh);
  EXPECT_EQ(fresh->record.attempts, 2);
  EXPECT_FALSE(store().renew(slow->record.id, slow->lease_token, 30).held);
  JobRecord late = slow->record;
  late.status = JobStatus::kSucceeded;
  late.finished_at = now_ms();
  late.summary = {{"by", "slow"}};
  const std::string late_doc = R"({"by":"slow"})", fresh_doc = R"({"by":"fresh"})";
  EXPECT_FALSE(store().complete(late, slow->lease_token, &late_doc));
  JobRecord good = fresh->record;
  good.status = JobStatus::kSucceeded;
  good.finished_at = now_ms();
  good.summary = {{"by", "fresh"}};
  EXPECT_TRUE(store().complete(good, fresh->lease_token, &fresh_doc));
  EXPECT_FALSE(store().complete(late, slow->lease_token, &late_doc));  // after the fact too
  EXPECT_EQ(store().result(good.id)->document, fresh_doc);
  EXPECT_EQ(store().job(good.id)->summary["by"], "fresh");
}

TEST_P(StorageContract, AJobThatKeepsLosingItsLeaseFailsAfterMaxAttempts) {
  insert_jobs(1);
  for (int attempt = 1; attempt <= 2; ++attempt) {
    const auto c = store().claim("crashy", 0.05);
    ASSERT_TRUE(c) << attempt;
    EXPECT_EQ(c->record.attempts, attempt);
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    const RecoveryReport r = store().reclaim_expired(2);
    EXPECT_EQ((attempt < 2 ? r.requeued : r.failed).size(), 1u) << attempt;
  }
  const auto failed = store().job(queued_job(1).id);
  EXPECT_EQ(failed->status, JobStatus::kFailed);
  EXPECT_GT(failed->finished_at, 0);
  EXPECT_NE(failed->error.find("attempts are used up"), std::string::npos) << failed->error;
  EXPECT_FALSE(store().claim("any", 30));
}

TEST_P(StorageContract, ReleaseHandsTheJobBackWithoutCountingTheAttempt) {
  insert_jobs(1);
  const auto c = store().claim("stopping", 30);
  ASSERT_TRUE(c);
  EXPECT_FALSE(store().release(c->record.id, "ffffffffffffffffffffffffffffffff", "no"));
  EXPECT_TRUE(store().release(c->record.id, c->lease_token, "released: the worker stopped"));
  const auto back = store().job(c->record.id);
  EXPECT_EQ(back->status, JobStatus::kQueued);
  EXPECT_EQ(back->attempts, 0);
  EXPECT_EQ(back->error, "released: the worker stopped");
  EXPECT_FALSE(store().renew(c->record.id, c->lease_token, 30).held);
  const auto again = store().claim("other", 30);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->record.attempts, 1);
}

TEST_P(StorageContract, CancellingReachesQueuedAndRunningJobs) {
  insert_jobs(3);
  EXPECT_TRUE(store().cancel_queued(queued_job(3).id, "cancelled by request before it started"));
  EXPECT_FALSE(store().cancel_queued(queued_job(3).id, "again"));
  EXPECT_EQ(store().job(queued_job(3).id)->status, JobStatus::kCancelled);
  const auto running = store().claim("w", 30);
  ASSERT_TRUE(running);
  EXPECT_FALSE(store().cancel_queued(running->record.id, "too late"));  // claimed meanwhile
  EXPECT_FALSE(store().renew(running->record.id, running->lease_token, 30).cancel_requested);
  store().request_cancel(running->record.id);
  const LeaseState s = store().renew(running->record.id, running->lease_token, 30);
  EXPECT_TRUE(s.held);
  EXPECT_TRUE(s.cancel_requested);
  // a cancelled job whose worker died is cancelled, not re-queued
  const auto orphan = store().claim("dies", 0.05);
  ASSERT_TRUE(orphan);
  store().request_cancel(orphan->record.id);
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  EXPECT_EQ(store().reclaim_expired(5).cancelled, std::vector<std::string>{orphan->record.id});
  EXPECT_EQ(store().job(orphan->record.id)->status, JobStatus::kCancelled);
}

TEST_P(StorageContract, ANewJobWakesAWaitingWorker) {
  Storage& s = store();
  std::promise<std::vector<std::string>> woken;
  std::atomic<bool> listening{false};
  std::thread waiter([&] {
    s.wait_for_event(std::chrono::milliseconds(1));  // the listening connection exists from here on
    listening = true;
    std::vector<std::string> got;
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(20);  // hang guard
    while (std::find(got.begin(), got.end(), "queued") == got.end() && std::chrono::steady_clock::now() < give_up) {
      for (auto& p : s.wait_for_event(std::chrono::milliseconds(500))) got.push_back(p);
    }
    woken.set_value(got);
  });
  while (!listening) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  JobRecord r = queued_job(1);
  s.insert(r);
  const auto got = woken.get_future().get();
  waiter.join();
  EXPECT_NE(std::find(got.begin(), got.end(), "queued"), got.end());
}

}  // namespace
}  // namespace gaitsynth::server::test

namespace gaitsynth::server::test {
namespace {

// PostgreSQL only: the server dropping every connection (what a restart does to its clients).
class PostgresOnly : public StorageContract {};
INSTANTIATE_TEST_SUITE_P(Stores, PostgresOnly, ::testing::Values("postgresql"), [](const auto& info) { return info.param; });

TEST_P(PostgresOnly, EveryThreadReconnectsAfterTheServerDroppedItsConnections) {
  insert_jobs(2);
  Storage& s = store();
  std::thread([&] { EXPECT_TRUE(s.claim("before", 30)); }).join();  // a second thread's connection
  s.wait_for_event(std::chrono::milliseconds(1));                    // and a listening one
  {
    pqxx::connection admin(admin_url_);
    pqxx::nontransaction n(admin);
    const pqxx::result r = n.exec("SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE datname = '" +
                                  database_ + "' AND pid <> pg_backend_pid()");
    EXPECT_GE(r.size(), 2u);
  }
  const auto after = s.claim("after", 30);  // the dead connection is made again, once
  ASSERT_TRUE(after);
  EXPECT_EQ(after->record.id, queued_job(2).id);
  // the listening connection is made again too: a notification sent after the drop arrives
  bool pinged = false;
  for (int i = 0; i < 40 && !pinged; ++i) {
    std::thread([&] { s.notify("ping"); }).join();
    for (const std::string& p : s.wait_for_event(std::chrono::milliseconds(250))) pinged = pinged || p == "ping";
  }
  EXPECT_TRUE(pinged);
  std::thread([&] { EXPECT_EQ(s.count_by_status().at(JobStatus::kRunning), 2); }).join();
}

}  // namespace
}  // namespace gaitsynth::server::test

namespace gaitsynth::server::test {
namespace {

TEST_P(StorageContract, AStudyIsStoredWithItsCellsLinkedAndGoesWithThem) {
  auto [study, cells] = queued_study({0.2, 0.3, 0.4});
  JobRecord other = queued_job(1);
  store().insert(other);
  store().insert_study(study, cells);
  EXPECT_GT(study.seq, 0);
  EXPECT_GT(cells[0].seq, other.seq);
  EXPECT_LT(cells[0].seq, cells[2].seq);

  const auto read = store().study(study.id);
  ASSERT_TRUE(read);
  EXPECT_EQ(read->cells, 3);
  EXPECT_EQ(read->spec, study.spec);
  EXPECT_EQ(read->created_at, study.created_at);
  EXPECT_FALSE(read->cancel_requested);
  EXPECT_FALSE(store().study(random_token()));
  EXPECT_EQ(store().job(cells[1].id)->kind, JobKind::kStudyCell);
  EXPECT_EQ(store().job(cells[1].id)->request["study"]["index"], 1);

  // pages in index order, without the requests
  const std::vector<StudyCellJob> first = store().study_cells(study.id, 0, 2);
  ASSERT_EQ(first.size(), 2u);
  EXPECT_EQ(first[0].index, 0);
  EXPECT_EQ(first[1].job.id, cells[1].id);
  EXPECT_TRUE(first[0].job.request.is_null());
  const std::vector<StudyCellJob> rest = store().study_cells(study.id, 2, 2);
  ASSERT_EQ(rest.size(), 1u);
  EXPECT_EQ(rest[0].index, 2);

  // the queue hands the cells out after the older job; a finished one is a warm-start source
  EXPECT_EQ(store().claim("w", 30)->record.id, other.id);
  const auto claimed = store().claim("w", 30);
  ASSERT_TRUE(claimed);
  EXPECT_EQ(claimed->record.id, cells[0].id);
  EXPECT_TRUE(store().succeeded_study_cells(study.id, {0, 1}).empty());
  JobRecord done = claimed->record;
  done.status = JobStatus::kSucceeded;
  done.finished_at = now_ms();
  done.summary = {{"feasible", true}};
  const std::string document = R"({"parameters":{}})";
  ASSERT_TRUE(store().complete(done, claimed->lease_token, &document));
  const std::vector<StudyCellJob> succeeded = store().succeeded_study_cells(study.id, {2, 0, 1});
  ASSERT_EQ(succeeded.size(), 1u);
  EXPECT_EQ(succeeded[0].index, 0);
  EXPECT_EQ(succeeded[0].job.summary["feasible"], true);
  EXPECT_TRUE(store().succeeded_study_cells(study.id, {}).empty());

  store().request_study_cancel(study.id);
  EXPECT_TRUE(store().study(study.id)->cancel_requested);

  // deleting the study takes its cells and their results, and nothing else
  EXPECT_TRUE(store().remove_study(study.id));
  EXPECT_FALSE(store().study(study.id));
  for (const JobRecord& c : cells) EXPECT_FALSE(store().job(c.id));
  EXPECT_FALSE(store().result(cells[0].id));
  EXPECT_TRUE(store().study_cells(study.id, 0, 10).empty());
  EXPECT_TRUE(store().job(other.id));
  EXPECT_FALSE(store().remove_study(study.id));
}

}  // namespace
}  // namespace gaitsynth::server::test
