// Many clients at once: every request answered as expected, every job ends. And the bounds that
// keep load from taking the server down: the job queue (503 + Retry-After), the number of event
// streams (429 + Retry-After) and their server-side timeout.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <atomic>
#include <mutex>

#include "tests/server/server_process.hpp"

namespace gaitsynth::server::test {
namespace {

TEST(ServerConcurrency, ManyClientsSubmittingAndPollingAtOnce) {
  ServerProcess server({"--workers", "2", "--queue-length", "500", "--http-threads", "24"});
  constexpr int kClients = 12;
  constexpr int kJobsPerClient = 3;
  std::atomic<int> failures{0};
  std::mutex mutex;
  std::vector<std::string> ids;
  std::vector<std::string> problems;
  const auto fail = [&](const std::string& what) {
    failures++;
    std::lock_guard lock(mutex);
    problems.push_back(what);
  };

  std::vector<std::thread> clients;
  for (int k = 0; k < kClients; ++k) {
    clients.emplace_back([&, k] {
      auto c = server.client(60s);
      std::vector<std::string> mine;
      for (int j = 0; j < kJobsPerClient; ++j) {
        const json body = k % 4 == 3 ? json{{"speeds", {0.3, 0.35}}, {"solver", {{"time_limit_s", 0.1}}}}
                                     : quick_job(0.25 + 0.01 * k + 0.002 * j);
        auto res = post_json(c, k % 4 == 3 ? "/v1/sweeps" : "/v1/jobs", body);
        if (!res || res->status != 202) {
          fail("submit: " + (res ? std::to_string(res->status) + " " + res->body : httplib::to_string(res.error())));
          continue;
        }
        mine.push_back(json::parse(res->body)["id"]);
      }
      // poll each job (and the list, and health) until it ends
      for (const std::string& id : mine) {
        const auto until = std::chrono::steady_clock::now() + 90s;
        while (true) {
          auto res = c.Get(("/v1/jobs/" + id).c_str());
          if (!res || res->status != 200) {
            fail("poll: " + (res ? std::to_string(res->status) : httplib::to_string(res.error())));
            break;
          }
          const std::string status = json::parse(res->body)["status"];
          if (status == "succeeded" || status == "failed" || status == "cancelled") {
            if (status != "succeeded") fail("job " + id + " ended " + status);
            break;
          }
          if (std::chrono::steady_clock::now() > until) {
            fail("job " + id + " did not end");
            break;
          }
          auto list = c.Get("/v1/jobs?page_size=5");
          if (!list || list->status != 200) fail("list");
          auto health = c.Get("/healthz");
          if (!health || health->status != 200) fail("health");
          std::this_thread::sleep_for(20ms);
        }
        if (k % 3 == 0) {
          auto res = c.Get(("/v1/jobs/" + id + "/result").c_str());
          if (!res || res->status != 200) fail("result");
        }
      }
      std::lock_guard lock(mutex);
      ids.insert(ids.end(), mine.begin(), mine.end());
    });
  }
  for (std::thread& t : clients) t.join();
  EXPECT_EQ(failures.load(), 0) << (problems.empty() ? "" : problems.front());
  EXPECT_EQ(ids.size(), static_cast<std::size_t>(kClients * kJobsPerClient));

  auto c = server.client();
  const json all = parse(c.Get("/v1/jobs?page_size=100"));
  EXPECT_EQ(all["jobs"].size(), ids.size());
  for (const json& j : all["jobs"]) EXPECT_EQ(j["status"], "succeeded") << j.dump();
  const std::string metrics = c.Get("/metrics")->body;
  EXPECT_NE(metrics.find("gaitsynth_jobs{status=\"succeeded\"} " + std::to_string(ids.size())), std::string::npos)
      << metrics;
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerConcurrency, AFullQueueAnswers503WithRetryAfter) {
  ServerProcess server({"--workers", "1", "--queue-length", "2"});
  auto c = server.client();
  const std::string running = submit(c, long_job())["id"];
  wait_for(c, running, {"running"}, 30s);
  const std::string q1 = submit(c, quick_job())["id"];
  const std::string q2 = submit(c, quick_job())["id"];
  auto res = post_json(c, "/v1/jobs", quick_job());
  expect_problem(res, 503);
  ASSERT_TRUE(res);
  const int retry = std::stoi(res->get_header_value("Retry-After"));
  EXPECT_GE(retry, 1);
  EXPECT_LE(retry, 600);
  EXPECT_EQ(json::parse(res->body)["code"], "queue_full");
  EXPECT_NE(c.Get("/metrics")->body.find("gaitsynth_queue_rejected_total 1"), std::string::npos);

  // room again once the queue drains
  c.Post(("/v1/jobs/" + running + "/cancel").c_str());
  wait_for(c, q2, {"succeeded", "failed"});
  EXPECT_EQ(post_json(c, "/v1/jobs", quick_job())->status, 202);
  (void)q1;
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerConcurrency, EventStreamsAreCappedAndTimedOut) {
  ServerProcess server({"--max-streams", "2", "--stream-timeout", "2"});
  auto c = server.client();
  const std::string id = submit(c, long_job())["id"];
  wait_for(c, id, {"running"}, 30s);

  std::atomic<int> opened{0};
  std::vector<std::string> bodies(2);
  std::vector<std::thread> streams;
  for (int i = 0; i < 2; ++i)
    streams.emplace_back([&, i] {
      auto sc = server.client(30s);
      auto res = sc.Get(("/v1/jobs/" + id + "/events").c_str(), [&](const char* data, std::size_t n) {
        if (bodies[i].empty()) opened++;
        bodies[i].append(data, n);
        return true;
      });
      EXPECT_TRUE(res);
    });
  const auto until = std::chrono::steady_clock::now() + 10s;
  while (opened.load() < 2 && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(10ms);
  ASSERT_EQ(opened.load(), 2);
  auto res = c.Get(("/v1/jobs/" + id + "/events").c_str());
  expect_problem(res, 429);
  EXPECT_EQ(res->get_header_value("Retry-After"), "5");

  // both streams end on their own after --stream-timeout, with a `timeout` event
  const auto t0 = std::chrono::steady_clock::now();
  for (std::thread& t : streams) t.join();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 8s);
  for (const std::string& body : bodies) {
    EXPECT_NE(body.find("event: progress"), std::string::npos);
    EXPECT_NE(body.find("event: timeout"), std::string::npos) << body.substr(0, 300);
  }
  // a stream slot is free again
  std::this_thread::sleep_for(100ms);
  EXPECT_NE(c.Get("/metrics")->body.find("gaitsynth_sse_streams_open 0"), std::string::npos);
  c.Post(("/v1/jobs/" + id + "/cancel").c_str());
  wait_for(c, id, {"cancelled", "succeeded", "failed"}, 10s);
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerConcurrency, AStreamWhoseClientLeavesFreesItsSlot) {
  ServerProcess server({"--max-streams", "1"});
  auto c = server.client();
  const std::string id = submit(c, long_job())["id"];
  wait_for(c, id, {"running"}, 30s);
  // a client that reads the start of the stream and goes away
  {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(server.port()));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    const std::string request = "GET /v1/jobs/" + id + "/events HTTP/1.1\r\nHost: x\r\n\r\n";
    ASSERT_EQ(::send(fd, request.data(), request.size(), 0), static_cast<ssize_t>(request.size()));
    char buf[256];
    ASSERT_GT(::recv(fd, buf, sizeof buf, 0), 0);
    EXPECT_EQ(std::string(buf, 12), "HTTP/1.1 200");
    ::close(fd);
  }
  const auto until = std::chrono::steady_clock::now() + 3s;  // the server looks every 0.5 s
  std::string metrics;
  while (std::chrono::steady_clock::now() < until) {
    metrics = c.Get("/metrics")->body;
    if (metrics.find("gaitsynth_sse_streams_open 0") != std::string::npos) break;
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_NE(metrics.find("gaitsynth_sse_streams_open 0"), std::string::npos);
  // the one slot is free for the next client
  auto sc = server.client(10s);
  bool got_event = false;
  std::string received;
  sc.Get(("/v1/jobs/" + id + "/events").c_str(), [&](const char* data, std::size_t n) {
    received.append(data, n);
    got_event = received.find("event: progress") != std::string::npos;
    return !got_event;  // stop reading after the first event
  });
  EXPECT_TRUE(got_event) << received;
  c.Post(("/v1/jobs/" + id + "/cancel").c_str());
  wait_for(c, id, {"cancelled", "succeeded", "failed"}, 10s);
  EXPECT_EQ(server.stop(), 0);
}

}  // namespace
}  // namespace gaitsynth::server::test
