// The HTTP edge of the service, on cpp-httplib 0.11.4 (Debian's), hardened against what that
// version leaves open:
// - our own connection loop (GuardedServer in http_transport.hpp overrides process_and_close_socket) so that a
//   response to a rejected, unread body really closes the connection (0.11.4 keeps it alive and
//   would parse the body as the next request), with a byte budget and a deadline per request;
// - a bounded connection queue: beyond --max-connections a connection gets 503 at once;
// - a pre-routing check of every request: 405 with Allow for a wrong method, 411 for chunked
//   bodies, 415 for compressed ones (0.11.4 would inflate them without limit), 413 for bodies
//   over --max-body, all before a byte of the body is read; then the bearer token;
// - an exception handler (0.11.4 otherwise puts the exception text in an EXCEPTION_WHAT header)
//   and an error handler, so that every error is application/problem+json;
// - the peer address from the socket only (Request::remote_addr), never a client-sent
//   REMOTE_ADDR header.
#pragma once

#include <atomic>
#include <memory>
#include <string>

#include "server/artifacts.hpp"
#include "server/config.hpp"
#include "server/job_manager.hpp"
#include "server/metrics.hpp"
#include "server/storage.hpp"

namespace gaitsynth::server {

class HttpServer {
 public:
  HttpServer(const ServerConfig& config, JobManager& jobs, Artifacts& artifacts, Metrics& metrics, Storage& storage,
             ArtifactCache& cache);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds config.host:config.port and returns the bound port. Throws std::runtime_error.
  int bind();
  // Accepts connections until stop(); false when listening failed.
  bool listen();
  // Stops accepting, ends event streams, and returns once in-flight requests are answered.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gaitsynth::server
