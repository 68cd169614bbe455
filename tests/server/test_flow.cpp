// The whole life of jobs against the real server: submit → progress → succeeded → result →
// trajectory (JSON and CSV) → cancel another → delete; events, warm starts, sweeps, paging,
// ETags, images, the token, static files.
#include <atomic>
#include <chrono>
#include <sstream>
#include <thread>

#include "server/storage.hpp"
#include "tests/server/server_process.hpp"

namespace gaitsynth::server::test {
namespace {

std::size_t count_lines(const std::string& text) {
  std::size_t n = 0;
  for (char c : text) n += c == '\n';
  return n;
}

TEST(ServerFlow, SubmitProgressResultTrajectoryCancelDelete) {
  ServerProcess server({"--workers", "2"});
  auto c = server.client();

  // submit: 202, Location, the job document. Several starting points: long enough (about half a
  // second) for the polling below to see the job running with its progress, however fast one
  // optimization is.
  json job = normal_job();
  job["solver"]["multistart"] = 8;
  auto res = post_json(c, "/v1/jobs", job);
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  const json created = json::parse(res->body);
  const std::string id = created["id"];
  EXPECT_EQ(res->get_header_value("Location"), "/v1/jobs/" + id);
  EXPECT_EQ(created["kind"], "optimize");
  EXPECT_TRUE(created["status"] == "queued" || created["status"] == "running");
  EXPECT_EQ(created["request"], job);
  EXPECT_TRUE(created["created_at"].is_string());

  // progress while it runs, by polling
  bool saw_running_progress = false;
  const json done = wait_for(c, id, {"succeeded", "failed", "cancelled"}, 60s, [&](const json& doc) {
    if (doc["status"] == "running" && doc["progress"].is_object()) {
      saw_running_progress = true;
      for (const char* key : {"level", "iteration", "criterion", "max_violation", "evaluations", "elapsed_s"})
        EXPECT_TRUE(doc["progress"].contains(key)) << key;
    }
  });
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  EXPECT_TRUE(saw_running_progress);
  EXPECT_EQ(done["attempts"], 1);
  EXPECT_TRUE(done["started_at"].is_string());
  EXPECT_TRUE(done["finished_at"].is_string());
  const json& summary = done["result_summary"];
  EXPECT_TRUE(summary["feasible"].is_boolean());
  EXPECT_TRUE(summary["criterion"].is_number());
  EXPECT_GT(summary["step_length"].get<double>(), 0);
  for (const char* link : {"self", "events", "result", "trajectory", "trajectory_csv"})
    EXPECT_TRUE(done["links"].contains(link)) << link;
  EXPECT_FALSE(done["links"].contains("cancel"));

  // result: the stored document, with a strong ETag and 304
  res = c.Get(("/v1/jobs/" + id + "/result").c_str());
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200);
  const json result = json::parse(res->body);
  EXPECT_EQ(result["schema"], "gaitsynth.result/1");
  EXPECT_DOUBLE_EQ(result["speed"].get<double>(), 0.3);
  EXPECT_EQ(result["parameters"].size(), 18u);
  EXPECT_DOUBLE_EQ(result["criterion"].get<double>(), summary["criterion"].get<double>());
  const std::string etag = res->get_header_value("ETag");
  ASSERT_FALSE(etag.empty());
  EXPECT_NE(etag.rfind("W/", 0), 0u) << "strong";
  auto again = c.Get(("/v1/jobs/" + id + "/result").c_str(), {{"If-None-Match", etag}});
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 304);
  EXPECT_TRUE(again->body.empty());
  again = c.Get(("/v1/jobs/" + id + "/result").c_str(), {{"If-None-Match", "\"other\", " + etag}});
  EXPECT_EQ(again->status, 304);
  again = c.Get(("/v1/jobs/" + id + "/result").c_str(), {{"If-None-Match", "\"other\""}});
  EXPECT_EQ(again->status, 200);

  // trajectory, JSON: default 2 half steps at 0.005 s
  res = c.Get(("/v1/jobs/" + id + "/trajectory").c_str());
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200);
  EXPECT_EQ(res->get_header_value("Content-Type"), "application/json");
  const json traj = json::parse(res->body);
  EXPECT_EQ(traj["schema"], "gaitsynth.trajectory/1");
  EXPECT_EQ(traj["half_steps"], 2);
  const auto& samples = traj["samples"];
  ASSERT_GT(samples.size(), 20u);
  for (std::size_t i = 1; i < samples.size(); ++i)
    EXPECT_GE(samples[i]["t"].get<double>(), samples[i - 1]["t"].get<double>());
  EXPECT_EQ(samples[0]["support"], "a");
  const double period = traj["single_support_duration"].get<double>() + traj["double_support_duration"].get<double>();
  EXPECT_NEAR(samples.back()["t"].get<double>(), 2 * period, 1e-9);
  const std::string traj_etag = res->get_header_value("ETag");
  EXPECT_EQ(c.Get(("/v1/jobs/" + id + "/trajectory").c_str(), {{"If-None-Match", traj_etag}})->status, 304);

  // coarser sampling: fewer samples; the same parameters as CSV: one line per sample + header
  res = c.Get(("/v1/jobs/" + id + "/trajectory?half_steps=1&dt=0.02").c_str());
  ASSERT_EQ(res->status, 200);
  const json coarse = json::parse(res->body);
  EXPECT_EQ(coarse["half_steps"], 1);
  EXPECT_LT(coarse["samples"].size(), samples.size() / 3);
  res = c.Get(("/v1/jobs/" + id + "/trajectory?half_steps=1&dt=0.02&format=csv").c_str());
  ASSERT_EQ(res->status, 200);
  EXPECT_EQ(res->get_header_value("Content-Type"), "text/csv; charset=utf-8");
  EXPECT_EQ(res->body.rfind("# gaitsynth.trajectory/1 csv;", 0), 0u);  // schema and units, then the header
  EXPECT_EQ(res->body.find("\nt,support,hip_x,hip_y"), res->body.find('\n'));
  EXPECT_EQ(count_lines(res->body), coarse["samples"].size() + 2);
  EXPECT_NE(res->get_header_value("ETag"), traj_etag);

  // the job document of a finished job is served with an ETag too
  res = c.Get(("/v1/jobs/" + id).c_str());
  EXPECT_EQ(c.Get(("/v1/jobs/" + id).c_str(), {{"If-None-Match", res->get_header_value("ETag")}})->status, 304);

  // cancel another, running job: 202 at once, cancelled within a moment
  const std::string long_id = submit(c, long_job())["id"];
  wait_for(c, long_id, {"running"}, 30s);
  const auto t0 = std::chrono::steady_clock::now();
  res = c.Post(("/v1/jobs/" + long_id + "/cancel").c_str());
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 202) << res->body;
  EXPECT_TRUE(json::parse(res->body)["cancel_requested"].get<bool>());
  const json cancelled = wait_for(c, long_id, {"cancelled", "succeeded", "failed"}, 10s);
  EXPECT_EQ(cancelled["status"], "cancelled");
  EXPECT_EQ(cancelled["error"], "cancelled by request");
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 5s) << "cancel must be prompt";
  expect_problem(c.Post(("/v1/jobs/" + long_id + "/cancel").c_str()), 409);
  expect_problem(c.Get(("/v1/jobs/" + long_id + "/result").c_str()), 409);
  expect_problem(c.Get(("/v1/jobs/" + long_id + "/trajectory").c_str()), 409);

  // delete: finished jobs only; then gone, with their artefacts
  res = c.Delete(("/v1/jobs/" + id).c_str());
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 204);
  expect_problem(c.Get(("/v1/jobs/" + id).c_str()), 404);
  expect_problem(c.Get(("/v1/jobs/" + id + "/result").c_str()), 404);
  expect_problem(c.Get(("/v1/jobs/" + id + "/trajectory").c_str()), 404);
  expect_problem(c.Delete(("/v1/jobs/" + id).c_str()), 404);
  EXPECT_EQ(c.Delete(("/v1/jobs/" + long_id).c_str())->status, 204);
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerFlow, QueuedJobCancelsAtOnceAndActiveJobsCannotBeDeleted) {
  ServerProcess server({"--workers", "1"});
  auto c = server.client();
  const std::string running = submit(c, long_job())["id"];
  wait_for(c, running, {"running"}, 30s);
  const std::string queued = submit(c, quick_job())["id"];
  EXPECT_EQ(get_job(c, queued)["status"], "queued");
  expect_problem(c.Delete(("/v1/jobs/" + queued).c_str()), 409);
  expect_problem(c.Delete(("/v1/jobs/" + running).c_str()), 409);
  expect_problem(c.Get(("/v1/jobs/" + queued + "/result").c_str()), 409);

  auto res = c.Post(("/v1/jobs/" + queued + "/cancel").c_str());
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  const json doc = json::parse(res->body);
  EXPECT_EQ(doc["status"], "cancelled");
  EXPECT_EQ(doc["attempts"], 0);
  EXPECT_EQ(get_job(c, queued)["status"], "cancelled");
  EXPECT_EQ(c.Post(("/v1/jobs/" + running + "/cancel").c_str())->status, 202);
  EXPECT_EQ(wait_for(c, running, {"cancelled", "succeeded", "failed"}, 10s)["status"], "cancelled");
  EXPECT_EQ(server.stop(), 0);
}

// Reads an SSE stream to its end: the events' names and data.
std::vector<std::pair<std::string, json>> read_events(const ServerProcess& server, const std::string& id) {
  auto c = server.client(60s);
  std::string buffer;
  std::vector<std::pair<std::string, json>> events;
  auto res = c.Get(("/v1/jobs/" + id + "/events").c_str(), [&](const char* data, std::size_t n) {
    buffer.append(data, n);
    std::size_t end;
    while ((end = buffer.find("\n\n")) != std::string::npos) {
      const std::string block = buffer.substr(0, end);
      buffer.erase(0, end + 2);
      std::string name = "message", data_line;
      std::istringstream lines(block);
      for (std::string line; std::getline(lines, line);) {
        if (line.rfind("event: ", 0) == 0) name = line.substr(7);
        if (line.rfind("data: ", 0) == 0) data_line = line.substr(6);
      }
      if (!data_line.empty()) events.emplace_back(name, json::parse(data_line));
    }
    return true;
  });
  EXPECT_TRUE(res);
  if (res) {
    EXPECT_EQ(res->status, 200);
    EXPECT_EQ(res->get_header_value("Content-Type"), "text/event-stream");
  }
  return events;
}

TEST(ServerFlow, EventsStreamProgressUntilTheEnd) {
  ServerProcess server;
  auto c = server.client();
  // several starting points: long enough (about half a second) for progress events, which are
  // sent at most every 100 ms, to be seen by a client that subscribes after the submission
  json job = normal_job();
  job["solver"]["multistart"] = 8;
  const std::string id = submit(c, job)["id"];
  const auto events = read_events(server, id);
  ASSERT_GE(events.size(), 2u);
  std::size_t progress_with_numbers = 0;
  for (std::size_t i = 0; i + 1 < events.size(); ++i) {
    EXPECT_EQ(events[i].first, "progress");
    EXPECT_EQ(events[i].second["id"], id);
    progress_with_numbers += events[i].second["progress"].is_object();
  }
  EXPECT_GE(progress_with_numbers, 1u);
  EXPECT_EQ(events.back().first, "end");
  EXPECT_EQ(events.back().second["status"], "succeeded");

  // a finished job's stream is a single `end` event
  const auto finished = read_events(server, id);
  ASSERT_EQ(finished.size(), 1u);
  EXPECT_EQ(finished[0].first, "end");
  expect_problem(c.Get("/v1/jobs/0123456789abcdef0123456789abcdef/events"), 404);
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerFlow, WarmStartFromAFinishedJob) {
  ServerProcess server({"--workers", "1"});
  auto c = server.client();
  const std::string first = submit(c, normal_job(0.3))["id"];
  // not finished yet: 409 naming the field
  expect_problem(post_json(c, "/v1/jobs", {{"speed", 0.32}, {"warm_start", first}}), 409, "warm_start");
  const json first_done = wait_for(c, first, {"succeeded", "failed"});
  ASSERT_EQ(first_done["status"], "succeeded");

  json warm = normal_job(0.32);
  warm["warm_start"] = first;
  const std::string second = submit(c, warm)["id"];
  const json second_done = wait_for(c, second, {"succeeded", "failed"});
  ASSERT_EQ(second_done["status"], "succeeded") << second_done.dump();
  EXPECT_EQ(second_done["request"]["warm_start"], first);
  EXPECT_TRUE(second_done["result_summary"]["defined"].get<bool>());

  expect_problem(post_json(c, "/v1/jobs", {{"speed", 0.3}, {"warm_start", "0123456789abcdef0123456789abcdef"}}), 400,
                 "warm_start");
  const std::string sweep = submit(c, {{"speeds", {0.3}}, {"solver", {{"time_limit_s", 0.15}}}}, "/v1/sweeps")["id"];
  wait_for(c, sweep, {"succeeded", "failed"});
  expect_problem(post_json(c, "/v1/jobs", {{"speed", 0.3}, {"warm_start", sweep}}), 400, "warm_start");
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerFlow, SweepGivesCriterionVersusSpeed) {
  ServerProcess server;
  auto c = server.client();
  const json request = {{"speeds", {0.3, 0.4}}, {"coulomb_friction", false}, {"solver", {{"time_limit_s", 0.15}}}};
  const json created = submit(c, request, "/v1/sweeps");
  EXPECT_EQ(created["kind"], "sweep");
  const std::string id = created["id"];
  const json done = wait_for(c, id, {"succeeded", "failed"});
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  EXPECT_EQ(done["result_summary"]["points"], 2);

  const json result = parse(c.Get(("/v1/jobs/" + id + "/result").c_str()));
  EXPECT_EQ(result["schema"], "gaitsynth.sweep/1");
  EXPECT_EQ(result["coulomb_friction"], false);
  ASSERT_EQ(result["points"].size(), 2u);
  EXPECT_DOUBLE_EQ(result["points"][0]["speed"].get<double>(), 0.3);
  EXPECT_DOUBLE_EQ(result["points"][1]["speed"].get<double>(), 0.4);
  for (const json& p : result["points"]) EXPECT_EQ(p["schema"], "gaitsynth.result/1");

  expect_problem(c.Get(("/v1/jobs/" + id + "/trajectory").c_str()), 400, "point");
  expect_problem(c.Get(("/v1/jobs/" + id + "/trajectory?point=2").c_str()), 404);
  if (result["points"][1]["defined"].get<bool>()) {
    const json traj = parse(c.Get(("/v1/jobs/" + id + "/trajectory?point=1&half_steps=1").c_str()));
    EXPECT_DOUBLE_EQ(traj["speed"].get<double>(), 0.4);
  }
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerFlow, ListingIsPagedNewestFirstAndFiltered) {
  ServerProcess server({"--workers", "2"});
  auto c = server.client();
  std::vector<std::string> ids;
  for (int i = 0; i < 5; ++i) ids.push_back(submit(c, quick_job(0.3 + 0.01 * i))["id"]);
  for (const auto& id : ids) wait_for(c, id, {"succeeded", "failed", "cancelled"});
  const std::string cancelled = submit(c, long_job())["id"];
  c.Post(("/v1/jobs/" + cancelled + "/cancel").c_str());
  wait_for(c, cancelled, {"cancelled", "succeeded", "failed"});

  std::vector<std::string> listed;
  std::string token;
  int pages = 0;
  do {
    const std::string path = "/v1/jobs?page_size=2" + (token.empty() ? "" : "&page_token=" + token);
    const json page = parse(c.Get(path.c_str()));
    EXPECT_LE(page["jobs"].size(), 2u);
    for (const json& j : page["jobs"]) listed.push_back(j["id"]);
    token = page.value("next_page_token", "");
    ++pages;
  } while (!token.empty() && pages < 10);
  EXPECT_EQ(pages, 3);
  std::vector<std::string> expected(ids.rbegin(), ids.rend());
  expected.insert(expected.begin(), cancelled);
  EXPECT_EQ(listed, expected);

  const json only_cancelled = parse(c.Get("/v1/jobs?status=cancelled"));
  ASSERT_EQ(only_cancelled["jobs"].size(), 1u);
  EXPECT_EQ(only_cancelled["jobs"][0]["id"], cancelled);
  EXPECT_FALSE(only_cancelled.contains("next_page_token"));
  EXPECT_EQ(parse(c.Get("/v1/jobs?status=succeeded,cancelled&page_size=100"))["jobs"].size(), 6u);
  EXPECT_EQ(parse(c.Get("/v1/jobs?status=queued"))["jobs"].size(), 0u);
  expect_problem(c.Get("/v1/jobs?page_token=nonsense"), 400, "page_token");
  expect_problem(c.Get("/v1/jobs?status=done"), 400, "status");
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerFlow, ImagesOfAFinishedJob) {
  ServerProcess server;
  auto c = server.client();
  if (!parse(c.Get("/healthz"))["images"].get<bool>()) GTEST_SKIP() << "built without the render layer";
  const std::string id = submit(c, quick_job())["id"];
  ASSERT_EQ(wait_for(c, id, {"succeeded", "failed"})["status"], "succeeded");

  auto res = c.Get(("/v1/jobs/" + id + "/animation.gif?width=96&height=64&half_steps=1&dt=0.02").c_str());
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(res->get_header_value("Content-Type"), "image/gif");
  EXPECT_EQ(res->body.substr(0, 6), "GIF89a");
  res = c.Get(("/v1/jobs/" + id + "/frames/0.png?width=96&height=64").c_str());
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(res->body.substr(1, 3), "PNG");
  EXPECT_EQ(c.Get(("/v1/jobs/" + id + "/frames/0.png?width=96&height=64").c_str(),
                  {{"If-None-Match", res->get_header_value("ETag")}})
                ->status,
            304);
  res = c.Get(("/v1/jobs/" + id + "/plots/torque-velocity.png?width=160&height=120").c_str());
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(res->get_header_value("Content-Type"), "image/png");

  expect_problem(c.Get(("/v1/jobs/" + id + "/frames/100000.png").c_str()), 404);
  expect_problem(c.Get(("/v1/jobs/" + id + "/frames/01.png").c_str()), 404);
  expect_problem(c.Get(("/v1/jobs/" + id + "/plots/nope.png").c_str()), 404);
  expect_problem(c.Get(("/v1/jobs/" + id + "/plots/criterion-speed.png").c_str()), 404);
  expect_problem(c.Get(("/v1/jobs/" + id + "/frames/0.png?width=10").c_str()), 400, "width");
  expect_problem(c.Get(("/v1/jobs/" + id + "/frames/0.png?width=100000").c_str()), 400, "width");
  expect_problem(c.Get(("/v1/jobs/" + id + "/animation.gif?half_steps=50").c_str()), 400, "half_steps");
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerFlow, RobotHealthMetricsAndIndex) {
  ServerProcess server;
  auto c = server.client();
  auto res = c.Get("/v1/robots/rabbit");
  ASSERT_EQ(res->status, 200);
  const json robot = json::parse(res->body);
  EXPECT_EQ(robot["schema"], "gaitsynth.robot/1");
  EXPECT_DOUBLE_EQ(robot["links"]["torso"]["mass"].get<double>(), 12);
  EXPECT_EQ(c.Get("/v1/robots/rabbit", {{"If-None-Match", res->get_header_value("ETag")}})->status, 304);

  const json health = parse(c.Get("/healthz"));
  EXPECT_EQ(health["status"], "ok");
  EXPECT_EQ(health["schema_version"], kSchemaVersion);

  const std::string id = submit(c, quick_job())["id"];
  wait_for(c, id, {"succeeded", "failed"});
  // the job's metrics are counted just after its final state is stored: poll until they show
  for (int attempt = 0; attempt < 100; ++attempt) {
    res = c.Get("/metrics");
    ASSERT_EQ(res->status, 200);
    if (res->body.find("gaitsynth_jobs{status=\"succeeded\"} 1") != std::string::npos &&
        res->body.find("kind=\"optimize\",le=\"+Inf\"} 1") != std::string::npos)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(res->get_header_value("Content-Type").rfind("text/plain; version=0.0.4", 0), 0u);
  for (const char* needle :
       {"gaitsynth_http_requests_total{route=\"/v1/jobs\",method=\"POST\",status=\"202\"} 1",
        "gaitsynth_jobs{status=\"succeeded\"} 1", "gaitsynth_queue_length 0",
        "gaitsynth_optimization_duration_seconds_bucket{kind=\"optimize\",le=\"+Inf\"} 1",
        "gaitsynth_http_request_duration_seconds_bucket{route=\"/v1/jobs/{id}\"", "gaitsynth_sse_streams_open 0"})
    EXPECT_NE(res->body.find(needle), std::string::npos) << needle << "\n" << res->body;

  res = c.Get("/");
  ASSERT_EQ(res->status, 200);
  EXPECT_EQ(res->get_header_value("Content-Type").rfind("text/html", 0), 0u);
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerFlow, StaticFilesComeFromTheWebDirectoryOnly) {
  TempDir web;
  std::ofstream(web.path() / "index.html") << "<!doctype html><title>front</title>";
  std::filesystem::create_directories(web.path() / "js");
  std::ofstream(web.path() / "js" / "app.js") << "console.log(1);";
  std::ofstream(web.path() / ".secret") << "no";
  ServerProcess server({"--web", web.path().string()});
  auto c = server.client();
  auto res = c.Get("/");
  ASSERT_EQ(res->status, 200);
  EXPECT_EQ(res->body, "<!doctype html><title>front</title>");
  res = c.Get("/js/app.js");
  ASSERT_EQ(res->status, 200);
  EXPECT_EQ(res->get_header_value("Content-Type"), "text/javascript; charset=utf-8");
  EXPECT_EQ(c.Get("/js/app.js", {{"If-None-Match", res->get_header_value("ETag")}})->status, 304);
  expect_problem(c.Get("/.secret"), 404);
  expect_problem(c.Get("/js/missing.js"), 404);
  expect_problem(c.Get("/../server.log"), 404);
  expect_problem(c.Get("/js/..%2f..%2fserver.log"), 404);
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerFlow, BearerTokenGuardsTheApi) {
  ServerProcess server({"--token", "s3cret-token-for-tests"});
  auto c = server.client();
  auto res = c.Get("/v1/jobs");
  expect_problem(res, 401);
  EXPECT_EQ(res->get_header_value("WWW-Authenticate"), "Bearer realm=\"gaitsynth\"");
  expect_problem(c.Get("/v1/jobs", {{"Authorization", "Bearer wrong-token-for-tests"}}), 401);
  expect_problem(c.Get("/metrics"), 401);
  expect_problem(post_json(c, "/v1/jobs", quick_job()), 401);
  EXPECT_EQ(c.Get("/healthz")->status, 200);
  EXPECT_EQ(c.Get("/openapi.json")->status, 200);
  c.set_bearer_token_auth("s3cret-token-for-tests");
  EXPECT_EQ(c.Get("/v1/jobs")->status, 200);
  EXPECT_EQ(c.Get("/metrics")->status, 200);
  EXPECT_EQ(post_json(c, "/v1/jobs", quick_job())->status, 202);
  EXPECT_EQ(server.stop(), 0);
}

}  // namespace
}  // namespace gaitsynth::server::test
