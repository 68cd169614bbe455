#include "server/http_server.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <httplib.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include "engine/io/documents.hpp"
#include "server/http_util.hpp"
#include "server/job_document.hpp"
#include "server/log.hpp"
#include "server/openapi.hpp"
#include "server/problem.hpp"
#include "server/requests.hpp"
#include "server/routes.hpp"

namespace gaitsynth::server {

namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
using httplib::Request;
using httplib::Response;
using HandlerResponse = httplib::Server::HandlerResponse;

constexpr std::size_t kHeaderBudget = 64 * 1024;     // request line + headers of one request
constexpr const char* kArtifactCacheControl = "private, max-age=86400";
constexpr const char* kDocumentCacheControl = "no-cache";

// What the connection loop and the handlers of one request share: they run on the same thread.
struct RequestContext {
  Clock::time_point start;
  const Route* route = nullptr;
  bool routed = false;       // reached the pre-routing check (else the request did not parse)
  bool close_after = false;  // answered without reading the body: the connection must close
};
thread_local RequestContext t_request;
// Set by the connection queue when a connection is over --max-connections.
thread_local bool t_reject_connection = false;
// The socket of the connection this thread serves (for an event stream to notice its client leave).
thread_local int t_socket = -1;

// Whether the peer has closed (or half-closed) the connection; event-stream clients send nothing
// after their request, so this is a client that went away.
bool peer_closed(int fd) {
  pollfd p{fd, POLLRDHUP, 0};
  return fd >= 0 && ::poll(&p, 1, 0) > 0 && (p.revents & (POLLRDHUP | POLLHUP | POLLERR));
}

bool poll_fd(int fd, short events, int timeout_ms) {
  pollfd p{fd, events, 0};
  while (true) {
    const int rc = ::poll(&p, 1, timeout_ms);
    if (rc < 0 && errno == EINTR) continue;
    return rc > 0;
  }
}

int to_ms(double seconds) { return static_cast<int>(std::clamp(seconds * 1000.0, 1.0, 3.6e6)); }

// A socket stream with a read buffer, a byte budget and a deadline per request (slow or endless
// requests are cut off), and writes that never raise SIGPIPE.
class ConnectionStream final : public httplib::Stream {
 public:
  ConnectionStream(int sock, int read_timeout_ms, int write_timeout_ms)
      : sock_(sock), read_timeout_ms_(read_timeout_ms), write_timeout_ms_(write_timeout_ms) {}

  void start_request(std::size_t budget, Clock::time_point deadline) {
    consumed_ = 0;
    budget_ = budget;
    deadline_ = deadline;
  }
  bool has_buffered() const { return pos_ < end_; }

  bool is_readable() const override { return has_buffered() || poll_fd(sock_, POLLIN, read_timeout_ms_); }
  bool is_writable() const override { return poll_fd(sock_, POLLOUT, write_timeout_ms_); }

  ssize_t read(char* ptr, size_t size) override {
    if (consumed_ >= budget_) return -1;
    size = std::min(size, budget_ - consumed_);
    if (pos_ == end_) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline_ - Clock::now()).count();
      if (left <= 0) return -1;
      if (!poll_fd(sock_, POLLIN, static_cast<int>(std::min<long long>(left, read_timeout_ms_)))) return -1;
      ssize_t n;
      do {
        n = ::recv(sock_, buffer_, sizeof buffer_, 0);
      } while (n < 0 && errno == EINTR);
      if (n <= 0) return n;
      pos_ = 0;
      end_ = static_cast<std::size_t>(n);
    }
    const std::size_t n = std::min(size, end_ - pos_);
    std::memcpy(ptr, buffer_ + pos_, n);
    pos_ += n;
    consumed_ += n;
    return static_cast<ssize_t>(n);
  }

  ssize_t write(const char* ptr, size_t size) override {
    std::size_t done = 0;
    while (done < size) {
      if (!poll_fd(sock_, POLLOUT, write_timeout_ms_)) return -1;
      const ssize_t n = ::send(sock_, ptr + done, size - done, MSG_NOSIGNAL);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return -1;
      done += static_cast<std::size_t>(n);
    }
    return static_cast<ssize_t>(size);
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override { address_of(true, ip, port); }
  void get_local_ip_and_port(std::string& ip, int& port) const override { address_of(false, ip, port); }
  socket_t socket() const override { return sock_; }

 private:
  void address_of(bool peer, std::string& ip, int& port) const {
    sockaddr_storage addr{};
    socklen_t len = sizeof addr;
    const int rc = peer ? ::getpeername(sock_, reinterpret_cast<sockaddr*>(&addr), &len)
                        : ::getsockname(sock_, reinterpret_cast<sockaddr*>(&addr), &len);
    if (rc != 0) return;
    char buf[INET6_ADDRSTRLEN] = {};
    if (addr.ss_family == AF_INET) {
      const auto* a = reinterpret_cast<const sockaddr_in*>(&addr);
      ::inet_ntop(AF_INET, &a->sin_addr, buf, sizeof buf);
      port = ntohs(a->sin_port);
    } else if (addr.ss_family == AF_INET6) {
      const auto* a = reinterpret_cast<const sockaddr_in6*>(&addr);
      ::inet_ntop(AF_INET6, &a->sin6_addr, buf, sizeof buf);
      port = ntohs(a->sin6_port);
    }
    ip = buf;
  }

  int sock_;
  int read_timeout_ms_, write_timeout_ms_;
  char buffer_[4096];
  std::size_t pos_ = 0, end_ = 0;
  std::size_t consumed_ = 0, budget_ = 0;
  Clock::time_point deadline_;
};

// The HTTP threads: a fixed pool and a bounded queue of connections. A connection over the
// bound is answered 503 on the accepting thread (t_reject_connection) and closed.
class ConnectionPool final : public httplib::TaskQueue {
 public:
  ConnectionPool(int threads, int max_connections, Metrics& metrics)
      : max_connections_(static_cast<std::size_t>(max_connections)), metrics_(metrics) {
    for (int i = 0; i < threads; ++i) threads_.emplace_back([this] { work(); });
  }

  void enqueue(std::function<void()> fn) override {
    {
      std::unique_lock lock(mutex_);
      if (busy_ + tasks_.size() >= max_connections_) {
        lock.unlock();
        metrics_.connections_rejected++;
        t_reject_connection = true;
        fn();
        t_reject_connection = false;
        return;
      }
      tasks_.push_back(std::move(fn));
      metrics_.connections_open = static_cast<long>(busy_ + tasks_.size());
    }
    cv_.notify_one();
  }

  void shutdown() override {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    for (std::thread& t : threads_) t.join();
    threads_.clear();
  }

 private:
  void work() {
    while (true) {
      std::function<void()> fn;
      {
        std::unique_lock lock(mutex_);
        cv_.wait(lock, [&] { return stop_ || !tasks_.empty(); });
        if (tasks_.empty()) return;
        fn = std::move(tasks_.front());
        tasks_.pop_front();
        ++busy_;
      }
      fn();
      std::lock_guard lock(mutex_);
      --busy_;
      metrics_.connections_open = static_cast<long>(busy_ + tasks_.size());
    }
  }

  const std::size_t max_connections_;
  Metrics& metrics_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> tasks_;
  std::vector<std::thread> threads_;
  std::size_t busy_ = 0;
  bool stop_ = false;
};

std::string lowercase(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The request path as it may appear in a log line or a problem document.
std::string printable_path(const std::string& path) {
  std::string out;
  for (std::size_t i = 0; i < path.size() && i < 200; ++i) {
    const unsigned char c = static_cast<unsigned char>(path[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (path.size() > 200) out += "...";
  return out;
}

void send_problem(const Request& req, Response& res, const ApiError& e) {
  res.status = e.status();
  for (const auto& [k, v] : e.headers) res.set_header(k, v);
  if (e.retry_after_s > 0) res.set_header("Retry-After", std::to_string(e.retry_after_s));
  res.set_content(problem_json(e.status(), e.code(), e.what(), e.field(), printable_path(req.path)), kProblemContentType);
}

void send_json(Response& res, int status, const json& doc) {
  res.status = status;
  res.set_content(doc.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

// A stored or cached body with its strong ETag; 304 when If-None-Match matches. Streamed from the
// shared buffer (no copy), and therefore never re-encoded by cpp-httplib: the ETag is exact.
void send_body(const Request& req, Response& res, std::shared_ptr<const CachedBody> body, const char* cache_control) {
  res.set_header("ETag", body->etag);
  res.set_header("Cache-Control", cache_control);
  if (req.has_header("If-None-Match") && if_none_match(req.get_header_value("If-None-Match"), body->etag)) {
    res.status = 304;
    return;
  }
  res.status = 200;
  const std::size_t size = body->body.size();
  const std::string type = body->content_type;
  res.set_content_provider(size, type, [body = std::move(body)](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
    return sink.write(body->body.data() + offset, length);
  });
}

std::shared_ptr<const CachedBody> json_body(const json& doc) {
  CachedBody b;
  b.body = doc.dump(-1, ' ', false, json::error_handler_t::replace);
  b.etag = strong_etag(b.body);
  b.content_type = "application/json";
  return std::make_shared<const CachedBody>(std::move(b));
}

std::string require_id(const Request& req) {
  const std::string id = req.matches[1].str();
  if (!is_valid_job_id(id)) throw not_found("there is no job " + quoted_excerpt(id) + " (job ids are 32 hexadecimal digits)");
  return id;
}

const char* static_content_type(const std::string& path) {
  const auto dot = path.rfind('.');
  const std::string ext = dot == std::string::npos ? "" : lowercase(path.substr(dot + 1));
  if (ext == "html" || ext == "htm") return "text/html; charset=utf-8";
  if (ext == "js" || ext == "mjs") return "text/javascript; charset=utf-8";
  if (ext == "css") return "text/css; charset=utf-8";
  if (ext == "json" || ext == "map") return "application/json";
  if (ext == "webmanifest") return "application/manifest+json";
  if (ext == "svg") return "image/svg+xml";
  if (ext == "png") return "image/png";
  if (ext == "jpg" || ext == "jpeg") return "image/jpeg";
  if (ext == "gif") return "image/gif";
  if (ext == "ico") return "image/x-icon";
  if (ext == "woff2") return "font/woff2";
  if (ext == "wasm") return "application/wasm";
  if (ext == "txt") return "text/plain; charset=utf-8";
  return "application/octet-stream";
}

constexpr const char* kPlaceholderIndex = R"(<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>gaitsynth</title></head>
<body><h1>gaitsynth</h1>
<p>The web front-end is not installed (no web/index.html). The HTTP API is running:
<a href="/openapi.json">/openapi.json</a> describes it, <a href="/healthz">/healthz</a> reports its health.</p>
</body></html>
)";

}  // namespace

// --- the server with our connection loop ----------------------------------------------------

class HttpServer::Guarded final : public httplib::Server {
 public:
  Guarded(const ServerConfig& config, Metrics& metrics) : config_(config), metrics_(metrics) {}

  // cpp-httplib 0.11.4 listens with a backlog of 5 (compiled into the library): bursts of new
  // connections would wait for SYN retries. Linux lets listen() be called again to raise it.
  void widen_backlog(int backlog) {
    if (svr_sock_ != INVALID_SOCKET) ::listen(svr_sock_, backlog);
  }

 private:
  // Replaces cpp-httplib's keep-alive loop (detail::process_server_socket).
  bool process_and_close_socket(socket_t sock) override {
    if (t_reject_connection) {
      reject(sock);
      return true;
    }
    ConnectionStream stream(sock, to_ms(config_.read_timeout_s), to_ms(config_.read_timeout_s));
    t_socket = sock;
    const int keep_alive_ms = to_ms(config_.keep_alive_timeout_s);
    const std::size_t budget = kHeaderBudget + static_cast<std::size_t>(config_.max_body_bytes);
    const auto request_time = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(4 * config_.read_timeout_s));
    bool ok = true;
    bool linger = false;
    for (std::size_t count = keep_alive_max_count_; count > 0; --count) {
      if (!stream.has_buffered() && !wait_for_request(sock, keep_alive_ms)) break;
      t_request = RequestContext{Clock::now(), nullptr, false, false};
      stream.start_request(budget, t_request.start + request_time);
      bool connection_closed = false;
      const bool last = count == 1 || stopping();
      ok = process_request(stream, last, connection_closed, nullptr);
      linger = t_request.close_after;
      // a request that did not parse leaves the stream at an unknown place: stop reading it
      if (!ok || connection_closed || t_request.close_after || !t_request.routed || last) break;
    }
    t_socket = -1;
    close_socket(sock, linger);
    return ok;
  }

  bool stopping() const { return svr_sock_ == INVALID_SOCKET; }

  // Waits for the next request of a keep-alive connection, giving up when the server stops.
  bool wait_for_request(int sock, int timeout_ms) const {
    for (int waited = 0; waited < timeout_ms; waited += 100) {
      if (stopping()) return false;
      if (poll_fd(sock, POLLIN, std::min(100, timeout_ms - waited))) return true;
    }
    return false;
  }

  // After a response to an unread body, read and drop what the client is still sending for a
  // moment, so that closing does not reset the connection before it has read the response.
  static void close_socket(int sock, bool linger) {
    ::shutdown(sock, SHUT_WR);
    if (linger) {
      char sink[16384];
      std::size_t drained = 0;
      const auto until = Clock::now() + std::chrono::milliseconds(200);
      while (drained < (1u << 20) && Clock::now() < until && poll_fd(sock, POLLIN, 50)) {
        const ssize_t n = ::recv(sock, sink, sizeof sink, 0);
        if (n <= 0) break;
        drained += static_cast<std::size_t>(n);
      }
    }
    ::shutdown(sock, SHUT_RDWR);
    ::close(sock);
  }

  static void reject(int sock) {
    const std::string body = problem_json(503, "too_many_connections",
                                          "the server has too many open connections; try again shortly");
    const std::string response = "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/problem+json\r\n"
                                 "Retry-After: 1\r\nConnection: close\r\nContent-Length: " +
                                 std::to_string(body.size()) + "\r\n\r\n" + body;
    (void)::send(sock, response.data(), response.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    ::shutdown(sock, SHUT_RDWR);
    ::close(sock);
  }

  const ServerConfig& config_;
  Metrics& metrics_;
};

// --- handlers -------------------------------------------------------------------------------

struct HttpServer::Impl {
  Impl(const ServerConfig& config, JobManager& jobs, Artifacts& artifacts, Metrics& metrics, Storage& storage,
       ArtifactCache& cache)
      : config(config), jobs(jobs), artifacts(artifacts), metrics(metrics), storage(storage), cache(cache),
        server(config, metrics) {
    openapi = json_body(openapi_document(config));
    robot = json_body(io::robot_to_json(rabbit()));
    setup();
  }

  const ServerConfig& config;
  JobManager& jobs;
  Artifacts& artifacts;
  Metrics& metrics;
  Storage& storage;
  ArtifactCache& cache;
  HttpServer::Guarded server;
  std::shared_ptr<const CachedBody> openapi, robot;
  std::atomic<bool> stopping{false};
  std::atomic<int> streams{0};

  void setup();
  HandlerResponse pre_route(const Request& req, Response& res);
  void check_request(const Request& req) const;
  void handle(const Route& route, const Request& req, Response& res);
  void serve_static(const Request& req, Response& res, bool index);
  void events(const Request& req, Response& res);
  JobRecord require_job(const std::string& id);
  bool authorized(const Request& req) const;
};

void HttpServer::Impl::setup() {
  server.new_task_queue = [this] { return new ConnectionPool(config.http_threads, config.max_connections, metrics); };
  server.set_keep_alive_max_count(100);
  server.set_keep_alive_timeout(static_cast<time_t>(std::ceil(config.keep_alive_timeout_s)));
  server.set_read_timeout(std::chrono::milliseconds(to_ms(config.read_timeout_s)));
  server.set_write_timeout(std::chrono::milliseconds(to_ms(config.read_timeout_s)));
  server.set_payload_max_length(static_cast<std::size_t>(config.max_body_bytes));
  server.set_tcp_nodelay(true);
  server.set_default_headers({{"X-Content-Type-Options", "nosniff"}});

  server.set_pre_routing_handler([this](const Request& req, Response& res) { return pre_route(req, res); });
  server.set_expect_100_continue_handler([this](const Request& req, Response& res) {
    // runs before pre-routing: the same checks, so that no 100 Continue invites a refused body
    t_request.routed = true;
    t_request.route = match_route(req.method, req.path);
    try {
      check_request(req);
      return 100;
    } catch (const ApiError& e) {
      send_problem(req, res, e);
      res.set_header("Content-Length", std::to_string(res.body.size()));  // this path does not add it
      t_request.close_after = true;
      res.set_header("Connection", "close");
      return e.status();
    }
  });
  server.set_exception_handler([](const Request& req, Response& res, std::exception_ptr ep) {
    try {
      std::rethrow_exception(ep);
    } catch (const ApiError& e) {
      send_problem(req, res, e);
    } catch (const std::exception& e) {
      log_event(spdlog::level::err, "internal_error", {{"path", printable_path(req.path)}, {"what", e.what()}});
      send_problem(req, res, ApiError(500, "internal_error", "internal server error"));
    } catch (...) {
      log_event(spdlog::level::err, "internal_error", {{"path", printable_path(req.path)}});
      send_problem(req, res, ApiError(500, "internal_error", "internal server error"));
    }
  });
  // Errors cpp-httplib answers by itself (unparsable request line, 404 of no handler, ...).
  server.set_error_handler(httplib::Server::HandlerWithResponse([](const Request& req, Response& res) {
    if (!res.body.empty() || res.content_provider_) return HandlerResponse::Unhandled;
    std::string detail;
    switch (res.status) {
      case 400: detail = "the request could not be parsed"; break;
      case 404: detail = "there is nothing at " + printable_path(req.path); break;
      case 413: detail = "the request body is larger than the server accepts"; break;
      case 414: detail = "the request URI is too long"; break;
      default: detail = status_reason(res.status);
    }
    res.set_content(problem_json(res.status, "http_error", detail, "", printable_path(req.path)), kProblemContentType);
    return HandlerResponse::Handled;
  }));
  server.set_logger([this](const Request& req, const Response& res) {
    const double seconds = std::chrono::duration<double>(Clock::now() - t_request.start).count();
    const std::string route = t_request.route ? t_request.route->path
                              : (req.method == "GET" || req.method == "HEAD") ? "static"
                                                                                : "other";
    metrics.http_request(route, req.method, res.status, seconds);
    if (!spdlog::should_log(spdlog::level::info)) return;
    log_event(spdlog::level::info, "http_request",
              {{"method", req.method},
               {"path", printable_path(req.path)},
               {"route", route},
               {"status", res.status},
               {"ms", std::round(seconds * 1e5) / 100},
               {"bytes", res.body.empty() ? res.content_length_ : res.body.size()},
               {"remote", req.remote_addr}});  // the socket's peer; a REMOTE_ADDR header is ignored
  });

  for (const Route& route : routes()) {
    const Route* r = &route;
    const auto handler = [this, r](const Request& req, Response& res) {
      try {
        handle(*r, req, res);
      } catch (const ApiError& e) {
        send_problem(req, res, e);
      }
    };
    const std::string method = route.method;
    if (method == "GET") server.Get(route.pattern, handler);
    else if (method == "POST") server.Post(route.pattern, handler);
    else if (method == "DELETE") server.Delete(route.pattern, handler);
  }
  // Everything else under GET is the front-end's files.
  server.Get(R"(/.*)", [this](const Request& req, Response& res) {
    try {
      serve_static(req, res, false);
    } catch (const ApiError& e) {
      send_problem(req, res, e);
    }
  });
}

// Framing checks that must happen before cpp-httplib reads a body.
void HttpServer::Impl::check_request(const Request& req) const {
  if (req.has_header("Transfer-Encoding"))
    throw ApiError(411, "chunked_body",
                   "request bodies with Transfer-Encoding (chunked) are not accepted; send the body with Content-Length");
  if (req.has_header("Content-Encoding") && lowercase(req.get_header_value("Content-Encoding")) != "identity")
    throw ApiError(415, "compressed_body",
                   "compressed request bodies (Content-Encoding: " + quoted_excerpt(req.get_header_value("Content-Encoding")) +
                       ") are not accepted");
  std::size_t length = 0;
  if (req.has_header("Content-Length")) {
    if (req.get_header_value_count("Content-Length") > 1)
      throw ApiError(400, "bad_content_length", "Content-Length is given more than once");
    const std::string text = req.get_header_value("Content-Length");
    if (text.empty() || text.size() > 18 || !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; }))
      throw ApiError(400, "bad_content_length", "Content-Length must be a decimal number, got " + quoted_excerpt(text));
    length = std::stoull(text);
    if (length > static_cast<std::size_t>(config.max_body_bytes))
      throw ApiError(413, "body_too_large",
                     "the request body of " + text + " bytes exceeds the limit of " + std::to_string(config.max_body_bytes) +
                         " bytes (--max-body)");
  }
  if (length > 0 && (req.method == "GET" || req.method == "HEAD"))
    throw ApiError(400, "unexpected_body", req.method + " requests take no body");
  const Route* route = t_request.route;
  if (route && *route->request_schema && length > 0) {
    const std::string type = lowercase(req.get_header_value("Content-Type"));
    if (type.rfind("application/json", 0) != 0)
      throw ApiError(415, "unsupported_media_type",
                     "the body must be application/json, got " + quoted_excerpt(req.get_header_value("Content-Type")));
  }
}

bool HttpServer::Impl::authorized(const Request& req) const {
  const std::string header = req.get_header_value("Authorization");
  static const std::string prefix = "Bearer ";
  if (header.size() != prefix.size() + config.token.size() || header.compare(0, prefix.size(), prefix) != 0) return false;
  unsigned char diff = 0;  // constant time in the token's length
  for (std::size_t i = 0; i < config.token.size(); ++i)
    diff |= static_cast<unsigned char>(header[prefix.size() + i] ^ config.token[i]);
  return diff == 0;
}

HandlerResponse HttpServer::Impl::pre_route(const Request& req, Response& res) {
  t_request.routed = true;
  t_request.route = match_route(req.method, req.path);
  try {
    if (!t_request.route) {
      const std::string allowed = allowed_methods(req.path);
      if (!allowed.empty()) {
        ApiError e(405, "method_not_allowed", req.method + " is not allowed on " + printable_path(req.path) + "; allowed: " + allowed);
        e.headers.emplace_back("Allow", allowed);
        throw e;
      }
      if (req.method != "GET" && req.method != "HEAD") throw not_found("there is no route " + req.method + " " + printable_path(req.path));
    }
    check_request(req);
    const Route* route = t_request.route;
    if (route && route->needs_token && !config.token.empty() && !authorized(req)) {
      ApiError e(401, "unauthorized", "this server requires `Authorization: Bearer <token>`");
      e.headers.emplace_back("WWW-Authenticate", "Bearer realm=\"gaitsynth\"");
      throw e;
    }
    if (route && route->query.empty() && route->id != RouteId::kIndex && !req.params.empty()) {
      const std::string name = req.params.begin()->first;
      throw ApiError(400, "unknown_parameter", quoted_excerpt(name) + ": unknown query parameter", name);
    }
  } catch (const ApiError& e) {
    send_problem(req, res, e);
    const std::string length = req.get_header_value("Content-Length");
    if (req.has_header("Transfer-Encoding") || (!length.empty() && length != "0")) {
      t_request.close_after = true;  // the body was not read
      res.set_header("Connection", "close");
    }
    return HandlerResponse::Handled;
  }
  return HandlerResponse::Unhandled;
}

JobRecord HttpServer::Impl::require_job(const std::string& id) {
  auto job = jobs.get(id);
  if (!job) throw not_found("there is no job " + id);
  return std::move(*job);
}

void HttpServer::Impl::handle(const Route& route, const Request& req, Response& res) {
  const RequestLimits& limits = config.limits;
  switch (route.id) {
    case RouteId::kIndex: return serve_static(req, res, true);
    case RouteId::kHealth: {
      const bool down = stopping || jobs.stopping();
      send_json(res, down ? 503 : 200,
                {{"status", down ? "stopping" : "ok"},
                 {"schema_version", storage.schema_version()},
                 {"workers", config.workers},
                 {"busy_workers", jobs.busy_workers()},
                 {"queue_length", jobs.queue_length()},
                 {"queue_capacity", config.queue_length},
                 {"images", Artifacts::images_available()}});
      return;
    }
    case RouteId::kOpenApi: return send_body(req, res, openapi, kDocumentCacheControl);
    case RouteId::kMetrics:
      res.set_content(metrics.exposition(), "text/plain; version=0.0.4; charset=utf-8");
      return;
    case RouteId::kRobot: return send_body(req, res, robot, kDocumentCacheControl);
    case RouteId::kCreateJob:
    case RouteId::kCreateSweep: {
      const JobKind kind = route.id == RouteId::kCreateSweep ? JobKind::kSweep : JobKind::kOptimize;
      const JobRequest request = parse_job_request(req.body, kind, limits);
      const JobRecord job = jobs.submit(request);
      res.set_header("Location", "/v1/jobs/" + job.id);
      send_json(res, 202, job_document(job, Artifacts::images_available()));
      return;
    }
    case RouteId::kListJobs: {
      const ListQuery query = parse_list_query(req.params, limits);
      const JobPage page = jobs.list(query);
      json list = json::array();
      for (const JobRecord& j : page.jobs) list.push_back(job_document(j, Artifacts::images_available()));
      json doc = {{"jobs", std::move(list)}};
      if (page.more && !page.jobs.empty()) doc["next_page_token"] = encode_page_token(page.jobs.back().seq);
      send_json(res, 200, doc);
      return;
    }
    case RouteId::kGetJob: {
      const std::string id = require_id(req);
      const std::string key = id + "/job";
      if (auto hit = cache.get(key)) return send_body(req, res, hit, kDocumentCacheControl);
      const std::uint64_t deletions = jobs.deletions();
      const JobRecord job = require_job(id);
      auto body = json_body(job_document(job, Artifacts::images_available()));
      if (is_finished(job.status)) {  // immutable from now on, until deleted
        cache.put(key, body);
        if (jobs.deletions() != deletions) cache.erase_prefix(id + "/");
      }
      return send_body(req, res, body, kDocumentCacheControl);
    }
    case RouteId::kDeleteJob:
      jobs.remove(require_id(req));
      res.status = 204;
      return;
    case RouteId::kCancelJob: {
      const JobRecord job = jobs.cancel(require_id(req));
      send_json(res, job.status == JobStatus::kCancelled ? 200 : 202, job_document(job, Artifacts::images_available()));
      return;
    }
    case RouteId::kEvents: return events(req, res);
    default: break;
  }

  // artefacts of a finished job
  const std::string id = require_id(req);
  const std::uint64_t deletions = jobs.deletions();
  std::shared_ptr<const CachedBody> body;
  switch (route.id) {
    case RouteId::kResult: body = artifacts.result(require_job(id)); break;
    case RouteId::kTrajectory: {
      const TrajectoryQuery query = parse_trajectory_query(req.params, limits);
      body = artifacts.trajectory(require_job(id), query);
      break;
    }
    case RouteId::kAnimation: {
      const ImageQuery query = parse_image_query(req.params, ImageKind::kAnimation, limits);
      body = artifacts.animation(require_job(id), query);
      break;
    }
    case RouteId::kFrame: {
      const auto k = parse_frame_index(req.matches[2].str());
      if (!k) throw not_found("frame " + quoted_excerpt(req.matches[2].str()) + " does not exist (frames are numbered from 0)");
      const ImageQuery query = parse_image_query(req.params, ImageKind::kFrame, limits);
      body = artifacts.frame(require_job(id), *k, query);
      break;
    }
    case RouteId::kPlot: {
      const ImageQuery query = parse_image_query(req.params, ImageKind::kPlot, limits);
      body = artifacts.plot(require_job(id), req.matches[2].str(), query);
      break;
    }
    default: throw ApiError(500, "internal_error", "unhandled route");
  }
  if (jobs.deletions() != deletions) cache.erase_prefix(id + "/");  // deleted meanwhile: cache nothing of it
  send_body(req, res, body, kArtifactCacheControl);
}

void HttpServer::Impl::serve_static(const Request& req, Response& res, bool index) {
  const std::string& path = req.path;
  std::string rel = path.size() > 1 ? path.substr(1) : "";
  if (rel.empty() || rel.back() == '/') rel += "index.html";
  // No way out of the web directory: plain segments only, no dot files, no "..".
  bool safe = path.size() < 1024 && !rel.empty();
  std::size_t start = 0;
  while (safe && start < rel.size()) {
    const std::size_t slash = std::min(rel.find('/', start), rel.size());
    const std::string seg = rel.substr(start, slash - start);
    safe = !seg.empty() && seg[0] != '.' &&
           std::all_of(seg.begin(), seg.end(), [](char c) {
             return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_' || c == '~';
           });
    start = slash + 1;
  }
  const std::filesystem::path root = config.web_dir;
  std::filesystem::path file = root / rel;
  std::error_code ec;
  if (safe && std::filesystem::is_directory(file, ec)) file /= "index.html";
  if (!safe || config.web_dir.empty() || !std::filesystem::is_regular_file(file, ec)) {
    if (index) {  // no front-end installed: say what runs here
      res.set_header("Cache-Control", "no-cache");
      res.set_content(kPlaceholderIndex, "text/html; charset=utf-8");
      return;
    }
    throw not_found("there is nothing at " + printable_path(path));
  }
  const auto size = std::filesystem::file_size(file, ec);
  if (ec || size > (32u << 20)) throw not_found("there is nothing at " + printable_path(path));
  std::ifstream in(file, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CachedBody b;
  b.etag = strong_etag(bytes);
  b.body = std::move(bytes);
  b.content_type = static_content_type(file.string());
  send_body(req, res, std::make_shared<const CachedBody>(std::move(b)), "no-cache");
}

void HttpServer::Impl::events(const Request& req, Response& res) {
  const std::string id = require_id(req);
  if (!jobs.get(id)) throw not_found("there is no job " + id);
  if (streams.fetch_add(1) >= config.max_streams) {
    streams--;
    metrics.streams_rejected++;
    ApiError e(429, "too_many_streams",
               "too many event streams are open (" + std::to_string(config.max_streams) + "); poll GET /v1/jobs/" + id +
                   " or retry later");
    e.retry_after_s = 5;
    throw e;
  }
  metrics.streams_open = streams.load();
  struct Stream {
    std::string id;
    std::uint64_t seen = 0;
    long event = 0;
    Clock::time_point deadline, last_write;
    bool started = false;
  };
  auto st = std::make_shared<Stream>();
  st->id = id;
  st->deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(config.stream_timeout_s));
  st->last_write = Clock::now();
  res.set_header("Cache-Control", "no-store");
  res.set_header("X-Accel-Buffering", "no");
  res.set_chunked_content_provider(
      "text/event-stream",
      [this, st](std::size_t, httplib::DataSink& sink) {
        const auto write = [&](const std::string& text) {
          st->last_write = Clock::now();
          return sink.write(text.data(), text.size());
        };
        if (!st->started) {
          st->started = true;
          if (!write("retry: 2000\n\n")) return false;
        }
        if (peer_closed(t_socket)) return false;  // the client left: end the stream, free the thread
        const auto now = Clock::now();
        if (stopping) {
          const bool ok = write("event: shutdown\ndata: {\"reconnect\":true}\n\n");
          sink.done();
          return ok;
        }
        if (now >= st->deadline) {
          const bool ok = write("event: timeout\ndata: {\"reconnect\":true}\n\n");
          sink.done();
          return ok;
        }
        const auto wait = std::min<Clock::duration>(std::chrono::milliseconds(500), st->deadline - now);
        const JobSnapshot snap = jobs.wait_for_change(st->id, st->seen, std::chrono::duration_cast<std::chrono::milliseconds>(wait));
        if (!snap.job) {
          const bool ok = write("event: end\ndata: {\"id\":\"" + st->id + "\",\"deleted\":true}\n\n");
          sink.done();
          return ok;
        }
        if (snap.version != st->seen) {
          st->seen = snap.version;
          const bool end = is_finished(snap.job->status);
          const std::string data =
              job_document(*snap.job, Artifacts::images_available()).dump(-1, ' ', false, json::error_handler_t::replace);
          if (!write("id: " + std::to_string(++st->event) + "\nevent: " + (end ? "end" : "progress") + "\ndata: " + data + "\n\n"))
            return false;
          if (end) sink.done();
          return true;
        }
        if (Clock::now() - st->last_write >= std::chrono::seconds(15)) return write(": keep-alive\n\n");
        return true;
      },
      [this](bool) {
        streams--;
        metrics.streams_open = streams.load();
      });
}

// --- HttpServer -------------------------------------------------------------------------------

HttpServer::HttpServer(const ServerConfig& config, JobManager& jobs, Artifacts& artifacts, Metrics& metrics,
                       Storage& storage, ArtifactCache& cache)
    : impl_(std::make_unique<Impl>(config, jobs, artifacts, metrics, storage, cache)) {}

HttpServer::~HttpServer() = default;

int HttpServer::bind() {
  const ServerConfig& c = impl_->config;
  int port = c.port;
  if (port == 0) {
    port = impl_->server.bind_to_any_port(c.host);
    if (port <= 0) throw std::runtime_error("cannot listen on " + c.host + ": no free port");
  } else if (!impl_->server.bind_to_port(c.host, c.port)) {
    throw std::runtime_error("cannot listen on " + c.host + ":" + std::to_string(c.port) + ": " + std::strerror(errno));
  }
  impl_->server.widen_backlog(std::max(128, c.max_connections));
  return port;
}

bool HttpServer::listen() { return impl_->server.listen_after_bind(); }

void HttpServer::stop() {
  impl_->stopping = true;
  // event streams notice within one wait (0.5 s) and end with a `shutdown` event
  for (int i = 0; i < 40 && impl_->streams.load() > 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  impl_->server.stop();
}

}  // namespace gaitsynth::server
