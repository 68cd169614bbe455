#include "server/urdf_routes.hpp"

#include <algorithm>
#include <cctype>

#include "engine/io/urdf.hpp"
#include "server/http_util.hpp"
#include "server/problem.hpp"

namespace gaitsynth::server {

namespace {

std::shared_ptr<const CachedBody> urdf_body(const Robot& robot, const Limits& limits) {
  CachedBody b;
  b.body = io::export_urdf(robot, limits);
  b.etag = strong_etag(b.body);
  b.content_type = kUrdfContentType;
  return std::make_shared<const CachedBody>(std::move(b));
}

std::string media_type_of(const std::string& content_type) {
  std::string t = content_type.substr(0, content_type.find(';'));
  t.erase(std::remove_if(t.begin(), t.end(), [](unsigned char c) { return std::isspace(c); }), t.end());
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  return t;
}

}  // namespace

nlohmann::json import_robot(const std::string& content_type, const std::string& body) {
  const std::string type = media_type_of(content_type);
  if (type != "application/xml" && type != "text/xml")
    throw ApiError(415, "unsupported_media_type",
                   "the body must be a URDF sent as application/xml or text/xml, got \"" + content_type.substr(0, 64) +
                       "\"");
  if (body.empty()) throw ApiError(400, "invalid_urdf", "the body is empty; send the URDF", "urdf");
  if (body.size() > io::kMaxUrdfBytes)
    throw ApiError(413, "body_too_large",
                   "the URDF of " + std::to_string(body.size()) + " bytes exceeds the import's limit of " +
                       std::to_string(io::kMaxUrdfBytes) + " bytes");
  try {
    return io::urdf_import_to_json(io::import_urdf(body));
  } catch (const io::UrdfError& e) {
    if (e.element().empty()) throw ApiError(400, "invalid_urdf", e.what(), "urdf");
    throw ApiError(422, "urdf_refused", e.what(), e.element());
  }
}

std::shared_ptr<const CachedBody> rabbit_urdf() {
  static const std::shared_ptr<const CachedBody> body = urdf_body(rabbit(), default_limits());
  return body;
}

std::shared_ptr<const CachedBody> job_urdf(const JobRecord& job, const RequestLimits& limits) {
  // the stored request was validated at submission; re-reading it gives the robot and limits used
  const JobRequest request = job_request_from_json(job.request, job.kind, limits);
  return urdf_body(request.request.robot, request.request.limits);
}

}  // namespace gaitsynth::server
