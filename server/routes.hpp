// Every route of the HTTP API, listed once. The HTTP layer registers its handlers from this table,
// the OpenAPI document (openapi.cpp) is generated from it, logs and metrics label requests with
// its path templates, and tests/server checks the running server against both.
#pragma once

#include <string>
#include <vector>

namespace gaitsynth::server {

enum class RouteId {
  kIndex, kHealth, kOpenApi, kMetrics, kRobot,
  kCreateJob, kListJobs, kCreateSweep, kGetJob, kDeleteJob, kCancelJob, kEvents,
  kResult, kTrajectory, kAnimation, kFrame, kPlot,
  kImportRobot, kRobotUrdf, kJobUrdf,  // server/urdf_routes.cpp
  kLimits,
  kCreateSimulation, kJobModelXml, kRobotModelXml, kVirtualConstraints,  // server/simulation_*.cpp
  kCreateStudy, kGetStudy, kDeleteStudy, kCancelStudy, kStudyCells, kStudyEvents, kStudyPlot,  // server/study_routes.cpp
};

struct QueryParameter {
  const char* name;
  const char* type;  // "integer", "number", "string"
  const char* description;
};

struct Route {
  RouteId id;
  const char* method;         // GET, POST or DELETE (GET also answers HEAD)
  const char* path;           // OpenAPI path template: "/v1/jobs/{id}"
  const char* pattern;        // the regular expression registered with cpp-httplib
  const char* operation_id;
  const char* summary;
  bool needs_token;           // when the server has a token (--token)
  const char* media_type;     // of the success response
  const char* schema;         // component schema of the success response ("" for none)
  const char* request_schema; // component schema of the JSON body ("" for none)
  std::vector<int> statuses;  // every status it answers, besides 500 and 503 (all routes)
  std::vector<QueryParameter> query;
};

const std::vector<Route>& routes();

// The route a request is for (its method and path), nullptr when none; HEAD matches GET routes.
const Route* match_route(const std::string& method, const std::string& path);
// Methods of the routes whose pattern matches `path` ("GET, HEAD, DELETE"), empty when none.
std::string allowed_methods(const std::string& path);

}  // namespace gaitsynth::server
