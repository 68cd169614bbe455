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
#include <list>
#include <map>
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
// Longest time to write one response (an event stream excepted), however steadily the client reads.
constexpr auto kResponseWriteTime = std::chrono::seconds(120);

struct IdleSeat;

thread_local RequestContext t_request;
thread_local int t_socket = -1;
// Probe mode of the connection queue: process_and_close_socket only reports its socket.
thread_local bool t_probe = false;
thread_local int t_probed_socket = -1;
thread_local IdleSeat* t_seat = nullptr;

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
  // `stopping`: reads give up within 100 ms once it holds (a request still trickling in when the
  // server stops is not one to wait for).
  ConnectionStream(int sock, int read_timeout_ms, int write_timeout_ms, std::function<bool()> stopping)
      : sock_(sock), read_timeout_ms_(read_timeout_ms), write_timeout_ms_(write_timeout_ms),
        stopping_(std::move(stopping)) {}

  void start_request(std::size_t budget, Clock::time_point deadline, Clock::time_point write_deadline) {
    consumed_ = 0;
    budget_ = budget;
    deadline_ = deadline;
    write_deadline_ = write_deadline;
  }
  bool has_buffered() const { return pos_ < end_; }

  // read() and write() wait themselves, with the deadlines and the stop check; cpp-httplib's own
  // wait before each piece of a body would block for a whole timeout without them.
  bool is_readable() const override { return true; }
  bool is_writable() const override { return true; }

  ssize_t read(char* ptr, size_t size) override {
    if (t_request.no_body) return 0;  // the end of an empty body (set after the headers were read)
    if (consumed_ >= budget_) return -1;
    size = std::min(size, budget_ - consumed_);
    if (pos_ == end_) {
      const auto waited_from = Clock::now();
      ssize_t n = -1;
      while (true) {
        const auto now = Clock::now();
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline_ - now).count();
        const auto idle = std::chrono::duration_cast<std::chrono::milliseconds>(now - waited_from).count();
        if (left <= 0 || idle >= read_timeout_ms_ || (idle >= 100 && stopping_())) return -1;
        if (!poll_fd(sock_, POLLIN, static_cast<int>(std::min<long long>({left, read_timeout_ms_ - idle, 100})))) continue;
        n = ::recv(sock_, buffer_, sizeof buffer_, MSG_DONTWAIT);
        if (n < 0 && (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK)) continue;
        break;
      }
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
      // a stall may last --read-timeout, but only 1 s once the server stops; and a response (an
      // event stream excepted) has a total time, however steadily the client reads
      const auto stalled_from = Clock::now();
      while (true) {
        const auto now = Clock::now();
        const auto stalled = std::chrono::duration_cast<std::chrono::milliseconds>(now - stalled_from).count();
        long long wait_ms = write_timeout_ms_ - stalled;
        if (!t_request.long_lived)
          wait_ms = std::min<long long>(wait_ms, std::chrono::duration_cast<std::chrono::milliseconds>(write_deadline_ - now).count());
        if (wait_ms <= 0 || (stalled >= 1000 && stopping_())) return -1;
        if (poll_fd(sock_, POLLOUT, static_cast<int>(std::min<long long>(wait_ms, 100)))) break;
      }
      // never a blocking send: of a large piece it would wait for the whole of it (up to the
      // socket's SO_SNDTIMEO), past every deadline above
      const ssize_t n = ::send(sock_, ptr + done, size - done, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n < 0 && (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK)) continue;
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
  std::function<bool()> stopping_;
  char buffer_[4096];
  std::size_t pos_ = 0, end_ = 0;
  std::size_t consumed_ = 0, budget_ = 0;
  Clock::time_point deadline_, write_deadline_;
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

void reject(int sock, const char* code) {
  const std::string body = problem_json(
      503, code,
      std::string(code) == "too_many_client_connections"
          ? "this client address has too many open connections (--max-client-connections); close some and retry"
          : "the server has too many open connections; try again shortly");
  const std::string response = "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/problem+json\r\n"
                               "Retry-After: 1\r\nConnection: close\r\nContent-Length: " +
                               std::to_string(body.size()) + "\r\n\r\n" + body;
  (void)::send(sock, response.data(), response.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  ::shutdown(sock, SHUT_RDWR);
  ::close(sock);
}

// A connection's seat in the pool while it waits for its next request (keep-alive idle): when
// every seat is taken, the longest-idle connection is asked to close to make room.
struct IdleSeat {
  std::atomic<bool> evict{false};
};

// The HTTP threads: one per open connection, started on demand from --http-threads up to
// --max-connections (a blocked thread costs its stack's touched pages only), so that slow
// clients holding threads never leave a fresh connection without one. Beyond --max-connections
// the longest-idle keep-alive connection is closed to make room; when none is idle, or when the
// client address already holds --max-client-connections, the connection is answered 503 on the
// accepting thread and closed.
}  // namespace

class ConnectionPool final : public httplib::TaskQueue {
 public:
  ConnectionPool(const ServerConfig& config, Metrics& metrics)
      : max_connections_(static_cast<std::size_t>(config.max_connections)),
        max_per_client_(static_cast<std::size_t>(config.max_client_connections)),
        metrics_(metrics) {
    for (int i = 0; i < config.http_threads; ++i) threads_.emplace_back([this] { work(); });
  }

  void enqueue(std::function<void()> fn) override {
    // cpp-httplib's task is [=] { process_and_close_socket(sock); }: run once in probe mode it only
    // reports its socket (see GuardedServer::process_and_close_socket), to be run for real later.
    t_probe = true;
    fn();
    t_probe = false;
    const int sock = t_probed_socket;
    std::string client = peer_address(sock);
    const char* refusal = nullptr;
    {
      std::unique_lock lock(mutex_);
      if (max_per_client_ > 0 && per_client_[client] >= max_per_client_) {
        refusal = "too_many_client_connections";
      } else if (busy_ + tasks_.size() >= max_connections_ + evicting_ && !evict_idle_locked()) {
        refusal = "too_many_connections";
      } else {
        ++per_client_[client];
        tasks_.push_back(Task{std::move(fn), std::move(client)});
        if (idle_threads_ < tasks_.size() && threads_.size() < max_connections_)
          threads_.emplace_back([this] { work(); });
        metrics_.connections_open = static_cast<long>(busy_ + tasks_.size());
      }
      if (refusal && per_client_[client] == 0) per_client_.erase(client);
    }
    if (refusal) {
      metrics_.connections_rejected++;
      reject(sock, refusal);
      return;
    }
    cv_.notify_one();
  }

  void shutdown() override {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    for (std::thread& t : threads_) t.join();  // no thread starts after stop_: enqueue runs on the accepting thread
    threads_.clear();
  }

  // While a connection waits for its next request it may be evicted (IdleSeat::evict).
  void sit_idle(IdleSeat* seat) {
    std::lock_guard lock(mutex_);
    idle_.push_back(seat);
  }
  void stand_up(IdleSeat* seat) {
    std::lock_guard lock(mutex_);
    idle_.remove(seat);
    if (seat->evict) --evicting_;  // its eviction has been paid for: the connection closes now
  }

 private:
  struct Task {
    std::function<void()> fn;
    std::string client;
  };

  void work() {
    while (true) {
      Task task;
      {
        std::unique_lock lock(mutex_);
        ++idle_threads_;
        cv_.wait(lock, [&] { return stop_ || !tasks_.empty(); });
        --idle_threads_;
        if (tasks_.empty()) return;
        task = std::move(tasks_.front());
        tasks_.pop_front();
        ++busy_;
      }
      task.fn();
      std::lock_guard lock(mutex_);
      --busy_;
      if (--per_client_[task.client] == 0) per_client_.erase(task.client);
      metrics_.connections_open = static_cast<long>(busy_ + tasks_.size());
    }
  }

  // Asks the longest-idle connection to close (caller holds mutex_); false when none is idle.
  bool evict_idle_locked() {
    if (idle_.empty()) return false;
    idle_.front()->evict = true;
    idle_.pop_front();
    ++evicting_;
    metrics_.connections_evicted++;
    return true;
  }

  static std::string peer_address(int sock) {
    sockaddr_storage addr{};
    socklen_t len = sizeof addr;
    if (::getpeername(sock, reinterpret_cast<sockaddr*>(&addr), &len) != 0) return "";
    char buf[INET6_ADDRSTRLEN] = {};
    if (addr.ss_family == AF_INET)
      ::inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(&addr)->sin_addr, buf, sizeof buf);
    else if (addr.ss_family == AF_INET6)
      ::inet_ntop(AF_INET6, &reinterpret_cast<const sockaddr_in6*>(&addr)->sin6_addr, buf, sizeof buf);
    return buf;
  }

  const std::size_t max_connections_;
  const std::size_t max_per_client_;  // 0: no limit
  Metrics& metrics_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Task> tasks_;
  std::vector<std::thread> threads_;
  std::list<IdleSeat*> idle_;                   // oldest first
  std::map<std::string, std::size_t> per_client_;  // open + waiting connections per peer address
  std::size_t busy_ = 0, idle_threads_ = 0;
  std::size_t evicting_ = 0;  // evicted connections not yet closed: their seats are promised
  bool stop_ = false;
};

namespace {

}  // namespace

RequestContext& current_request() { return t_request; }
int current_socket() { return t_socket; }

bool peer_closed(int fd) {
  pollfd p{fd, POLLRDHUP, 0};
  return fd >= 0 && ::poll(&p, 1, 0) > 0 && (p.revents & (POLLRDHUP | POLLHUP | POLLERR));
}

int to_ms(double seconds) { return static_cast<int>(std::clamp(seconds * 1000.0, 1.0, 3.6e6)); }

GuardedServer::GuardedServer(const ServerConfig& config, Metrics& metrics) : config_(config), metrics_(metrics) {
  new_task_queue = [this] {
    auto* pool = new ConnectionPool(config_, metrics_);
    pool_ = pool;
    return pool;
  };
}

void GuardedServer::widen_backlog(int backlog) {
  if (svr_sock_ != INVALID_SOCKET) ::listen(svr_sock_, backlog);
}

// Replaces cpp-httplib's keep-alive loop (detail::process_server_socket).
bool GuardedServer::process_and_close_socket(socket_t sock) {
  if (t_probe) {  // the connection queue asks which socket this task serves
    t_probed_socket = sock;
    return true;
  }
  ConnectionStream stream(sock, to_ms(config_.read_timeout_s), to_ms(config_.read_timeout_s), [this] { return stopping(); });
  t_socket = sock;
  IdleSeat seat;
  t_seat = &seat;
  const int keep_alive_ms = to_ms(config_.keep_alive_timeout_s);
  const std::size_t budget = kHeaderBudget + static_cast<std::size_t>(config_.max_body_bytes);
  // the whole request (line, headers, body) within --read-timeout, however steadily it trickles in
  const auto request_time =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(config_.read_timeout_s));
  bool ok = true;
  bool linger = false;
  for (std::size_t count = keep_alive_max_count_; count > 0; --count) {
    if (!stream.has_buffered() && !wait_for_request(sock, keep_alive_ms)) break;
    t_request = RequestContext{Clock::now(), nullptr, false, false};
    stream.start_request(budget, t_request.start + request_time, t_request.start + kResponseWriteTime);
    bool connection_closed = false;
    const bool last = count == 1 || stopping();
    ok = process_request(stream, last, connection_closed, nullptr);
    linger = t_request.close_after;
    // a request that did not parse leaves the stream at an unknown place: stop reading it
    if (!ok || connection_closed || t_request.close_after || !t_request.routed || last) break;
  }
  t_seat = nullptr;
  t_socket = -1;
  close_socket(sock, linger);
  return ok;
}

bool GuardedServer::stopping() const { return svr_sock_ == INVALID_SOCKET; }

// Waits for the next request of a keep-alive connection, giving up when the server stops or the
// pool needs the seat for a new connection.
bool GuardedServer::wait_for_request(int sock, int timeout_ms) const {
  ConnectionPool* pool = pool_;
  IdleSeat* seat = t_seat;
  if (pool && seat) pool->sit_idle(seat);
  bool ready = false;
  for (int waited = 0; waited < timeout_ms && !ready; waited += 50) {
    if (stopping() || (seat && seat->evict)) break;
    ready = poll_fd(sock, POLLIN, std::min(50, timeout_ms - waited));
  }
  if (pool && seat) pool->stand_up(seat);
  return ready && !(seat && seat->evict);
}

}  // namespace gaitsynth::server
