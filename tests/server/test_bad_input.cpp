// Bad input of every kind gets the right status and an application/problem+json body naming the
// field, and the server keeps serving: malformed JSON, wrong types, missing and unknown fields,
// non-finite and huge numbers, oversize and chunked bodies, unknown ids, wrong methods; plus what
// cpp-httplib 0.11.4 would get wrong on its own (connections left open after an unread body,
// smuggled requests, spoofed REMOTE_ADDR, exception text in headers, connection floods).
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include "tests/server/server_process.hpp"

namespace gaitsynth::server::test {
namespace {

struct BadCase {
  const char* name;
  const char* method;
  std::string path;
  std::string body;
  int status;
  std::string field;  // "" when no field applies
  std::string content_type = "application/json";
};

std::string deep_nesting(int depth) { return std::string(depth, '[') + std::string(depth, ']'); }

std::string many_speeds(int n) {
  json speeds = json::array();
  for (int i = 0; i < n; ++i) speeds.push_back(0.1 + 0.01 * i);
  return json{{"speeds", speeds}}.dump();
}

class BadInput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server_ = new ServerProcess(
        {"--max-time-limit", "30", "--max-sweep-speeds", "10", "--max-samples", "5000", "--max-multistart", "8"});
    auto c = server_->client();
    finished_id_ = submit(c, quick_job())["id"];
    wait_for(c, finished_id_, {"succeeded", "failed"});
  }
  static void TearDownTestSuite() {
    if (server_) {
      EXPECT_EQ(server_->stop(), 0);
    }
    delete server_;
    server_ = nullptr;
  }
  static ServerProcess* server_;
  static std::string finished_id_;
};
ServerProcess* BadInput::server_ = nullptr;
std::string BadInput::finished_id_;

httplib::Result send(httplib::Client& c, const BadCase& t) {
  const std::string m = t.method;
  if (m == "GET") return c.Get(t.path.c_str());
  if (m == "DELETE") return c.Delete(t.path.c_str());
  if (m == "PUT") return c.Put(t.path.c_str(), t.body, t.content_type.c_str());
  if (m == "PATCH") return c.Patch(t.path.c_str(), t.body, t.content_type.c_str());
  if (m == "OPTIONS") return c.Options(t.path.c_str());
  return c.Post(t.path.c_str(), t.body, t.content_type.c_str());
}

TEST_F(BadInput, EachGetsItsStatusAndAProblemNamingTheField) {
  const std::string unknown = "/v1/jobs/0123456789abcdef0123456789abcdef";
  const std::string done = "/v1/jobs/" + finished_id_;
  const std::vector<BadCase> cases = {
      // malformed JSON
      {"truncated", "POST", "/v1/jobs", R"({"speed": )", 400, ""},
      {"truncated in a nested object", "POST", "/v1/jobs", R"({"speed": 0.3, "robot": {"gravity": )", 400, "robot.gravity"},
      {"not JSON", "POST", "/v1/jobs", "speed=0.3", 400, ""},
      {"empty body", "POST", "/v1/jobs", "", 400, ""},
      {"trailing garbage", "POST", "/v1/jobs", R"({"speed": 0.3} x)", 400, ""},
      {"NaN literal", "POST", "/v1/jobs", R"({"speed": NaN})", 400, "speed"},
      {"Infinity literal", "POST", "/v1/jobs", R"({"speed": Infinity})", 400, "speed"},
      {"number overflow", "POST", "/v1/jobs", R"({"speed": 1e400})", 400, "speed"},
      {"duplicate key", "POST", "/v1/jobs", R"({"speed": 0.3, "speed": 0.4})", 400, "speed"},
      {"nesting too deep", "POST", "/v1/jobs", R"({"speed": 0.3, "robot": )" + deep_nesting(100) + "}", 400, ""},
      {"invalid UTF-8 in a key", "POST", "/v1/jobs", "{\"sp\xff\xfe\": 0.3}", 400, ""},
      {"top level array", "POST", "/v1/jobs", "[0.3]", 400, ""},
      // missing and unknown fields
      {"missing speed", "POST", "/v1/jobs", "{}", 400, "speed"},
      {"unknown field", "POST", "/v1/jobs", R"({"speed": 0.3, "sped": 1})", 400, "sped"},
      {"unknown nested field", "POST", "/v1/jobs", R"({"speed": 0.3, "robot": {"links": {"torso": {"mas": 1}}}})", 400,
       "robot.links.torso.mas"},
      {"unknown solver field", "POST", "/v1/jobs", R"({"speed": 0.3, "solver": {"threads": 4}})", 400, "solver.threads"},
      {"speeds in a single job", "POST", "/v1/jobs", R"({"speeds": [0.3]})", 400, "speeds"},
      {"speed in a sweep", "POST", "/v1/sweeps", R"({"speed": 0.3})", 400, "speed"},
      {"sweep without speeds", "POST", "/v1/sweeps", "{}", 400, "speeds"},
      // wrong types
      {"speed as a string", "POST", "/v1/jobs", R"({"speed": "0.3"})", 400, "speed"},
      {"speed as null", "POST", "/v1/jobs", R"({"speed": null})", 400, "speed"},
      {"speed as an array", "POST", "/v1/jobs", R"({"speed": [0.3]})", 400, "speed"},
      {"robot as a number", "POST", "/v1/jobs", R"({"speed": 0.3, "robot": 1})", 400, "robot"},
      {"gravity as a string", "POST", "/v1/jobs", R"({"speed": 0.3, "robot": {"gravity": "9.81"}})", 400, "robot.gravity"},
      {"friction flag as a string", "POST", "/v1/jobs", R"({"speed": 0.3, "coulomb_friction": "no"})", 400,
       "coulomb_friction"},
      {"torque template pair", "POST", "/v1/jobs", R"({"speed": 0.3, "limits": {"torque_template": [[0, "x"]]}})", 400,
       "limits.torque_template[0][1]"},
      {"warm start as a number", "POST", "/v1/jobs", R"({"speed": 0.3, "warm_start": 12})", 400, "warm_start"},
      {"warm start not an id", "POST", "/v1/jobs", R"({"speed": 0.3, "warm_start": "../etc"})", 400, "warm_start"},
      {"unknown warm start", "POST", "/v1/jobs",
       R"({"speed": 0.3, "warm_start": "0123456789abcdef0123456789abcdef"})", 400, "warm_start"},
      {"solver algorithm", "POST", "/v1/jobs", R"({"speed": 0.3, "solver": {"algorithm": "newton"}})", 400,
       "solver.algorithm"},
      {"iterations not an integer", "POST", "/v1/jobs", R"({"speed": 0.3, "solver": {"max_iterations": 1.5}})", 400,
       "solver.max_iterations"},
      {"speeds element", "POST", "/v1/sweeps", R"({"speeds": [0.3, "fast"]})", 400, "speeds[1]"},
      // numbers out of range
      {"huge speed", "POST", "/v1/jobs", R"({"speed": 1e308})", 400, "speed"},
      {"negative speed", "POST", "/v1/jobs", R"({"speed": -0.3})", 400, "speed"},
      {"zero speed", "POST", "/v1/jobs", R"({"speed": 0})", 400, "speed"},
      {"huge mass", "POST", "/v1/jobs", R"({"speed": 0.3, "robot": {"links": {"torso": {"mass": 1e300}}}})", 400,
       "robot.links.torso.mass"},
      {"time limit above the server's", "POST", "/v1/jobs", R"({"speed": 0.3, "solver": {"time_limit_s": 31}})", 400,
       "solver.time_limit_s"},
      {"too many starts", "POST", "/v1/jobs", R"({"speed": 0.3, "solver": {"multistart": 9}})", 400, "solver.multistart"},
      {"too many speeds", "POST", "/v1/sweeps", many_speeds(11), 400, "speeds"},
      {"speeds not increasing", "POST", "/v1/sweeps", R"({"speeds": [0.4, 0.3]})", 400, "speeds[1]"},
      {"empty speeds", "POST", "/v1/sweeps", R"({"speeds": []})", 400, "speeds"},
      // media types
      {"text body", "POST", "/v1/jobs", R"({"speed": 0.3})", 415, "", "text/plain"},
      {"form body", "POST", "/v1/sweeps", "speeds=0.3", 415, "", "application/x-www-form-urlencoded"},
      // unknown ids
      {"unknown job", "GET", unknown, "", 404, ""},
      {"malformed id", "GET", "/v1/jobs/xyz", "", 404, ""},
      {"id with a dot", "GET", "/v1/jobs/..", "", 404, ""},
      {"unknown job result", "GET", unknown + "/result", "", 404, ""},
      {"unknown job trajectory", "GET", unknown + "/trajectory", "", 404, ""},
      {"unknown job events", "GET", unknown + "/events", "", 404, ""},
      {"unknown job frame", "GET", unknown + "/frames/0.png", "", 404, ""},
      {"cancel unknown job", "POST", unknown + "/cancel", "", 404, ""},
      {"delete unknown job", "DELETE", unknown, "", 404, ""},
      {"unknown route", "GET", "/v1/nothing", "", 404, ""},
      {"unknown POST route", "POST", "/v2/jobs", R"({"speed": 0.3})", 404, ""},
      // wrong methods
      {"PUT jobs", "PUT", "/v1/jobs", R"({"speed": 0.3})", 405, ""},
      {"DELETE jobs", "DELETE", "/v1/jobs", "", 405, ""},
      {"POST a job", "POST", done, "{}", 405, ""},
      {"GET cancel", "GET", done + "/cancel", "", 405, ""},
      {"DELETE result", "DELETE", done + "/result", "", 405, ""},
      {"PATCH healthz", "PATCH", "/healthz", "{}", 405, ""},
      {"POST robot", "POST", "/v1/robots/rabbit", "{}", 405, ""},
      {"OPTIONS jobs", "OPTIONS", "/v1/jobs", "", 405, ""},
      // query strings
      {"page size 0", "GET", "/v1/jobs?page_size=0", "", 400, "page_size"},
      {"page size huge", "GET", "/v1/jobs?page_size=100000", "", 400, "page_size"},
      {"page size text", "GET", "/v1/jobs?page_size=ten", "", 400, "page_size"},
      {"page size twice", "GET", "/v1/jobs?page_size=1&page_size=2", "", 400, "page_size"},
      {"unknown parameter", "GET", "/v1/jobs?sort=asc", "", 400, "sort"},
      {"parameter on a job", "GET", done + "?verbose=1", "", 400, "verbose"},
      {"half steps huge", "GET", done + "/trajectory?half_steps=100000", "", 400, "half_steps"},
      {"half steps zero", "GET", done + "/trajectory?half_steps=0", "", 400, "half_steps"},
      {"half steps negative", "GET", done + "/trajectory?half_steps=-1", "", 400, "half_steps"},
      {"dt nan", "GET", done + "/trajectory?dt=nan", "", 400, "dt"},
      {"dt inf", "GET", done + "/trajectory?dt=inf", "", 400, "dt"},
      {"dt hex", "GET", done + "/trajectory?dt=0x1p-4", "", 400, "dt"},
      {"dt tiny", "GET", done + "/trajectory?dt=1e-9", "", 400, "dt"},
      {"dt overflow", "GET", done + "/trajectory?dt=1e999", "", 400, "dt"},
      {"too many samples", "GET", done + "/trajectory?half_steps=20&dt=0.001", "", 400, "dt"},
      {"format", "GET", done + "/trajectory?format=xml", "", 400, "format"},
      {"point of a single job", "GET", done + "/trajectory?point=0", "", 400, "point"},
      {"image too wide", "GET", done + "/animation.gif?width=99999", "", 400, "width"},
      {"image too small", "GET", done + "/plots/alpha.png?height=1", "", 400, "height"},
  };
  auto c = server_->client();
  for (const BadCase& t : cases) {
    SCOPED_TRACE(t.name);
    const auto res = send(c, t);
    expect_problem(res, t.status, t.field);
    if (res) {
      EXPECT_FALSE(res->has_header("EXCEPTION_WHAT"));
      if (t.status == 405) {
        EXPECT_FALSE(res->get_header_value("Allow").empty());
      }
    }
  }
  // still serving, and nothing was queued by any of it
  EXPECT_EQ(c.Get("/healthz")->status, 200);
  EXPECT_EQ(parse(c.Get("/v1/jobs"))["jobs"].size(), 1u);
}

TEST_F(BadInput, FramingIsCheckedBeforeTheBodyIsRead) {
  const int port = server_->port();
  // oversize by Content-Length: 413 at once, the connection closed (the body is never read)
  RawReply r = raw_exchange(port,
                            "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                            "Content-Length: 1000000000\r\n\r\n{\"speed\":");
  EXPECT_EQ(r.data.rfind("HTTP/1.1 413", 0), 0u) << r.data;
  EXPECT_NE(r.data.find("application/problem+json"), std::string::npos);
  EXPECT_TRUE(r.closed);

  // an oversize body actually sent
  const std::string big(200000, ' ');
  r = raw_exchange(port, "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: " +
                             std::to_string(big.size()) + "\r\n\r\n" + big);
  EXPECT_EQ(r.data.rfind("HTTP/1.1 413", 0), 0u) << r.data;
  EXPECT_TRUE(r.closed);

  // chunked: 411, closed, and a request hidden in the chunked body is never run
  const std::string smuggled = "GET /v1/robots/rabbit HTTP/1.1\r\nHost: x\r\n\r\n";
  char size[16];
  std::snprintf(size, sizeof size, "%zx", smuggled.size());
  r = raw_exchange(port, "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                         "Transfer-Encoding: chunked\r\n\r\n" + std::string(size) + "\r\n" + smuggled + "\r\n0\r\n\r\n");
  EXPECT_EQ(r.data.rfind("HTTP/1.1 411", 0), 0u) << r.data;
  EXPECT_EQ(r.data.find("HTTP/1.1", 1), std::string::npos) << "one response only: " << r.data;
  EXPECT_TRUE(r.closed);

  // compressed bodies are refused (cpp-httplib would inflate them without a limit)
  r = raw_exchange(port, "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                         "Content-Encoding: gzip\r\nContent-Length: 4\r\n\r\nabcd");
  EXPECT_EQ(r.data.rfind("HTTP/1.1 415", 0), 0u) << r.data;
  EXPECT_TRUE(r.closed);

  // Expect: 100-continue for an oversize body: no "100 Continue", the refusal at once
  r = raw_exchange(port, "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                         "Expect: 100-continue\r\nContent-Length: 99999999\r\n\r\n");
  EXPECT_EQ(r.data.rfind("HTTP/1.1 413", 0), 0u) << r.data;
  EXPECT_TRUE(r.closed);

  // a GET with a body would desynchronize keep-alive: refused and closed
  r = raw_exchange(port, "GET /healthz HTTP/1.1\r\nHost: x\r\nContent-Length: 40\r\n\r\n" + smuggled);
  EXPECT_EQ(r.data.rfind("HTTP/1.1 400", 0), 0u) << r.data;
  EXPECT_EQ(r.data.find("HTTP/1.1", 1), std::string::npos) << r.data;
  EXPECT_TRUE(r.closed);

  // a request line that does not parse: 400, closed
  r = raw_exchange(port, "BOGUS\r\n\r\nGET /healthz HTTP/1.1\r\n\r\n");
  EXPECT_EQ(r.data.rfind("HTTP/1.1 400", 0), 0u) << r.data;
  EXPECT_EQ(r.data.find("HTTP/1.1", 1), std::string::npos) << r.data;
  EXPECT_TRUE(r.closed);

  // a well-formed keep-alive exchange still works: two pipelined requests, two answers
  r = raw_exchange(port, "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\nGET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
  EXPECT_NE(r.data.find("HTTP/1.1 200", 10), std::string::npos) << r.data;
  auto c = server_->client();
  EXPECT_EQ(c.Get("/healthz")->status, 200);
}

namespace {

int connect_loopback(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  return fd;
}

// Reads what each socket has until `done` holds or 5 s pass; `closed[i]` when the server closed it.
void collect(const std::vector<int>& fds, std::vector<std::string>& received, std::vector<bool>& closed,
             const std::function<bool()>& done) {
  const auto until = std::chrono::steady_clock::now() + 5s;
  while (!done() && std::chrono::steady_clock::now() < until) {
    for (std::size_t i = 0; i < fds.size(); ++i) {
      char buf[512];
      const ssize_t n = ::recv(fds[i], buf, sizeof buf, MSG_DONTWAIT);
      if (n > 0) received[i].append(buf, static_cast<std::size_t>(n));
      if (n == 0) closed[i] = true;
    }
    std::this_thread::sleep_for(20ms);
  }
}

}  // namespace

TEST(BadInputLimits, IdleConnectionsMakeRoomAndBusyOnesGet503) {
  ServerProcess server({"--http-threads", "2", "--max-streams", "1", "--max-connections", "4", "--keep-alive-timeout", "30"});
  // six idle connections (no request yet): the two oldest are closed to make room for the last two
  std::vector<int> fds;
  for (int i = 0; i < 6; ++i) {
    fds.push_back(connect_loopback(server.port()));
    std::this_thread::sleep_for(50ms);
  }
  std::vector<std::string> received(fds.size());
  std::vector<bool> closed(fds.size(), false);
  collect(fds, received, closed, [&] { return closed[0] && closed[1]; });
  for (std::size_t i = 0; i < fds.size(); ++i) {
    EXPECT_TRUE(received[i].empty()) << i << ": " << received[i];
    EXPECT_EQ(closed[i], i < 2) << i;
  }
  // the four left are in the middle of a request: none is idle, so a fifth connection gets 503
  for (std::size_t i = 2; i < fds.size(); ++i) ASSERT_EQ(::send(fds[i], "GET /healthz HT", 15, MSG_NOSIGNAL), 15);
  std::this_thread::sleep_for(100ms);
  fds.push_back(connect_loopback(server.port()));
  received.emplace_back();
  closed.push_back(false);
  collect(fds, received, closed, [&] { return received.back().rfind("HTTP/1.1 503", 0) == 0 && closed.back(); });
  EXPECT_EQ(received.back().rfind("HTTP/1.1 503", 0), 0u) << received.back();
  EXPECT_NE(received.back().find("Retry-After: 1"), std::string::npos);
  EXPECT_TRUE(closed.back());
  for (std::size_t i = 2; i + 1 < fds.size(); ++i) EXPECT_FALSE(closed[i]) << i;
  for (int fd : fds) ::close(fd);
  // once the connections are gone, it serves again
  auto c = server.client();
  int status = 0;
  for (int i = 0; i < 100 && status != 200; ++i, std::this_thread::sleep_for(20ms)) {
    auto res = c.Get("/healthz");
    status = res ? res->status : 0;
  }
  EXPECT_EQ(status, 200);
  EXPECT_EQ(server.stop(), 0);
}

TEST(BadInputLimits, ClientSentRemoteAddrIsNeverTrusted) {
  ServerProcess server({"--log-level", "info"});
  const RawReply r = raw_exchange(server.port(),
                                  "GET /healthz HTTP/1.1\r\nHost: x\r\nREMOTE_ADDR: 203.0.113.9\r\n"
                                  "X-Forwarded-For: 203.0.113.9\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(r.data.rfind("HTTP/1.1 200", 0), 0u);
  EXPECT_EQ(server.stop(), 0);
  const std::string log = server.log();
  EXPECT_EQ(log.find("203.0.113.9"), std::string::npos) << log;
  EXPECT_NE(log.find(R"("remote":"127.0.0.1")"), std::string::npos) << log;
  // every line of the log is a JSON object
  std::istringstream lines(log);
  for (std::string line; std::getline(lines, line);) {
    const json doc = json::parse(line, nullptr, false);
    ASSERT_TRUE(doc.is_object()) << line;
    EXPECT_TRUE(doc.contains("ts") && doc.contains("level") && doc.contains("event")) << line;
  }
}

TEST(BadInputLimits, BadCommandLinesExitWithCode2) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"--port", "70000"}, {"--workers", "0"}, {"--shutdown", "later"},
        {"--max-streams", "16", "--http-threads", "16"}, {"--token", "short"}, {"--stream-timeout", "nan"}}) {
    std::string command = std::string(GAITSYNTH_BINARY) + " serve";
    for (const std::string& a : args) command += " " + a;
    command += " 2>/dev/null";
    const int status = std::system(command.c_str());
    EXPECT_TRUE(WIFEXITED(status)) << command;
    EXPECT_EQ(WEXITSTATUS(status), 2) << command;
  }
}

}  // namespace
}  // namespace gaitsynth::server::test
