// Writing responses, shared by the handlers, the static files and the event stream: problem
// documents, JSON, and stored bodies with their ETag.
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "server/cache.hpp"
#include "server/job_errors.hpp"
#include "server/problem.hpp"

// forward declarations: httplib.h is included last, in .cpp files only, because it brings
// <resolv.h> whose `_res` macro breaks Eigen headers included after it
namespace httplib {
struct Request;
struct Response;
}  // namespace httplib

namespace gaitsynth::server {

std::string lowercase(std::string s);

// The request path as it may appear in a log line or a problem document.
std::string printable_path(const std::string& path);

void send_problem(const httplib::Request& req, httplib::Response& res, const ApiError& e);

// The HTTP status of each kind of job-service error, in this one place: not found 404, conflict
// 409, queue full and shutting down 503 (with Retry-After), bad request 400.
ApiError to_api_error(const JobError& e);
void send_json(httplib::Response& res, int status, const nlohmann::json& doc);

// A stored or cached body with its strong ETag; 304 when If-None-Match matches. Streamed from the
// shared buffer (no copy), and therefore never re-encoded by cpp-httplib: the ETag is exact.
void send_body(const httplib::Request& req, httplib::Response& res, std::shared_ptr<const CachedBody> body,
               const char* cache_control);

// A streamed body, sent with chunked transfer coding; 304 when If-None-Match matches (no piece
// is made then).
void send_streamed(const httplib::Request& req, httplib::Response& res, std::shared_ptr<StreamedBody> body,
                   const char* cache_control);
void send_artifact(const httplib::Request& req, httplib::Response& res, ArtifactBody body, const char* cache_control);

std::shared_ptr<const CachedBody> json_body(const nlohmann::json& doc);

// The job id of a /v1/jobs/{id}... route; 404 when it is not a job id at all.
std::string require_id(const httplib::Request& req);

}  // namespace gaitsynth::server
