// The transport under the HTTP handlers: our own connection loop on cpp-httplib 0.11.4, the
// connection stream it reads and writes through, and the pool of HTTP threads.
//
// GuardedServer overrides cpp-httplib's private virtual `process_and_close_socket` and calls its
// protected `process_request`. Nothing else in the library lets us (a) close a connection after a
// response to an unread body (0.11.4 keeps it alive and would parse the body as the next request),
// (b) give each request a byte budget and a deadline, and (c) write without SIGPIPE. Because this
// leans on the library's internals, it is isolated here and pinned to the version it was written
// for (http_transport.cpp refuses to compile against another one).
#pragma once

#include <chrono>

#include "server/config.hpp"
#include "server/metrics.hpp"

// last, after every header that may include Eigen: httplib.h brings <resolv.h>, whose `_res`
// macro breaks Eigen headers that come after it
#include <httplib.h>

namespace gaitsynth::server {

struct Route;
using Clock = std::chrono::steady_clock;

// What the connection loop and the handlers of one request share: they run on the same thread.
struct RequestContext {
  Clock::time_point start;
  const Route* route = nullptr;
  bool routed = false;       // reached the pre-routing check (else the request did not parse)
  bool close_after = false;  // answered without reading the body: the connection must close
};

// The request served by the calling HTTP thread.
RequestContext& current_request();
// The socket of the connection the calling HTTP thread serves; -1 outside a connection.
int current_socket();

// Whether the peer has closed (or half-closed) the connection; event-stream clients send nothing
// after their request, so this is a client that went away.
bool peer_closed(int fd);

// Seconds to poll milliseconds, clamped to [1 ms, 1 h].
int to_ms(double seconds);

class GuardedServer final : public httplib::Server {
 public:
  // Installs the connection pool (config.http_threads threads, config.max_connections bound).
  GuardedServer(const ServerConfig& config, Metrics& metrics);

  // cpp-httplib 0.11.4 listens with a backlog of 5 (compiled into the library): bursts of new
  // connections would wait for SYN retries. Linux lets listen() be called again to raise it.
  void widen_backlog(int backlog);

 private:
  bool process_and_close_socket(socket_t sock) override;
  bool stopping() const;
  bool wait_for_request(int sock, int timeout_ms) const;

  const ServerConfig& config_;
  Metrics& metrics_;
};

}  // namespace gaitsynth::server
