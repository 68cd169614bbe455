// What every artefact file (artifacts.cpp, simulation_artifacts.cpp) does the same way: a body
// with its strong ETag, a stored document read back, the image size validated, and a render call
// whose errors are told apart (the request's fault: 400; the server's own data: 500 with a log line).
#pragma once

#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/artifacts.hpp"
#include "server/http_util.hpp"
#include "server/log.hpp"

#ifdef GAITSYNTH_HAS_RENDER
#include "render/render.hpp"
#endif

namespace gaitsynth::server {

inline CachedBody body_of(std::string bytes, const char* content_type) {
  CachedBody b;
  b.etag = strong_etag(bytes);
  b.body = std::move(bytes);
  b.content_type = content_type;
  return b;
}

// A stored result document; one that is not a JSON object is the store's fault (500).
inline nlohmann::json parse_stored(const std::string& document) {
  nlohmann::json doc = nlohmann::json::parse(document, nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) throw ApiError(500, "stored_result_invalid", "the stored result is not JSON");
  return doc;
}

#ifdef GAITSYNTH_HAS_RENDER
inline render::RenderOptions image_options(const ImageQuery& q) {
  render::RenderOptions o;
  o.width = q.width;
  o.height = q.height;
  try {
    render::validate(o);
  } catch (const render::FieldError& e) {
    throw bad_field(e.field(), e.what());
  }
  return o;
}

// Runs a render call. Its validation errors about what the request chose (`request_fields`: the
// image size, frame, plot name, …) are 400s naming the field; any other means the server's own
// documents failed the renderer's checks (a trajectory the server sampled, a stored result): an
// internal inconsistency, never the client's fault, so 500 with a log line.
template <class F>
std::string rendered(F&& draw, const std::set<std::string>& request_fields) {
  try {
    const std::vector<std::uint8_t> bytes = draw();
    return std::string(bytes.begin(), bytes.end());
  } catch (const render::FieldError& e) {
    if (request_fields.count(e.field())) throw bad_field(e.field(), e.what());
    log_event(spdlog::level::err, "internal_inconsistency", {{"where", "render"}, {"field", e.field()}, {"what", e.what()}});
    throw ApiError(500, "internal_inconsistency",
                   "the server's own data failed the renderer's checks; this is a bug of the server, not of the request");
  }
}
#endif

}  // namespace gaitsynth::server
