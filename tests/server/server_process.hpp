// The real `gaitsynth serve` for the server tests: started on a free loopback port (--port 0 and
// --port-file) with a temporary data directory, talked to with cpp-httplib's client, stopped with
// SIGTERM (checking the exit code) or killed with SIGKILL.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <httplib.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace gaitsynth::server::test {

using json = nlohmann::json;
using namespace std::chrono_literals;

// A temporary directory removed with everything in it.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "gaitsynth-server-XXXXXX").string();
    if (!mkdtemp(pattern.data())) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// A quick request: a defined gait in about 0.1 s (the solver stops at its time limit).
inline json quick_job(double speed = 0.3) { return {{"speed", speed}, {"solver", {{"time_limit_s", 0.15}}}}; }
// A full optimization of about a second.
inline json normal_job(double speed = 0.3) { return {{"speed", speed}, {"solver", {{"time_limit_s", 10}}}}; }
// A job that runs for half a minute or more unless stopped: 25 starting points on a fine grid (the
// test servers allow --max-multistart 64).
inline json long_job(double speed = 0.3) {
  return {{"speed", speed},
          {"solver", {{"time_limit_s", 120}, {"multistart", 24}, {"ss_intervals", 96}, {"ds_intervals", 32}}}};
}

class ServerProcess {
 public:
  // `data_dir` empty: a fresh temporary one (kept for a restart with the same directory).
  explicit ServerProcess(std::vector<std::string> extra_args = {}, std::filesystem::path data_dir = {})
      : extra_args_(std::move(extra_args)) {
    data_dir_ = data_dir.empty() ? dir_.path() / "data" : data_dir;
    start();
  }

  ~ServerProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
  }

  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  const std::filesystem::path& data_dir() const { return data_dir_; }

  httplib::Client client(std::chrono::seconds timeout = 30s) const {
    httplib::Client c("127.0.0.1", port_);
    c.set_connection_timeout(5, 0);
    c.set_read_timeout(timeout);
    c.set_write_timeout(timeout);
    return c;
  }

  // Sends `signal` and waits for the exit; returns the exit code (128 + signal when killed by one).
  int stop(int signal = SIGTERM, std::chrono::seconds timeout = 60s) {
    if (pid_ <= 0) return -1;
    ::kill(pid_, signal);
    const auto until = std::chrono::steady_clock::now() + timeout;
    int status = 0;
    while (std::chrono::steady_clock::now() < until) {
      const pid_t r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(20ms);
    }
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return -2;  // did not stop in time
  }

  void kill9() { stop(SIGKILL); }

  // Starts again on the same data directory (after stop() or kill9()).
  void restart() {
    if (pid_ > 0) throw std::logic_error("still running");
    start();
  }

  std::string log() const {
    std::ifstream in(dir_.path() / "server.log");
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

 private:
  void start() {
    const std::filesystem::path port_file = dir_.path() / "port";
    std::filesystem::remove(port_file);
    std::vector<std::string> args = {GAITSYNTH_BINARY, "serve", "--host", "127.0.0.1", "--port", "0",
                                     "--port-file", port_file.string(), "--data", data_dir_.string(),
                                     "--log-level", "warn", "--shutdown", "cancel", "--max-multistart", "64"};
    args.insert(args.end(), extra_args_.begin(), extra_args_.end());
    // another build of the server (e.g. an older one, for before/after figures of tests/server/test_abuse.cpp)
    if (const char* other = std::getenv("GAITSYNTH_TEST_SERVER_BINARY"); other && *other) args[0] = other;
    const std::string log_path = (dir_.path() / "server.log").string();
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      const int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        ::dup2(fd, 2);
        ::close(fd);
      }
      std::vector<char*> argv;
      for (std::string& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    const auto until = std::chrono::steady_clock::now() + 20s;
    while (std::chrono::steady_clock::now() < until) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        throw std::runtime_error("gaitsynth serve exited at start-up: " + log());
      }
      std::ifstream in(port_file);
      if (in >> port_) {
        httplib::Client c("127.0.0.1", port_);
        c.set_connection_timeout(1, 0);
        if (auto res = c.Get("/healthz"); res && res->status == 200) return;
      }
      std::this_thread::sleep_for(20ms);
    }
    throw std::runtime_error("gaitsynth serve did not come up: " + log());
  }

  TempDir dir_;
  std::filesystem::path data_dir_;
  std::vector<std::string> extra_args_;
  pid_t pid_ = -1;
  int port_ = 0;
};

// --- small client helpers -------------------------------------------------------------------------

inline json parse(const httplib::Result& res) {
  if (!res) throw std::runtime_error("no response: " + httplib::to_string(res.error()));
  return json::parse(res->body);
}

inline httplib::Result post_json(httplib::Client& c, const std::string& path, const json& body) {
  return c.Post(path.c_str(), body.dump(), "application/json");
}

// Submits and returns the job document (expects 202).
inline json submit(httplib::Client& c, const json& body, const std::string& path = "/v1/jobs") {
  auto res = post_json(c, path, body);
  if (!res) throw std::runtime_error("no response to POST " + path);
  if (res->status != 202) throw std::runtime_error("POST " + path + " answered " + std::to_string(res->status) + ": " + res->body);
  return json::parse(res->body);
}

inline json get_job(httplib::Client& c, const std::string& id) { return parse(c.Get(("/v1/jobs/" + id).c_str())); }

// Polls until the job's status is one of `statuses`; returns its document (throws on timeout).
inline json wait_for(httplib::Client& c, const std::string& id, const std::set<std::string>& statuses,
                     std::chrono::milliseconds timeout = 60s,
                     const std::function<void(const json&)>& each = {}) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  json doc;
  while (std::chrono::steady_clock::now() < until) {
    doc = get_job(c, id);
    if (each) each(doc);
    if (statuses.count(doc.value("status", ""))) return doc;
    std::this_thread::sleep_for(25ms);
  }
  throw std::runtime_error("job " + id + " did not reach the expected status; last: " + doc.dump());
}

inline void expect_problem(const httplib::Result& res, int status, const std::string& field = "") {
  ASSERT_TRUE(res) << "no response";
  EXPECT_EQ(res->status, status) << res->body;
  EXPECT_EQ(res->get_header_value("Content-Type"), "application/problem+json") << res->body;
  const json doc = json::parse(res->body, nullptr, false);
  ASSERT_TRUE(doc.is_object()) << res->body;
  EXPECT_TRUE(doc["status"].is_number() && doc["status"] == status) << res->body;
  EXPECT_FALSE(doc.value("detail", "").empty());
  EXPECT_FALSE(doc.value("title", "").empty());
  if (!field.empty()) {
    EXPECT_EQ(doc.value("field", ""), field) << res->body;
  }
}

// A raw exchange on a fresh TCP connection: sends `request`, returns everything received until the
// server closes the connection or `wait` passes without data (and whether it closed).
struct RawReply {
  std::string data;
  bool closed = false;
};
RawReply raw_exchange(int port, const std::string& request, std::chrono::milliseconds wait = 1500ms);

}  // namespace gaitsynth::server::test
