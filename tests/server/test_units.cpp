// The server's pieces in process: request parsing, page tokens, ETag matching, the route table,
// the artefact cache, the SQLite storage and its crash recovery, and the configuration table of
// the top-level README.md.
#include <sqlite3.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "server/cache.hpp"
#include "server/config.hpp"
#include "server/http_util.hpp"
#include "server/requests.hpp"
#include "server/routes.hpp"
#include "server/storage.hpp"
#include "tests/server/server_process.hpp"

namespace gaitsynth::server::test {
namespace {

// --- requests ----------------------------------------------------------------------------------

TEST(Requests, AMinimalJobTakesTheDefaultsAndTheServerTimeLimit) {
  RequestLimits limits;
  limits.default_time_limit_s = 7;
  const JobRequest r = parse_job_request(R"({"speed": 0.4})", JobKind::kOptimize, limits);
  EXPECT_EQ(r.kind, JobKind::kOptimize);
  EXPECT_DOUBLE_EQ(r.request.speed, 0.4);
  EXPECT_DOUBLE_EQ(r.request.solver.time_limit_s, 7);
  EXPECT_TRUE(r.request.coulomb_friction);
  EXPECT_EQ(r.request.robot.name, rabbit().name);
  EXPECT_TRUE(r.warm_start.empty());
  EXPECT_EQ(r.document, json({{"speed", 0.4}}));
}

TEST(Requests, TransitionsIsAFieldOfTheJobRequest) {
  EXPECT_EQ(parse_job_request(R"({"speed": 0.3})", JobKind::kOptimize, RequestLimits{}).request.transitions,
            Transitions::kPaper);
  EXPECT_EQ(parse_job_request(R"({"speed": 0.3, "transitions": "smooth"})", JobKind::kOptimize, RequestLimits{})
                .request.transitions,
            Transitions::kSmooth);
  EXPECT_EQ(parse_job_request(R"({"speeds": [0.3], "transitions": "smooth"})", JobKind::kSweep, RequestLimits{})
                .request.transitions,
            Transitions::kSmooth);
  for (const char* body : {R"({"speed": 0.3, "transitions": "soft"})", R"({"speed": 0.3, "transitions": true})"}) {
    try {
      parse_job_request(body, JobKind::kOptimize, RequestLimits{});
      ADD_FAILURE() << body;
    } catch (const ApiError& e) {
      EXPECT_EQ(e.status(), 400);
      EXPECT_EQ(e.field(), "transitions");
    }
  }
}

TEST(Requests, OverridesAreApplied) {
  const JobRequest r = parse_job_request(
      R"({"speed": 0.5, "coulomb_friction": false, "robot": {"links": {"torso": {"mass": 13}}},
          "limits": {"friction_coefficient": 0.9}, "solver": {"time_limit_s": 2, "seed": 4},
          "warm_start": "00112233445566778899aabbccddeeff"})",
      JobKind::kOptimize, RequestLimits{});
  EXPECT_FALSE(r.request.coulomb_friction);
  EXPECT_DOUBLE_EQ(r.request.robot.torso.mass, 13);
  EXPECT_DOUBLE_EQ(r.request.robot.femur.mass, rabbit().femur.mass);
  EXPECT_DOUBLE_EQ(r.request.limits.friction_coefficient, 0.9);
  EXPECT_DOUBLE_EQ(r.request.solver.time_limit_s, 2);
  EXPECT_EQ(r.request.solver.seed, 4u);
  EXPECT_EQ(r.warm_start, "00112233445566778899aabbccddeeff");
}

TEST(Requests, SweepsNeedIncreasingSpeedsWithinTheLimit) {
  RequestLimits limits;
  limits.max_sweep_speeds = 3;
  const JobRequest r = parse_job_request(R"({"speeds": [0.2, 0.3, 0.4]})", JobKind::kSweep, limits);
  EXPECT_EQ(r.speeds, (std::vector<double>{0.2, 0.3, 0.4}));
  EXPECT_DOUBLE_EQ(r.request.speed, 0.2);
  const auto field_of = [&](const char* body) {
    try {
      parse_job_request(body, JobKind::kSweep, limits);
    } catch (const ApiError& e) {
      EXPECT_EQ(e.status(), 400);
      return e.field();
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(field_of(R"({"speeds": [0.2, 0.3, 0.4, 0.5]})"), "speeds");
  EXPECT_EQ(field_of(R"({"speeds": [0.3, 0.3]})"), "speeds[1]");
  EXPECT_EQ(field_of(R"({"speeds": [0.3, null]})"), "speeds[1]");
  EXPECT_EQ(field_of(R"({"speeds": 0.3})"), "speeds");
}

TEST(Requests, ErrorsNameThePath) {
  const auto field_of = [](const std::string& body) {
    try {
      parse_job_request(body, JobKind::kOptimize, RequestLimits{});
    } catch (const ApiError& e) {
      EXPECT_EQ(e.status(), 400) << body;
      EXPECT_NE(std::string(e.what()), "");
      return e.field();
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(field_of(R"({"speed": 0.3, "limits": {"joint_stops": {"knee": {"min": "x"}}}})"), "limits.joint_stops.knee.min");
  EXPECT_EQ(field_of(R"({"speed": 0.3, "solver": {"friction_smoothing": [0.1, -1]}})"), "solver.friction_smoothing[1]");
  EXPECT_EQ(field_of(R"({"speed": 0.3, "robot": {"friction": {"viscous": {"hip": 1e9}}}})"), "robot.friction.viscous.hip");
  EXPECT_EQ(field_of(R"({"speed": 0.3, "robot": {"links": [1, {"a": 1e999}]}})"), "robot.links[1].a");
  EXPECT_EQ(field_of(R"({"speed": 0.3, "solver": {"seed": 1, "seed": 2}})"), "solver.seed");
  EXPECT_EQ(field_of(R"({"x": [[[[[[[[[[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]]]]]]]]]})").rfind("x[0]", 0), 0u);
  EXPECT_EQ(field_of(R"({"speed": 0.3, "robot": {"schema": "gaitsynth.robot/2"}})"), "robot.schema");
}

TEST(Requests, QueryStringsAreStrict) {
  RequestLimits limits;
  const auto q = parse_trajectory_query({{"half_steps", "3"}, {"dt", "0.01"}, {"format", "csv"}}, limits);
  EXPECT_EQ(q.half_steps, 3);
  EXPECT_DOUBLE_EQ(q.dt, 0.01);
  EXPECT_TRUE(q.csv);
  for (const auto& [key, value] : std::vector<std::pair<std::string, std::string>>{
           {"half_steps", "2.0"}, {"half_steps", "+2"}, {"half_steps", " 2"}, {"half_steps", ""}, {"dt", "1e-2 "},
           {"dt", "0x10"}, {"dt", "NaN"}, {"dt", "--1"}, {"format", "CSV"}, {"point", "-1"}}) {
    try {
      parse_trajectory_query({{key, value}}, limits);
      ADD_FAILURE() << key << "=" << value << " accepted";
    } catch (const ApiError& e) {
      EXPECT_EQ(e.field(), key);
    }
  }
  const ListQuery l = parse_list_query({{"status", "queued,failed"}, {"page_size", "5"}}, limits);
  EXPECT_EQ(l.page_size, 5);
  EXPECT_EQ(l.statuses, (std::vector<JobStatus>{JobStatus::kQueued, JobStatus::kFailed}));
  EXPECT_THROW(parse_list_query({{"status", "queued,"}}, limits), ApiError);
}

TEST(Requests, SampleCountIsBounded) {
  RequestLimits limits;
  limits.max_samples = 1000;
  EXPECT_NO_THROW(check_sample_count(2, 0.005, 1.0, limits));  // 2 × (200 + 4)
  EXPECT_THROW(check_sample_count(10, 0.005, 1.0, limits), ApiError);
}

TEST(Requests, PageTokensRoundTripAndRejectForgeries) {
  for (std::int64_t seq : {std::int64_t{0}, std::int64_t{1}, std::int64_t{42}, std::int64_t{1} << 40, INT64_MAX}) {
    const std::string token = encode_page_token(seq);
    EXPECT_EQ(decode_page_token(token), seq) << token;
    std::string forged = token;
    forged[1] = forged[1] == 'a' ? 'b' : 'a';
    EXPECT_NE(decode_page_token(forged), seq);
  }
  for (const char* bad : {"", "p", "q123", "p!!!", "pzzzzzzzzzzzzzzzzzzz"}) EXPECT_FALSE(decode_page_token(bad)) << bad;
}

TEST(Requests, JobIdsAndFrameIndices) {
  EXPECT_TRUE(is_valid_job_id("0123456789abcdef0123456789abcdef"));
  EXPECT_FALSE(is_valid_job_id("0123456789ABCDEF0123456789abcdef"));
  EXPECT_FALSE(is_valid_job_id("0123456789abcdef0123456789abcde"));
  EXPECT_EQ(parse_frame_index("0"), 0);
  EXPECT_EQ(parse_frame_index("125"), 125);
  EXPECT_FALSE(parse_frame_index("01"));
  EXPECT_FALSE(parse_frame_index("-1"));
  EXPECT_FALSE(parse_frame_index("1e3"));
}

// --- HTTP helpers and routes ------------------------------------------------------------------

TEST(HttpUtil, StrongEtagsAndIfNoneMatch) {
  const std::string a = strong_etag("abc"), b = strong_etag("abd");
  EXPECT_NE(a, b);
  EXPECT_EQ(a, strong_etag("abc"));
  EXPECT_EQ(a.front(), '"');
  EXPECT_TRUE(if_none_match(a, a));
  EXPECT_TRUE(if_none_match("*", a));
  EXPECT_TRUE(if_none_match(b + ", " + a, a));
  EXPECT_TRUE(if_none_match("W/" + a, a));  // If-None-Match compares weakly
  EXPECT_FALSE(if_none_match(b, a));
  EXPECT_FALSE(if_none_match("", a));
  EXPECT_EQ(rfc3339(0), "");
  EXPECT_EQ(rfc3339(1700000000123), "2023-11-14T22:13:20.123Z");
}

TEST(Routes, TemplatesMatchExactlyWhatTheRegisteredPatternsMatch) {
  const std::vector<std::string> paths = {
      "/", "/healthz", "/openapi.json", "/metrics", "/v1/robots/rabbit", "/v1/jobs", "/v1/sweeps", "/v1/jobs/abc",
      "/v1/jobs/abc/", "/v1/jobs//cancel", "/v1/jobs/abc/cancel", "/v1/jobs/abc/events", "/v1/jobs/abc/result",
      "/v1/jobs/abc/trajectory", "/v1/jobs/abc/animation.gif", "/v1/jobs/abc/animationxgif", "/v1/jobs/abc/frames/1.png",
      "/v1/jobs/abc/frames/.png", "/v1/jobs/abc/frames/1.png/x", "/v1/jobs/abc/plots/alpha.png", "/v1/jobs/a/b/result",
      "/healthz/", "/v1", "/v1/jobsx", "//"};
  for (const std::string& path : paths) {
    for (const char* method : {"GET", "POST", "DELETE"}) {
      const Route* expected = nullptr;
      for (const Route& r : routes())
        if (r.method == std::string(method) && std::regex_match(path, std::regex(r.pattern)) && !expected) expected = &r;
      EXPECT_EQ(match_route(method, path), expected) << method << " " << path;
    }
  }
  EXPECT_EQ(match_route("HEAD", "/healthz")->id, RouteId::kHealth);
  EXPECT_EQ(allowed_methods("/v1/jobs/abc"), "GET, HEAD, DELETE");
  EXPECT_EQ(allowed_methods("/v1/jobs"), "POST, GET, HEAD");
  EXPECT_EQ(allowed_methods("/nothing"), "");
}

// --- cache ------------------------------------------------------------------------------------

CachedBody body(std::size_t n, char c = 'x') { return CachedBody{std::string(n, c), "text/plain", "\"e\""}; }

TEST(Cache, EvictsTheLeastRecentlyUsedPastItsBytes) {
  Metrics metrics;
  ArtifactCache cache(4000, metrics);
  cache.put("a/1", std::make_shared<const CachedBody>(body(900)));
  cache.put("a/2", std::make_shared<const CachedBody>(body(900)));
  cache.put("b/1", std::make_shared<const CachedBody>(body(900)));
  ASSERT_TRUE(cache.get("a/1"));  // a/1 is now the most recent
  cache.put("b/2", std::make_shared<const CachedBody>(body(900)));
  cache.put("b/3", std::make_shared<const CachedBody>(body(900)));
  EXPECT_TRUE(cache.get("a/1"));
  EXPECT_FALSE(cache.get("a/2"));
  EXPECT_LE(cache.bytes(), 4000u);
  cache.put("huge", std::make_shared<const CachedBody>(body(3000)));  // over a quarter: not kept
  EXPECT_FALSE(cache.get("huge"));
  cache.erase_prefix("b/");
  EXPECT_FALSE(cache.get("b/3"));
  EXPECT_TRUE(cache.get("a/1"));
}

TEST(Cache, ConcurrentMissesComputeOnce) {
  Metrics metrics;
  ArtifactCache cache(1 << 20, metrics);
  std::atomic<int> computed{0};
  std::vector<std::thread> threads;
  for (int i = 0; i < 8; ++i)
    threads.emplace_back([&] {
      const auto v = cache.get_or_compute("k", [&] {
        computed++;
        std::this_thread::sleep_for(100ms);
        return body(10, 'y');
      });
      EXPECT_EQ(v->body, "yyyyyyyyyy");
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(computed.load(), 1);
  // a failed computation reaches every waiter and is not cached
  EXPECT_THROW(cache.get_or_compute("bad", []() -> CachedBody { throw std::runtime_error("no"); }), std::runtime_error);
  EXPECT_FALSE(cache.get("bad"));
}

// --- storage ----------------------------------------------------------------------------------

JobRecord record(const std::string& id, JobStatus status) {
  JobRecord r;
  r.id = id;
  r.status = status;
  r.request = {{"speed", 0.3}};
  r.created_at = 1700000000000;
  return r;
}

std::string hex_id(int i) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%032x", i);
  return buf;
}

TEST(Storage, StoresListsAndRecoversJobs) {
  TempDir dir;
  {
    auto storage = open_sqlite_storage(dir.path().string());
    EXPECT_EQ(storage->schema_version(), kSchemaVersion);
    for (int i = 1; i <= 5; ++i) {
      JobRecord r = record(hex_id(i), i <= 2 ? JobStatus::kSucceeded : JobStatus::kQueued);
      storage->insert(r);
      EXPECT_EQ(r.seq, i);
    }
    JobRecord done = *storage->job(hex_id(1));
    done.summary = {{"feasible", true}};
    storage->finish(done, R"({"schema":"gaitsynth.result/1"})");
    JobRecord running = *storage->job(hex_id(3));
    running.status = JobStatus::kRunning;
    running.attempts = 1;
    storage->update(running);
    JobRecord exhausted = *storage->job(hex_id(4));
    exhausted.status = JobStatus::kRunning;
    exhausted.attempts = 2;
    storage->update(exhausted);
    JobRecord cancelling = *storage->job(hex_id(5));
    cancelling.status = JobStatus::kRunning;
    cancelling.attempts = 1;
    storage->update(cancelling);
    storage->request_cancel(hex_id(5));
    storage->save_progress(hex_id(3), {{"level", 5}});
    EXPECT_EQ((*storage->job(hex_id(3))).progress["level"], 5);

    // newest first, paged by seq, filtered by status
    JobFilter filter;
    filter.limit = 2;
    JobPage page = storage->list(filter);
    ASSERT_EQ(page.jobs.size(), 2u);
    EXPECT_EQ(page.jobs[0].id, hex_id(5));
    EXPECT_TRUE(page.more);
    filter.before_seq = page.jobs[1].seq;
    page = storage->list(filter);
    EXPECT_EQ(page.jobs[0].id, hex_id(3));
    filter = JobFilter{{JobStatus::kSucceeded}, std::nullopt, 10};
    EXPECT_EQ(storage->list(filter).jobs.size(), 2u);
    const auto result = storage->result(hex_id(1));
    ASSERT_TRUE(result);
    EXPECT_EQ(result->etag, strong_etag(result->document));
    // simulated crash: the storage is dropped with three jobs `running`
  }
  auto storage = open_sqlite_storage(dir.path().string());
  const RecoveryReport report = storage->recover_interrupted(2, 1700000009000);
  EXPECT_EQ(report.requeued, std::vector<std::string>{hex_id(3)});
  EXPECT_EQ(report.failed, std::vector<std::string>{hex_id(4)});
  EXPECT_EQ(report.cancelled, std::vector<std::string>{hex_id(5)});
  EXPECT_EQ(storage->job(hex_id(3))->status, JobStatus::kQueued);
  EXPECT_NE(storage->job(hex_id(3))->error.find("re-queued"), std::string::npos);
  EXPECT_EQ(storage->job(hex_id(4))->status, JobStatus::kFailed);
  EXPECT_EQ(storage->job(hex_id(4))->finished_at, 1700000009000);
  EXPECT_EQ(storage->job(hex_id(5))->status, JobStatus::kCancelled);
  EXPECT_EQ(storage->queued_ids(), (std::vector<std::string>{hex_id(3)}));
  const auto counts = storage->count_by_status();
  EXPECT_EQ(counts.at(JobStatus::kSucceeded), 2);
  EXPECT_EQ(counts.at(JobStatus::kRunning), 0);
  EXPECT_TRUE(storage->remove(hex_id(1)));
  EXPECT_FALSE(storage->remove(hex_id(1)));
  EXPECT_FALSE(storage->result(hex_id(1)));  // the result went with its job
  // one server per data directory
  EXPECT_THROW(open_sqlite_storage(dir.path().string()), std::runtime_error);
}

TEST(Storage, RefusesADatabaseFromANewerSchema) {
  TempDir dir;
  { open_sqlite_storage(dir.path().string()); }
  const std::string db = (dir.path() / "gaitsynth.db").string();
  sqlite3* handle = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &handle), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(handle, "PRAGMA user_version = 9", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(handle);
  try {
    open_sqlite_storage(dir.path().string());
    ADD_FAILURE() << "opened";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("newer"), std::string::npos) << e.what();
  }
}

// --- configuration ------------------------------------------------------------------------------

TEST(Config, TheReadmeTableIsTheFieldTable) {
  std::ifstream in(std::string(GAITSYNTH_SOURCE_DIR) + "/README.md");
  ASSERT_TRUE(in) << "README.md";
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_NE(s.str().find(config_table_markdown()), std::string::npos)
      << "README.md must contain the table printed by config_table_markdown():\n"
      << config_table_markdown();
}

TEST(Config, FieldsParseAndCheck) {
  ServerConfig c;
  std::map<std::string, const ConfigField*> by_flag;
  for (const ConfigField& f : config_fields()) {
    EXPECT_TRUE(by_flag.emplace(f.flag, &f).second) << f.flag;
    EXPECT_EQ(f.env.rfind("GAITSYNTH_", 0), 0u) << f.env;
  }
  EXPECT_EQ(by_flag.at("--port")->set(c, "0"), "");
  EXPECT_NE(by_flag.at("--port")->set(c, "65536"), "");
  EXPECT_NE(by_flag.at("--workers")->set(c, "two"), "");
  EXPECT_EQ(by_flag.at("--max-time-limit")->set(c, "30"), "");
  EXPECT_DOUBLE_EQ(c.limits.max_time_limit_s, 30);
  EXPECT_EQ(check_config(c), "") << "the default time limit is capped by the maximum";
  EXPECT_EQ(by_flag.at("--max-streams")->set(c, "16"), "");
  EXPECT_NE(check_config(c), "") << "streams must leave HTTP threads free";
  EXPECT_EQ(ServerConfig{}.host, "127.0.0.1");
  EXPECT_EQ(ServerConfig{}.port, 8080);
}

}  // namespace
}  // namespace gaitsynth::server::test
