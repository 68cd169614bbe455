#include "server/http_transport.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "server/problem.hpp"


namespace gaitsynth::server {

// The override below relies on cpp-httplib's private connection loop and protected
// process_request of exactly this release; a Debian update must be reviewed, not absorbed.
static_assert(std::string_view(CPPHTTPLIB_VERSION) == "0.11.4",
              "server/http_transport.cpp overrides internals of cpp-httplib 0.11.4: review it against this version");

namespace {

constexpr std::size_t kHeaderBudget = 64 * 1024;  // request line + headers of one request

thread_local RequestContext t_request;
// Set by the connection queue when a connection is over --max-connections.
thread_local bool t_reject_connection = false;
thread_local int t_socket = -1;

bool poll_fd(int fd, short events, int timeout_ms) {
  pollfd p{fd, events, 0};
  while (true) {
    const int rc = ::poll(&p, 1, timeout_ms);
    if (rc < 0 && errno == EINTR) continue;
    return rc > 0;
  }
}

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

// After a response to an unread body, read and drop what the client is still sending for a
// moment, so that closing does not reset the connection before it has read the response.
void close_socket(int sock, bool linger) {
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

void reject(int sock) {
  const std::string body =
      problem_json(503, "too_many_connections", "the server has too many open connections; try again shortly");
  const std::string response = "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/problem+json\r\n"
                               "Retry-After: 1\r\nConnection: close\r\nContent-Length: " +
                               std::to_string(body.size()) + "\r\n\r\n" + body;
  (void)::send(sock, response.data(), response.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  ::shutdown(sock, SHUT_RDWR);
  ::close(sock);
}

}  // namespace

RequestContext& current_request() { return t_request; }
int current_socket() { return t_socket; }

bool peer_closed(int fd) {
  pollfd p{fd, POLLRDHUP, 0};
  return fd >= 0 && ::poll(&p, 1, 0) > 0 && (p.revents & (POLLRDHUP | POLLHUP | POLLERR));
}

int to_ms(double seconds) { return static_cast<int>(std::clamp(seconds * 1000.0, 1.0, 3.6e6)); }

GuardedServer::GuardedServer(const ServerConfig& config, Metrics& metrics) : config_(config), metrics_(metrics) {
  new_task_queue = [this] { return new ConnectionPool(config_.http_threads, config_.max_connections, metrics_); };
}

void GuardedServer::widen_backlog(int backlog) {
  if (svr_sock_ != INVALID_SOCKET) ::listen(svr_sock_, backlog);
}

// Replaces cpp-httplib's keep-alive loop (detail::process_server_socket).
bool GuardedServer::process_and_close_socket(socket_t sock) {
  if (t_reject_connection) {
    reject(sock);
    return true;
  }
  ConnectionStream stream(sock, to_ms(config_.read_timeout_s), to_ms(config_.read_timeout_s));
  t_socket = sock;
  const int keep_alive_ms = to_ms(config_.keep_alive_timeout_s);
  const std::size_t budget = kHeaderBudget + static_cast<std::size_t>(config_.max_body_bytes);
  const auto request_time =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(4 * config_.read_timeout_s));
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

bool GuardedServer::stopping() const { return svr_sock_ == INVALID_SOCKET; }

// Waits for the next request of a keep-alive connection, giving up when the server stops.
bool GuardedServer::wait_for_request(int sock, int timeout_ms) const {
  for (int waited = 0; waited < timeout_ms; waited += 100) {
    if (stopping()) return false;
    if (poll_fd(sock, POLLIN, std::min(100, timeout_ms - waited))) return true;
  }
  return false;
}

}  // namespace gaitsynth::server
