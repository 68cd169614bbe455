#include "server/http_reply.hpp"

#include <cctype>

#include "server/http_util.hpp"
#include "server/log.hpp"
#include "server/requests.hpp"

#include <httplib.h>  // last: see http_transport.hpp

namespace gaitsynth::server {

using json = nlohmann::json;

std::string lowercase(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string printable_path(const std::string& path) {
  std::string out;
  for (std::size_t i = 0; i < path.size() && i < 200; ++i) {
    const unsigned char c = static_cast<unsigned char>(path[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (path.size() > 200) out += "...";
  return out;
}

void send_problem(const httplib::Request& req, httplib::Response& res, const ApiError& e) {
  res.status = e.status();
  for (const auto& [k, v] : e.headers) res.set_header(k, v);
  if (e.retry_after_s > 0) res.set_header("Retry-After", std::to_string(e.retry_after_s));
  res.set_content(problem_json(e.status(), e.code(), e.detail(), e.field(), printable_path(req.path)), kProblemContentType);
}

ApiError to_api_error(const JobError& e) {
  int status = 500;
  switch (e.kind()) {
    case JobErrorKind::kNotFound: status = 404; break;
    case JobErrorKind::kConflict: status = 409; break;
    case JobErrorKind::kQueueFull: status = 503; break;
    case JobErrorKind::kUnavailable: status = 503; break;
    case JobErrorKind::kBadRequest: status = 400; break;
  }
  ApiError api(status, e.code(), e.what(), e.field());
  api.retry_after_s = e.retry_after_s();
  return api;
}

void send_json(httplib::Response& res, int status, const json& doc) {
  res.status = status;
  res.set_content(doc.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

namespace {

// Sets the validators; true (and 304) when the client's copy is current.
bool answered_not_modified(const httplib::Request& req, httplib::Response& res, const std::string& etag,
                           const char* cache_control) {
  res.set_header("ETag", etag);
  res.set_header("Cache-Control", cache_control);
  if (req.has_header("If-None-Match") && if_none_match(req.get_header_value("If-None-Match"), etag)) {
    res.status = 304;
    return true;
  }
  res.status = 200;
  return false;
}

}  // namespace

void send_body(const httplib::Request& req, httplib::Response& res, std::shared_ptr<const CachedBody> body,
               const char* cache_control) {
  if (answered_not_modified(req, res, body->etag, cache_control)) return;
  const std::size_t size = body->body.size();
  const std::string type = body->content_type;
  res.set_content_provider(size, type, [body = std::move(body)](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
    return sink.write(body->body.data() + offset, length);
  });
}

void send_streamed(const httplib::Request& req, httplib::Response& res, std::shared_ptr<StreamedBody> body,
                   const char* cache_control) {
  if (answered_not_modified(req, res, body->etag, cache_control)) return;
  const std::string type = body->content_type;
  res.set_chunked_content_provider(type, [body = std::move(body), piece = std::string()](std::size_t, httplib::DataSink& sink) mutable {
    piece.clear();
    try {
      if (!body->next_piece(piece)) {
        sink.done();
        return true;
      }
    } catch (const std::exception& e) {
      // the status line has gone out: all that is left is to cut the response short
      log_event(spdlog::level::err, "internal_inconsistency", {{"where", "streamed body"}, {"what", e.what()}});
      return false;
    }
    return sink.write(piece.data(), piece.size());
  });
}

void send_artifact(const httplib::Request& req, httplib::Response& res, ArtifactBody body, const char* cache_control) {
  if (body.streamed) return send_streamed(req, res, std::move(body.streamed), cache_control);
  send_body(req, res, std::move(body.whole), cache_control);
}

std::shared_ptr<const CachedBody> json_body(const json& doc) {
  CachedBody b;
  b.body = doc.dump(-1, ' ', false, json::error_handler_t::replace);
  b.etag = strong_etag(b.body);
  b.content_type = "application/json";
  return std::make_shared<const CachedBody>(std::move(b));
}

std::string require_id(const httplib::Request& req) {
  const std::string id = req.matches[1].str();
  if (!is_valid_job_id(id)) throw not_found("there is no job " + quoted_excerpt(id) + " (job ids are 32 hexadecimal digits)");
  return id;
}

}  // namespace gaitsynth::server
