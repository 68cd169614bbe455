// Attacks a single client can mount on loopback, each bounded in connections and time: slow
// request heads (slowloris), idle sockets, slow readers of a large body, many event streams. The
// attacker connects from 127.0.0.2, the probing client from 127.0.0.1 (another client address, as
// --max-client-connections counts per address). Each test asserts the event that matters: while
// the attack holds its connections, /healthz and GET /v1/jobs/{id} are answered. The servers run
// with --read-timeout and --keep-alive-timeout of 30 s, so a server that lets the attack hold its
// threads cannot answer before those pass; the probe's 5 s bound is a hang guard far below that.
// The slowest probe is recorded as the test property probe_max_ms (--gtest_output=xml).
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>

#include <algorithm>
#include <atomic>
#include <random>

#include "tests/server/server_process.hpp"

namespace gaitsynth::server::test {
namespace {

constexpr const char* kAttacker = "127.0.0.2";
constexpr auto kProbeGuard = 5s;

const std::vector<std::string> kServerArgs = {"--read-timeout", "30", "--keep-alive-timeout", "30", "--workers", "1"};

// A TCP connection from `source` (any 127/8 address is ours on loopback); -1 when refused.
int connect_from(const char* source, int port, int receive_buffer = 0) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return -1;
  if (receive_buffer > 0) ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &receive_buffer, sizeof receive_buffer);
  sockaddr_in src{};
  src.sin_family = AF_INET;
  ::inet_pton(AF_INET, source, &src.sin_addr);
  sockaddr_in dst{};
  dst.sin_family = AF_INET;
  dst.sin_port = htons(static_cast<uint16_t>(port));
  dst.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&src), sizeof src) != 0 ||
      ::connect(fd, reinterpret_cast<sockaddr*>(&dst), sizeof dst) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

void send_all(int fd, const std::string& text) {
  std::size_t sent = 0;
  while (sent < text.size()) {
    const ssize_t n = ::send(fd, text.data() + sent, text.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return;
    sent += static_cast<std::size_t>(n);
  }
}

// The attacking connections and what the server told them.
struct Attack {
  std::vector<int> fds;
  std::vector<std::string> received;
  std::vector<bool> closed;

  ~Attack() {
    for (int fd : fds)
      if (fd >= 0) ::close(fd);
  }
  void open(int n, int port, int receive_buffer = 0) {
    for (int i = 0; i < n; ++i) fds.push_back(connect_from(kAttacker, port, receive_buffer));
    received.resize(fds.size());
    closed.resize(fds.size(), false);
  }
  // Reads what has arrived, without blocking; `keep` bytes at most per connection are kept.
  void drain(std::size_t keep = 4096) {
    for (std::size_t i = 0; i < fds.size(); ++i) {
      if (fds[i] < 0 || closed[i]) continue;
      char buf[4096];
      const ssize_t n = ::recv(fds[i], buf, sizeof buf, MSG_DONTWAIT);
      if (n > 0 && received[i].size() < keep) received[i].append(buf, static_cast<std::size_t>(n));
      if (n == 0) closed[i] = true;
    }
  }
  int count_open() const {
    int n = 0;
    for (std::size_t i = 0; i < fds.size(); ++i) n += fds[i] >= 0 && !closed[i];
    return n;
  }
  int count_starting(const std::string& prefix) const {
    return static_cast<int>(std::count_if(received.begin(), received.end(),
                                          [&](const std::string& r) { return r.rfind(prefix, 0) == 0; }));
  }
};

// Probes `paths` `rounds` times, each on a fresh connection from 127.0.0.1; returns the slowest
// answer in ms, and fails the test for a missing or non-200 answer or one slower than the guard.
double probe(const ServerProcess& server, const std::vector<std::string>& paths, int rounds) {
  double slowest = 0;
  for (int r = 0; r < rounds; ++r) {
    for (const std::string& path : paths) {
      httplib::Client c("127.0.0.1", server.port());
      c.set_connection_timeout(10, 0);
      c.set_read_timeout(std::chrono::seconds(40));
      const auto start = std::chrono::steady_clock::now();
      auto res = c.Get(path.c_str());
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
      slowest = std::max(slowest, ms);
      EXPECT_TRUE(res && res->status == 200) << path << ": " << (res ? std::to_string(res->status) : httplib::to_string(res.error()));
      const double guard_ms = std::chrono::duration<double, std::milli>(kProbeGuard).count();
      EXPECT_LT(ms, guard_ms) << path;
    }
    std::this_thread::sleep_for(100ms);
  }
  ::testing::Test::RecordProperty("probe_max_ms", static_cast<int>(std::ceil(slowest)));
  return slowest;
}

std::string finished_job(ServerProcess& server) {
  auto c = server.client();
  const std::string id = submit(c, quick_job())["id"];
  wait_for(c, id, {"succeeded"});
  return id;
}

TEST(ServerAbuse, SlowlorisFromOneAddressLeavesOthersServed) {
  ServerProcess server(kServerArgs);
  const std::string id = finished_job(server);
  Attack attack;
  attack.open(200, server.port());
  // request heads that never end: one more header byte per connection every 200 ms
  for (int fd : attack.fds)
    if (fd >= 0) send_all(fd, "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: ");
  std::atomic<bool> stop{false};
  std::thread drip([&] {
    while (!stop) {
      for (int fd : attack.fds)
        if (fd >= 0) (void)::send(fd, "a", 1, MSG_NOSIGNAL | MSG_DONTWAIT);
      std::this_thread::sleep_for(200ms);
    }
  });
  std::this_thread::sleep_for(300ms);
  probe(server, {"/healthz", "/v1/jobs/" + id}, 5);
  stop = true;
  drip.join();
  attack.drain();
  // the attack still holds connections (the server did not simply drop them all), and what it
  // could not open was refused at once rather than left waiting
  EXPECT_GE(attack.count_open(), 32);
  EXPECT_EQ(attack.count_starting("HTTP/1.1 200"), 0);
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerAbuse, IdleSocketsFromOneAddressLeaveOthersServed) {
  ServerProcess server(kServerArgs);
  const std::string id = finished_job(server);
  Attack attack;
  attack.open(200, server.port());
  std::this_thread::sleep_for(300ms);
  probe(server, {"/healthz", "/v1/jobs/" + id}, 5);
  attack.drain();
  EXPECT_GE(attack.count_open(), 32);
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerAbuse, SlowReadersOfALargeTrajectoryLeaveOthersServed) {
  ServerProcess server(kServerArgs);
  const std::string id = finished_job(server);
  const std::string big = "/v1/jobs/" + id + "/trajectory?half_steps=20&dt=0.002";
  {  // sampled once (the samples are cached, their text is not), so that the attack measures writing
    auto c = server.client(120s);
    auto res = c.Get(big.c_str());
    ASSERT_TRUE(res) << httplib::to_string(res.error());
    ASSERT_EQ(res->status, 200) << res->body;
    ASSERT_GT(res->body.size(), 8u << 20) << "the body must be far larger than the socket buffers";
  }
  Attack attack;
  attack.open(50, server.port(), 4096);
  for (int fd : attack.fds)
    if (fd >= 0) send_all(fd, "GET " + big + " HTTP/1.1\r\nHost: x\r\n\r\n");
  std::this_thread::sleep_for(500ms);
  probe(server, {"/healthz", "/v1/jobs/" + id}, 5);
  attack.drain(64);
  EXPECT_EQ(attack.count_starting("HTTP/1.1 200"), 50) << "every slow reader is being served";
  EXPECT_EQ(server.stop(), 0);
}

// A long trajectory is written a piece at a time from its compact samples: sent chunked, never
// held whole nor cached as text (the cache grows by the samples only, far less than the body),
// revalidated from its ETag without sampling, and equal to the same trajectory cut shorter.
TEST(ServerAbuse, LongTrajectoriesAreStreamedNotHeld) {
  ServerProcess server;
  const std::string id = finished_job(server);
  auto c = server.client(120s);
  const auto cache_bytes = [&] {
    auto m = c.Get("/metrics");
    const std::string name = "\ngaitsynth_cache_bytes ";
    const std::size_t at = m ? m->body.find(name) : std::string::npos;
    return at == std::string::npos ? -1.0 : std::stod(m->body.substr(at + name.size()));
  };
  const double before = cache_bytes();
  ASSERT_GE(before, 0);
  std::size_t sample_count = 0;
  double after_json = -1;
  for (const std::string format : {"", "&format=csv"}) {
    const std::string big = "/v1/jobs/" + id + "/trajectory?half_steps=20&dt=0.001" + format;
    auto res = c.Get(big.c_str());
    ASSERT_TRUE(res) << httplib::to_string(res.error());
    ASSERT_EQ(res->status, 200) << res->body.substr(0, 400);
    EXPECT_EQ(res->get_header_value("Transfer-Encoding"), "chunked") << big;
    EXPECT_FALSE(res->has_header("Content-Length")) << big;
    ASSERT_GT(res->body.size(), 10u << 20) << big;
    const std::string etag = res->get_header_value("ETag");
    ASSERT_FALSE(etag.empty());
    if (format.empty()) {
      // the samples are held (about 0.5 kB each), the 30 MB of text is not
      EXPECT_LT(cache_bytes() - before, 0.4 * static_cast<double>(res->body.size())) << big;
      const json doc = json::parse(res->body, nullptr, false);
      ASSERT_TRUE(doc.is_object());
      EXPECT_EQ(doc["half_steps"], 20);
      const json& samples = doc["samples"];
      ASSERT_GT(samples.size(), 18000u);
      sample_count = samples.size();
      // the first half step is the one a short (whole, cached) trajectory has
      auto small = c.Get(("/v1/jobs/" + id + "/trajectory?half_steps=1&dt=0.001").c_str());
      ASSERT_TRUE(small && small->status == 200);
      EXPECT_TRUE(small->has_header("Content-Length"));
      const json first = json::parse(small->body)["samples"];
      for (std::size_t i = 0; i < first.size(); ++i) ASSERT_EQ(samples[i], first[i]) << "samples[" << i << "]";
      double previous = -1;
      for (std::size_t i = 0; i < samples.size(); ++i) {
        ASSERT_GE(samples[i]["t"].get<double>(), previous) << "samples[" << i << "].t";
        previous = samples[i]["t"].get<double>();
      }
      after_json = cache_bytes();
    } else {
      EXPECT_EQ(cache_bytes(), after_json) << "the CSV is written from the same held samples";
      EXPECT_EQ(static_cast<std::size_t>(std::count(res->body.begin(), res->body.end(), '\n')), 2 + sample_count)
          << "comment, header, one row a sample";
    }
    // revalidation: 304, no body, the same ETag
    auto again = c.Get(big.c_str(), {{"If-None-Match", etag}});
    ASSERT_TRUE(again);
    EXPECT_EQ(again->status, 304);
    EXPECT_TRUE(again->body.empty());
    EXPECT_EQ(again->get_header_value("ETag"), etag);
    // and the same bytes a second time, from the held samples
    auto second = c.Get(big.c_str());
    ASSERT_TRUE(second && second->status == 200);
    EXPECT_TRUE(second->body == res->body) << big;
  }
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerAbuse, FiveHundredEventStreamsLeaveOthersServed) {
  ServerProcess server(kServerArgs);
  const std::string done = finished_job(server);
  auto c = server.client();
  const std::string running = submit(c, long_job())["id"];
  Attack attack;
  attack.open(500, server.port());
  for (int fd : attack.fds)
    if (fd >= 0) send_all(fd, "GET /v1/jobs/" + running + "/events HTTP/1.1\r\nHost: x\r\n\r\n");
  std::this_thread::sleep_for(500ms);
  probe(server, {"/healthz", "/v1/jobs/" + done, "/v1/jobs/" + running}, 5);
  attack.drain(256);
  // the streams the server allows are open; every other subscriber had an answer, none hangs
  int answered = 0;
  for (std::size_t i = 0; i < attack.fds.size(); ++i) answered += !attack.received[i].empty() || attack.closed[i] || attack.fds[i] < 0;
  EXPECT_EQ(answered, 500);
  EXPECT_EQ(attack.count_starting("HTTP/1.1 200"), 8) << "--max-streams (8) streams";
  EXPECT_EQ(post_json(c, "/v1/jobs/" + running + "/cancel", json::object())->status, 202);
  EXPECT_EQ(server.stop(), 0);
}

// --- small holes ----------------------------------------------------------------------------------

TEST(ServerAbuse, PostWithoutLengthOrBodyIsAnsweredAtOnce) {
  ServerProcess server(kServerArgs);
  const std::string id = finished_job(server);
  // no Content-Length, no body: an empty body (the old server read until its 30 s timeout)
  const RawReply r = raw_exchange(server.port(), "POST /v1/jobs/" + id + "/cancel HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n", 3000ms);
  EXPECT_EQ(r.data.rfind("HTTP/1.1 409", 0), 0u) << r.data;  // it has finished: nothing to cancel
  EXPECT_NE(r.data.find("already_finished"), std::string::npos) << r.data;
  const RawReply submit = raw_exchange(server.port(), "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n", 3000ms);
  EXPECT_EQ(submit.data.rfind("HTTP/1.1 400", 0), 0u) << submit.data;
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerAbuse, MediaTypeTokenSchemeAndKeysAreExact) {
  ServerProcess server({"--token", "abuse-token-1"});
  auto c = server.client();
  const httplib::Headers auth = {{"Authorization", "Bearer abuse-token-1"}};
  const std::string body = quick_job().dump();
  // a media type that merely starts like JSON is refused; parameters are allowed
  expect_problem(c.Post("/v1/jobs", auth, body, "application/jsonx"), 415);
  expect_problem(c.Post("/v1/jobs", auth, body, "application/json-seq"), 415);
  auto ok = c.Post("/v1/jobs", auth, body, "Application/JSON ; charset=utf-8");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 202) << ok->body;
  // the scheme is case-insensitive
  for (const char* header : {"bearer abuse-token-1", "BEARER abuse-token-1", "Bearer  abuse-token-1"}) {
    auto res = c.Get("/v1/jobs", {{"Authorization", header}});
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 200) << header;
  }
  for (const char* header : {"Bearerabuse-token-1", "Basic abuse-token-1", "bearer abuse-token-2"}) {
    auto res = c.Get("/v1/jobs", {{"Authorization", header}});
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 401) << header;
  }
  // a key with a NUL is echoed whole, escaped, not cut at the NUL
  auto res = c.Post("/v1/jobs", auth, std::string(R"({"speed\u0000": 0.3})"), "application/json");
  expect_problem(res, 400);
  const json doc = json::parse(res->body);
  EXPECT_EQ(doc["field"].get<std::string>(), std::string("speed\0", 6));
  EXPECT_EQ(doc["detail"].get<std::string>(), std::string("speed\0: unknown field", 21)) << res->body;
  EXPECT_EQ(server.stop(), 0);
}

TEST(ServerAbuse, SymlinksOutOfTheWebDirectoryAreNotFollowed) {
  TempDir dir;
  const auto web = dir.path() / "web";
  std::filesystem::create_directories(web / "sub");
  std::ofstream(web / "index.html") << "<!doctype html><title>t</title>";
  std::ofstream(web / "sub" / "inside.txt") << "inside";
  std::ofstream(dir.path() / "secret.txt") << "TOP-SECRET-CONTENT";
  std::filesystem::create_symlink(dir.path() / "secret.txt", web / "leak.txt");
  std::filesystem::create_symlink(dir.path(), web / "up");
  std::filesystem::create_symlink(web / "sub" / "inside.txt", web / "alias.txt");
  ServerProcess server({"--web", web.string()});
  auto c = server.client();
  for (const char* path : {"/leak.txt", "/up/secret.txt"}) {
    auto res = c.Get(path);
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 404) << path;
    EXPECT_EQ(res->body.find("TOP-SECRET"), std::string::npos) << path;
  }
  auto alias = c.Get("/alias.txt");  // a link that stays inside is served
  ASSERT_TRUE(alias);
  EXPECT_EQ(alias->status, 200);
  EXPECT_EQ(alias->body, "inside");
  EXPECT_EQ(server.stop(), 0);
}

// --- a damaged store ------------------------------------------------------------------------------

TEST(ServerAbuse, DamagedStoreIsRefusedAndAnEmptyFileIsReported) {
  TempDir dir;
  const auto data = dir.path() / "data";
  {
    ServerProcess server({}, data);
    auto c = server.client();
    for (int i = 0; i < 3; ++i) submit(c, quick_job());
    auto health = c.Get("/healthz");
    ASSERT_TRUE(health);
    EXPECT_EQ(json::parse(health->body)["store"]["status"], "ok") << health->body;
    std::this_thread::sleep_for(500ms);
    EXPECT_EQ(server.stop(), 0);
  }
  const auto db = data / "gaitsynth.db";
  ASSERT_GT(std::filesystem::file_size(db), 8192u);
  {  // two pages of noise in the middle of the file
    std::fstream f(db, std::ios::in | std::ios::out | std::ios::binary);
    std::mt19937 rng(7);
    std::string noise(8192, '\0');
    for (char& ch : noise) ch = static_cast<char>(rng());
    f.seekp(4096);
    f.write(noise.data(), static_cast<std::streamsize>(noise.size()));
  }
  try {
    ServerProcess damaged({}, data);
    ADD_FAILURE() << "the server started on a damaged store";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("is damaged"), std::string::npos) << e.what();
  }
  // cut to 0 bytes: taken as a new store, with a warning naming the file
  std::filesystem::resize_file(db, 0);
  std::filesystem::remove(data / "gaitsynth.db-wal");
  std::filesystem::remove(data / "gaitsynth.db-shm");
  ServerProcess emptied({}, data);
  EXPECT_NE(emptied.log().find("store_empty_file"), std::string::npos) << emptied.log();
  EXPECT_EQ(emptied.stop(), 0);
}

// --- every artefact at every number of half steps -------------------------------------------------

// Long trajectories once had time going backwards at half-step boundaries: the renderer refused
// the server's own data and the server blamed the client. Every artefact must now be drawable at
// every half_steps the server accepts, and /trajectory's time never going backwards.
TEST(ServerAbuse, EveryArtefactAtEveryHalfStepCount) {
  ServerProcess server;
  auto c = server.client(120s);
  const std::string id = finished_job(server);
  const std::string sweep = submit(c, {{"speeds", {0.3, 0.4}}, {"solver", {{"time_limit_s", 0.15}}}}, "/v1/sweeps")["id"];
  wait_for(c, sweep, {"succeeded"});
  const auto get = [&](const std::string& path) {
    auto res = c.Get(path.c_str());
    EXPECT_TRUE(res) << path;
    if (res) {
      EXPECT_EQ(res->status, 200) << path << ": " << res->body;
    }
    return res ? res->body : std::string();
  };
  constexpr int kMaxHalfSteps = 20;      // the server's default --max-half-steps
  constexpr int kMaxGifHalfSteps = 8;    // and --max-gif-half-steps
  const std::string image = "width=64&height=48&dt=0.1";
  for (int n = 1; n <= kMaxHalfSteps; ++n) {
    const std::string hs = "half_steps=" + std::to_string(n);
    for (const std::string& base : {"/v1/jobs/" + id + "/trajectory?" + hs, "/v1/jobs/" + sweep + "/trajectory?point=1&" + hs}) {
      const json traj = json::parse(get(base), nullptr, false);
      ASSERT_TRUE(traj.is_object()) << base;
      const json& samples = traj["samples"];
      ASSERT_GT(samples.size(), 2u) << base;
      double previous = -1;
      for (std::size_t i = 0; i < samples.size(); ++i) {
        const double t = samples[i]["t"].get<double>();
        // never backwards (a phase's end and the next one's start share their instant)
        ASSERT_GE(t, previous) << base << ": samples[" << i << "].t";
        previous = t;
      }
    }
    get("/v1/jobs/" + id + "/trajectory?format=csv&" + hs);
    for (const char* plot : {"torque-velocity", "normal-forces", "joints", "alpha"})
      get("/v1/jobs/" + id + "/plots/" + plot + ".png?" + hs + "&" + image);
    get("/v1/jobs/" + id + "/frames/0.png?" + hs + "&" + image);
    if (n <= kMaxGifHalfSteps) get("/v1/jobs/" + id + "/animation.gif?" + hs + "&" + image);
  }
  EXPECT_EQ(server.stop(), 0);
}

}  // namespace
}  // namespace gaitsynth::server::test
