// Server-sent events of one job (GET /v1/jobs/{id}/events): a `progress` event whenever the job
// changes, `end` when it finishes or is deleted, `timeout` after --stream-timeout and `shutdown`
// when the server stops, both asking the client to reconnect; at most --max-streams at a time.
#pragma once

#include <atomic>
#include <string>

#include "server/config.hpp"
#include "server/job_manager.hpp"
#include "server/metrics.hpp"

// forward declarations: httplib.h is included last, in .cpp files only, because it brings
// <resolv.h> whose `_res` macro breaks Eigen headers included after it
namespace httplib {
struct Request;
struct Response;
}  // namespace httplib

namespace gaitsynth::server {

class EventStreams {
 public:
  EventStreams(const ServerConfig& config, JobManager& jobs, Metrics& metrics)
      : config_(config), jobs_(jobs), metrics_(metrics) {}

  // Starts the stream of job `id` (which exists) on `res`. Throws ApiError 429 when too many are open.
  void open(const std::string& id, httplib::Response& res);

  // Open streams end with a `shutdown` event within one wait (0.5 s).
  void begin_shutdown() { stopping_ = true; }
  int open_count() const { return streams_.load(); }

 private:
  const ServerConfig& config_;
  JobManager& jobs_;
  Metrics& metrics_;
  std::atomic<bool> stopping_{false};
  std::atomic<int> streams_{0};
};

}  // namespace gaitsynth::server
