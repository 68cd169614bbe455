// The HTTP side of design studies (server/studies.hpp): POST /v1/studies, GET and DELETE
// /v1/studies/{id}, its cancel, its cells (JSON pages or CSV) and its event stream. The HTTP
// layer (http_server.cpp) dispatches here from the route table.
#pragma once

#include <atomic>

#include "server/artifacts.hpp"
#include "server/config.hpp"
#include "server/metrics.hpp"
#include "server/routes.hpp"
#include "server/studies.hpp"

// forward declarations: httplib.h is included last, in .cpp files only (see http_transport.hpp)
namespace httplib {
struct Request;
struct Response;
}  // namespace httplib

namespace gaitsynth::server {

class StudyRoutes {
 public:
  StudyRoutes(Storage& storage, JobManager& jobs, const ServerConfig& config, Metrics& metrics, ArtifactCache& cache,
              Artifacts& artifacts)
      : studies_(storage, jobs, config, cache), storage_(storage), config_(config), metrics_(metrics), artifacts_(artifacts) {}

  // Answers one of the study routes. Throws ApiError / JobError like every handler.
  void handle(const Route& route, const httplib::Request& req, httplib::Response& res);
  // Open event streams end with a `shutdown` event within one wait.
  void begin_shutdown() { stopping_ = true; }

  Studies& studies() { return studies_; }

 private:
  void open_events(const std::string& id, httplib::Response& res);
  void plot(const std::string& id, const std::string& name, const httplib::Request& req, httplib::Response& res);

  Studies studies_;
  Storage& storage_;
  const ServerConfig& config_;
  Metrics& metrics_;
  Artifacts& artifacts_;
  std::atomic<bool> stopping_{false};
  std::atomic<int> streams_{0};
};

}  // namespace gaitsynth::server
