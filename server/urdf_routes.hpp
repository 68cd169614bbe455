// The URDF routes (docs/urdf.md): POST /v1/robots/import reads a URDF into a robot document,
// GET /v1/robots/rabbit/model.urdf and GET /v1/jobs/{id}/model.urdf write one. The HTTP layer
// (http_server.cpp) dispatches here from the route table.
#pragma once

#include <memory>
#include <string>

#include "server/cache.hpp"
#include "server/job.hpp"
#include "server/requests.hpp"

namespace gaitsynth::server {

inline constexpr const char* kUrdfContentType = "application/xml; charset=utf-8";

// 200 {"robot", "limits"?, "report"} for a URDF body sent as application/xml or text/xml. A body
// that is not a URDF is 400 `invalid_urdf`; a URDF that is not one planar five-link walker with
// identical legs is 422 `urdf_refused`, `field` naming the link or joint; another media type 415;
// more than the import's limit 413.
nlohmann::json import_robot(const std::string& content_type, const std::string& body);

// RABBIT with the default limits as URDF, with its ETag (built once).
std::shared_ptr<const CachedBody> rabbit_urdf();

// The robot and limits a job was submitted with, as URDF.
std::shared_ptr<const CachedBody> job_urdf(const JobRecord& job, const RequestLimits& limits);

}  // namespace gaitsynth::server
