// What survives the process: finished jobs and their results across a graceful restart; a job
// running when the process is killed (kill -9) is re-queued, or failed with the reason once its
// attempts are used up, never left `running`; SIGTERM/SIGINT stop the server with exit code 0 and
// handle running jobs per --shutdown.
#include "tests/server/server_process.hpp"

namespace gaitsynth::server::test {
namespace {

TEST(ServerRestart, FinishedJobsAndResultsSurviveARestart) {
  ServerProcess server;
  std::string id, result_body, result_etag;
  {
    auto c = server.client();
    id = submit(c, quick_job())["id"];
    ASSERT_EQ(wait_for(c, id, {"succeeded", "failed"})["status"], "succeeded");
    auto res = c.Get(("/v1/jobs/" + id + "/result").c_str());
    ASSERT_EQ(res->status, 200);
    result_body = res->body;
    result_etag = res->get_header_value("ETag");
  }
  ASSERT_EQ(server.stop(SIGTERM), 0);
  EXPECT_TRUE(std::filesystem::exists(server.data_dir() / "gaitsynth.db"));

  server.restart();
  auto c = server.client();
  const json job = get_job(c, id);
  EXPECT_EQ(job["status"], "succeeded");
  EXPECT_EQ(job["attempts"], 1);
  EXPECT_TRUE(job["result_summary"].is_object());
  auto res = c.Get(("/v1/jobs/" + id + "/result").c_str());
  ASSERT_EQ(res->status, 200);
  EXPECT_EQ(res->body, result_body);
  EXPECT_EQ(res->get_header_value("ETag"), result_etag);
  EXPECT_EQ(c.Get(("/v1/jobs/" + id + "/result").c_str(), {{"If-None-Match", result_etag}})->status, 304);
  EXPECT_EQ(c.Get(("/v1/jobs/" + id + "/trajectory?format=csv").c_str())->status, 200);
  const json list = parse(c.Get("/v1/jobs"));
  ASSERT_EQ(list["jobs"].size(), 1u);
  EXPECT_EQ(list["jobs"][0]["id"], id);
  EXPECT_EQ(server.stop(SIGINT), 0);
}

TEST(ServerRestart, KilledWhileRunningTheJobIsRequeued) {
  ServerProcess server;  // --max-attempts 2 (default)
  std::string id;
  {
    auto c = server.client();
    id = submit(c, long_job())["id"];
    wait_for(c, id, {"running"}, 30s);
  }
  server.kill9();

  server.restart();
  auto c = server.client();
  const json job = get_job(c, id);
  EXPECT_TRUE(job["status"] == "queued" || job["status"] == "running") << job.dump();
  EXPECT_NE(job["error"].get<std::string>().find("interrupted"), std::string::npos) << job.dump();
  EXPECT_NE(job["error"].get<std::string>().find("re-queued"), std::string::npos) << job.dump();
  // it runs again: a second attempt
  const json again = wait_for(c, id, {"running"}, 30s);
  EXPECT_EQ(again["attempts"], 2);
  EXPECT_EQ(c.Post(("/v1/jobs/" + id + "/cancel").c_str())->status, 202);
  EXPECT_EQ(wait_for(c, id, {"cancelled", "succeeded", "failed"}, 10s)["status"], "cancelled");
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerRestart, KilledWithNoAttemptLeftTheJobFailsWithTheReason) {
  ServerProcess server({"--max-attempts", "1"});
  std::string id, queued;
  {
    auto c = server.client();
    id = submit(c, long_job())["id"];
    wait_for(c, id, {"running"}, 30s);
    queued = submit(c, quick_job())["id"];  // waits for the only worker
    EXPECT_EQ(get_job(c, queued)["status"], "queued");
  }
  server.kill9();

  server.restart();
  auto c = server.client();
  const json job = get_job(c, id);
  EXPECT_EQ(job["status"], "failed") << job.dump();
  const std::string reason = job["error"];
  EXPECT_NE(reason.find("interrupted"), std::string::npos) << reason;
  EXPECT_NE(reason.find("not retried"), std::string::npos) << reason;
  EXPECT_TRUE(job["finished_at"].is_string());
  // the job that was only queued is not lost either: it runs now
  EXPECT_EQ(wait_for(c, queued, {"succeeded", "failed", "cancelled"})["status"], "succeeded");
  EXPECT_EQ(parse(c.Get("/v1/jobs?status=running,queued"))["jobs"].size(), 0u);
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerRestart, SigtermWithRequeuePutsRunningJobsBack) {
  ServerProcess server({"--shutdown", "requeue"});
  std::string id;
  {
    auto c = server.client();
    id = submit(c, long_job())["id"];
    wait_for(c, id, {"running"}, 30s);
  }
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(server.stop(SIGTERM), 0);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 10s);

  server.restart();
  auto c = server.client();
  const json job = wait_for(c, id, {"running"}, 30s);
  EXPECT_EQ(job["attempts"], 1) << "a graceful stop does not use up an attempt";
  c.Post(("/v1/jobs/" + id + "/cancel").c_str());
  wait_for(c, id, {"cancelled", "succeeded", "failed"}, 10s);
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerRestart, SigtermWithFinishLetsRunningJobsEnd) {
  ServerProcess server({"--shutdown", "finish", "--shutdown-grace", "60"});
  std::string id;
  {
    auto c = server.client();
    id = submit(c, normal_job())["id"];
    wait_for(c, id, {"running"}, 30s);
  }
  EXPECT_EQ(server.stop(SIGTERM), 0);
  server.restart();
  auto c = server.client();
  EXPECT_EQ(get_job(c, id)["status"], "succeeded");
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerRestart, SigtermWithCancelCancelsRunningJobs) {
  ServerProcess server({"--shutdown", "cancel"});
  std::string id;
  {
    auto c = server.client();
    id = submit(c, long_job())["id"];
    wait_for(c, id, {"running"}, 30s);
  }
  EXPECT_EQ(server.stop(SIGINT), 0);
  server.restart();
  auto c = server.client();
  const json job = get_job(c, id);
  EXPECT_EQ(job["status"], "cancelled");
  EXPECT_NE(job["error"].get<std::string>().find("shut down"), std::string::npos);
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerRestart, ASecondServerOnTheSameDataDirectoryIsRefused) {
  ServerProcess server;
  EXPECT_THROW(ServerProcess({}, server.data_dir()), std::runtime_error);
  EXPECT_EQ(server.stop(), 0);
}

}  // namespace
}  // namespace gaitsynth::server::test
