#include "server/study_routes.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <memory>

#ifdef GAITSYNTH_HAS_RENDER
#include "render/study_plots.hpp"
#endif

#include "server/http_reply.hpp"
#include "server/http_transport.hpp"
#include "server/problem.hpp"
#include "server/requests.hpp"

#include <httplib.h>  // last: see http_transport.hpp

namespace gaitsynth::server {

using json = nlohmann::json;

namespace {

std::string require_study_id(const httplib::Request& req) {
  const std::string id = req.matches.size() > 1 ? req.matches[1].str() : std::string();
  if (!is_valid_job_id(id)) throw not_found("there is no study " + quoted_excerpt(id) + " (ids are 32 hexadecimal digits)");
  return id;
}

// 400 naming every bad field: `field` is the first, `errors` lists them all.
void send_spec_problems(httplib::Response& res, const io::StudySpecError& e) {
  const auto& problems = e.problems();
  json doc = json::parse(problem_json(400, "invalid_study", e.what(), problems.empty() ? "" : problems.front().field));
  json errors = json::array();
  for (const io::FieldProblem& p : problems) errors.push_back({{"field", p.field}, {"detail", p.message}});
  doc["errors"] = std::move(errors);
  res.status = 400;
  res.set_content(doc.dump(-1, ' ', false, json::error_handler_t::replace), kProblemContentType);
}

}  // namespace

void StudyRoutes::handle(const Route& route, const httplib::Request& req, httplib::Response& res) {
  switch (route.id) {
    case RouteId::kCreateStudy: {
      StudyRecord study;
      try {
        study = studies_.create(req.body);
      } catch (const io::StudySpecError& e) {
        return send_spec_problems(res, e);
      }
      res.set_header("Location", "/v1/studies/" + study.id);
      return send_json(res, 202, studies_.document(study.id));
    }
    case RouteId::kGetStudy: return send_json(res, 200, studies_.document(require_study_id(req)));
    case RouteId::kDeleteStudy:
      studies_.remove(require_study_id(req));
      res.status = 204;
      return;
    case RouteId::kCancelStudy: return send_json(res, 202, studies_.cancel(require_study_id(req)));
    case RouteId::kStudyCells: {
      const std::string id = require_study_id(req);
      int page_size = 100, first = 0;
      bool csv = false;
      std::string previous;
      for (const auto& [key, value] : req.params) {
        if (key == previous) throw ApiError(400, "invalid_parameter", key + ": given more than once", key);
        previous = key;
        if (key == "format") {
          if (value != "json" && value != "csv")
            throw ApiError(400, "invalid_parameter", "format: must be \"json\" or \"csv\", got " + quoted_excerpt(value), "format");
          csv = value == "csv";
        } else if (key == "page_size") {
          const bool digits = !value.empty() && value.size() <= 4 &&
                              value.find_first_not_of("0123456789") == std::string::npos;
          page_size = digits ? std::stoi(value) : 0;
          if (page_size < 1 || page_size > 1000)
            throw ApiError(400, "invalid_parameter", "page_size: must be an integer from 1 to 1000, got " + quoted_excerpt(value),
                           "page_size");
        } else if (key == "page_token") {
          const auto seq = decode_page_token(value);
          if (!seq || *seq > 100000000)
            throw ApiError(400, "invalid_parameter", "page_token: not a token this server issued", "page_token");
          first = static_cast<int>(*seq);
        } else {
          throw ApiError(400, "unknown_parameter", quoted_excerpt(key) + ": unknown query parameter", key);
        }
      }
      if (csv) {
        res.set_header("Content-Disposition", "attachment; filename=\"study-" + id + ".csv\"");
        res.set_content(studies_.cells_csv(id), "text/csv; charset=utf-8");
        return;
      }
      int next = -1;
      json doc = studies_.cells_page(id, first, page_size, next);
      if (next >= 0) doc["next_page_token"] = encode_page_token(next);
      return send_json(res, 200, doc);
    }
    case RouteId::kStudyEvents: {
      const std::string id = require_study_id(req);
      studies_.require(id);
      return open_events(id, res);
    }
    case RouteId::kStudyPlot: return plot(require_study_id(req), req.matches[2].str(), req, res);
    default: throw ApiError(500, "internal_error", "unhandled route");
  }
}

void StudyRoutes::plot(const std::string& id, const std::string& name, const httplib::Request& req, httplib::Response& res) {
#ifdef GAITSYNTH_HAS_RENDER
  const std::vector<std::string>& names = render::study_plot_names();
  if (std::find(names.begin(), names.end(), name) == names.end())
    throw not_found("there is no study plot " + quoted_excerpt(name) + "; the plots are heatmap, curves, frontier");
  render::StudyPlotQuery q;
  render::RenderOptions options;
  std::string previous;
  for (const auto& [key, value] : req.params) {
    if (key == previous) throw ApiError(400, "invalid_parameter", key + ": given more than once", key);
    previous = key;
    const auto integer = [&](int max) {
      const bool digits = !value.empty() && value.size() <= 5 && value.find_first_not_of("0123456789") == std::string::npos;
      const int v = digits ? std::stoi(value) : -1;
      if (v < 32 || v > max)
        throw ApiError(400, "invalid_parameter", key + ": must be an integer from 32 to " + std::to_string(max) + ", got " +
                                                     quoted_excerpt(value), key);
      return v;
    };
    if (key == "x") q.x = value;
    else if (key == "y") q.y = value;
    else if (key == "axis") q.axis = value;
    else if (key == "width") options.width = integer(config_.limits.max_image_size);
    else if (key == "height") options.height = integer(config_.limits.max_image_size);
    else if (key == "speed") {
      char* end = nullptr;
      const double v = std::strtod(value.c_str(), &end);
      if (value.empty() || end != value.c_str() + value.size() || !std::isfinite(v))
        throw ApiError(400, "invalid_parameter", "speed: must be a number, got " + quoted_excerpt(value), "speed");
      q.speed = v;
    } else {
      throw ApiError(400, "unknown_parameter", quoted_excerpt(key) + ": unknown query parameter", key);
    }
  }
  // the cells as the plot sees them: the document of GET .../cells, every cell
  const StudyRecord study = studies_.require(id);
  int next = -1;
  json doc = studies_.cells_page(id, 0, std::max(1, study.cells), next);
  doc["axes"] = study.spec["axes"];
  doc["speeds"] = study.spec["speeds"];
  try {
    render::study_chart(name, doc, q);  // bad axes and speeds are the client's: 400 before any drawing
  } catch (const render::FieldError& e) {
    throw ApiError(400, "invalid_parameter", e.what(), e.field());
  }
  const std::string png = artifacts_.draw([&] {
    const std::vector<std::uint8_t> bytes = render::render_study_plot_png(name, doc, q, options);
    return std::string(bytes.begin(), bytes.end());
  });
  res.set_header("Cache-Control", "no-cache");
  res.set_content(png, "image/png");
#else
  (void)id, (void)name, (void)req;
  throw ApiError(501, "no_images", "this server was built without the render layer");
  (void)res;
#endif
}

void StudyRoutes::open_events(const std::string& id, httplib::Response& res) {
  if (streams_.fetch_add(1) >= config_.max_streams) {
    streams_--;
    metrics_.streams_rejected++;
    ApiError e(429, "too_many_streams",
               "too many study event streams are open (" + std::to_string(config_.max_streams) + "); poll GET /v1/studies/" +
                   id + " or retry later");
    e.retry_after_s = 5;
    throw e;
  }
  struct Stream {
    std::string id, seen;
    long event = 0;
    Clock::time_point deadline, last_write;
    bool started = false;
  };
  auto st = std::make_shared<Stream>();
  st->id = id;
  st->deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(config_.stream_timeout_s));
  st->last_write = Clock::now();
  current_request().long_lived = true;
  res.set_header("Cache-Control", "no-store");
  res.set_header("X-Accel-Buffering", "no");
  res.set_chunked_content_provider(
      "text/event-stream",
      [this, st](std::size_t, httplib::DataSink& sink) {
        const auto write = [&](const std::string& text) {
          st->last_write = Clock::now();
          return sink.write(text.data(), text.size());
        };
        if (!st->started) {
          st->started = true;
          if (!write("retry: 2000\n\n")) return false;
        }
        if (peer_closed(current_socket())) return false;
        if (stopping_ || Clock::now() >= st->deadline) {
          const bool ok = write(std::string("event: ") + (stopping_ ? "shutdown" : "timeout") + "\ndata: {\"reconnect\":true}\n\n");
          sink.done();
          return ok;
        }
        json doc;
        try {
          doc = studies_.document(st->id);
        } catch (const ApiError&) {  // deleted
          const bool ok = write("event: end\ndata: {\"id\":\"" + st->id + "\",\"deleted\":true}\n\n");
          sink.done();
          return ok;
        }
        // what changes with the cells; the ETA and elapsed time alone do not make an event
        const std::string seen = doc["counts"].dump() + doc["status"].get<std::string>();
        if (seen != st->seen) {
          st->seen = seen;
          const bool end = studies_.finished(doc);
          if (!write("id: " + std::to_string(++st->event) + "\nevent: " + (end ? "end" : "progress") + "\ndata: " +
                     doc.dump(-1, ' ', false, json::error_handler_t::replace) + "\n\n"))
            return false;
          if (end) sink.done();
          return true;
        }
        if (Clock::now() - st->last_write >= std::chrono::seconds(15) && !write(": keep-alive\n\n")) return false;
        // a NOTIFY from any process wakes this early (PostgreSQL); else a poll
        storage_.wait_for_event(std::chrono::milliseconds(500));
        return true;
      },
      [this](bool) { streams_--; });
}

}  // namespace gaitsynth::server
