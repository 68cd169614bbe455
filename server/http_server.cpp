#include "server/http_server.hpp"

#include <httplib.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <thread>

#include "engine/io/documents.hpp"
#include "server/event_stream.hpp"
#include "server/http_reply.hpp"
#include "server/http_transport.hpp"
#include "server/http_util.hpp"
#include "server/job_document.hpp"
#include "server/limits_document.hpp"
#include "server/log.hpp"
#include "server/openapi.hpp"
#include "server/problem.hpp"
#include "server/requests.hpp"
#include "server/routes.hpp"
#include "server/simulation_jobs.hpp"
#include "server/static_files.hpp"
#include "server/study_routes.hpp"
#include "server/urdf_routes.hpp"

namespace gaitsynth::server {

namespace {

using json = nlohmann::json;
using httplib::Request;
using httplib::Response;
using HandlerResponse = httplib::Server::HandlerResponse;

constexpr const char* kArtifactCacheControl = "private, max-age=86400";
constexpr const char* kDocumentCacheControl = "no-cache";

}  // namespace

// --- handlers -------------------------------------------------------------------------------

struct HttpServer::Impl {
  Impl(const ServerConfig& config, JobManager& jobs, Artifacts& artifacts, Metrics& metrics, Storage& storage,
       ArtifactCache& cache)
      : config(config), jobs(jobs), artifacts(artifacts), metrics(metrics), storage(storage), cache(cache),
        server(config, metrics), static_files(config.web_dir), event_streams(config, jobs, metrics),
        study_routes(storage, jobs, config, metrics, cache, artifacts) {
    openapi = json_body(openapi_document(config));
    robot = json_body(io::robot_to_json(rabbit()));
    limits_doc = json_body(limits_document(config.limits));
    setup();
  }

  const ServerConfig& config;
  JobManager& jobs;
  Artifacts& artifacts;
  Metrics& metrics;
  Storage& storage;
  ArtifactCache& cache;
  GuardedServer server;
  StaticFiles static_files;
  EventStreams event_streams;
  StudyRoutes study_routes;
  std::shared_ptr<const CachedBody> openapi, robot, limits_doc;
  std::atomic<bool> stopping{false};

  void setup();
  HandlerResponse pre_route(const Request& req, Response& res);
  void check_request(const Request& req) const;
  void handle(const Route& route, const Request& req, Response& res);
  JobRecord require_job(const std::string& id);
  bool authorized(const Request& req) const;
};

void HttpServer::Impl::setup() {
  server.set_keep_alive_max_count(100);
  server.set_keep_alive_timeout(static_cast<time_t>(std::ceil(config.keep_alive_timeout_s)));
  server.set_read_timeout(std::chrono::milliseconds(to_ms(config.read_timeout_s)));
  server.set_write_timeout(std::chrono::milliseconds(to_ms(config.read_timeout_s)));
  server.set_payload_max_length(static_cast<std::size_t>(config.max_body_bytes));
  server.set_tcp_nodelay(true);
  server.set_default_headers({{"X-Content-Type-Options", "nosniff"}});

  server.set_pre_routing_handler([this](const Request& req, Response& res) { return pre_route(req, res); });
  server.set_expect_100_continue_handler([this](const Request& req, Response& res) {
    // runs before pre-routing: the same checks, so that no 100 Continue invites a refused body
    current_request().routed = true;
    current_request().route = match_route(req.method, req.path);
    try {
      check_request(req);
      return 100;
    } catch (const ApiError& e) {
      send_problem(req, res, e);
      res.set_header("Content-Length", std::to_string(res.body.size()));  // this path does not add it
      current_request().close_after = true;
      res.set_header("Connection", "close");
      return e.status();
    }
  });
  server.set_exception_handler([](const Request& req, Response& res, std::exception_ptr ep) {
    try {
      std::rethrow_exception(ep);
    } catch (const ApiError& e) {
      send_problem(req, res, e);
    } catch (const JobError& e) {
      send_problem(req, res, to_api_error(e));
    } catch (const std::exception& e) {
      log_event(spdlog::level::err, "internal_error", {{"path", printable_path(req.path)}, {"what", e.what()}});
      send_problem(req, res, ApiError(500, "internal_error", "internal server error"));
    } catch (...) {
      log_event(spdlog::level::err, "internal_error", {{"path", printable_path(req.path)}});
      send_problem(req, res, ApiError(500, "internal_error", "internal server error"));
    }
  });
  // Errors cpp-httplib answers by itself (unparsable request line, 404 of no handler, ...).
  server.set_error_handler(httplib::Server::HandlerWithResponse([](const Request& req, Response& res) {
    if (!res.body.empty() || res.content_provider_) return HandlerResponse::Unhandled;
    std::string detail;
    switch (res.status) {
      case 400: detail = "the request could not be parsed"; break;
      case 404: detail = "there is nothing at " + printable_path(req.path); break;
      case 413: detail = "the request body is larger than the server accepts"; break;
      case 414: detail = "the request URI is too long"; break;
      default: detail = status_reason(res.status);
    }
    res.set_content(problem_json(res.status, "http_error", detail, "", printable_path(req.path)), kProblemContentType);
    return HandlerResponse::Handled;
  }));
  server.set_logger([this](const Request& req, const Response& res) {
    const double seconds = std::chrono::duration<double>(Clock::now() - current_request().start).count();
    const std::string route = current_request().route ? current_request().route->path
                              : (req.method == "GET" || req.method == "HEAD") ? "static"
                                                                                : "other";
    metrics.http_request(route, req.method, res.status, seconds);
    if (!spdlog::should_log(spdlog::level::info)) return;
    log_event(spdlog::level::info, "http_request",
              {{"method", req.method},
               {"path", printable_path(req.path)},
               {"route", route},
               {"status", res.status},
               {"ms", std::round(seconds * 1e5) / 100},
               {"bytes", res.body.empty() ? res.content_length_ : res.body.size()},
               {"remote", req.remote_addr}});  // the socket's peer; a REMOTE_ADDR header is ignored
  });

  for (const Route& route : routes()) {
    const Route* r = &route;
    const auto handler = [this, r](const Request& req, Response& res) {
      try {
        handle(*r, req, res);
      } catch (const ApiError& e) {
        send_problem(req, res, e);
      } catch (const JobError& e) {
        send_problem(req, res, to_api_error(e));
      }
    };
    const std::string method = route.method;
    if (method == "GET") server.Get(route.pattern, handler);
    else if (method == "POST") server.Post(route.pattern, handler);
    else if (method == "DELETE") server.Delete(route.pattern, handler);
  }
  // Everything else under GET is the front-end's files.
  server.Get(R"(/.*)", [this](const Request& req, Response& res) {
    try {
      static_files.serve(req, res, false);
    } catch (const ApiError& e) {
      send_problem(req, res, e);
    }
  });
}

// Framing checks that must happen before cpp-httplib reads a body.
void HttpServer::Impl::check_request(const Request& req) const {
  if (req.has_header("Transfer-Encoding"))
    throw ApiError(411, "chunked_body",
                   "request bodies with Transfer-Encoding (chunked) are not accepted; send the body with Content-Length");
  if (req.has_header("Content-Encoding") && lowercase(req.get_header_value("Content-Encoding")) != "identity")
    throw ApiError(415, "compressed_body",
                   "compressed request bodies (Content-Encoding: " + quoted_excerpt(req.get_header_value("Content-Encoding")) +
                       ") are not accepted");
  std::size_t length = 0;
  if (req.has_header("Content-Length")) {
    if (req.get_header_value_count("Content-Length") > 1)
      throw ApiError(400, "bad_content_length", "Content-Length is given more than once");
    const std::string text = req.get_header_value("Content-Length");
    if (text.empty() || text.size() > 18 || !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; }))
      throw ApiError(400, "bad_content_length", "Content-Length must be a decimal number, got " + quoted_excerpt(text));
    length = std::stoull(text);
    if (length > static_cast<std::size_t>(config.max_body_bytes))
      throw ApiError(413, "body_too_large",
                     "the request body of " + text + " bytes exceeds the limit of " + std::to_string(config.max_body_bytes) +
                         " bytes (--max-body)");
  }
  // no Content-Length and no Transfer-Encoding: the body is empty (RFC 9112 §6.3); 0.11.4
  // would read until the connection closes
  if (!req.has_header("Content-Length")) current_request().no_body = true;
  if (length > 0 && (req.method == "GET" || req.method == "HEAD"))
    throw ApiError(400, "unexpected_body", req.method + " requests take no body");
  const Route* route = current_request().route;
  if (route && *route->request_schema && length > 0) {
    // the media type exactly (RFC 9110 §8.3.1: type/subtype, then optional ";" parameters)
    std::string type = lowercase(req.get_header_value("Content-Type"));
    type = type.substr(0, type.find(';'));
    while (!type.empty() && (type.back() == ' ' || type.back() == '\t')) type.pop_back();
    while (!type.empty() && (type.front() == ' ' || type.front() == '\t')) type.erase(0, 1);
    if (type != "application/json")
      throw ApiError(415, "unsupported_media_type",
                     "the body must be application/json, got " + quoted_excerpt(req.get_header_value("Content-Type")));
  }
}

bool HttpServer::Impl::authorized(const Request& req) const {
  const std::string header = req.get_header_value("Authorization");
  // the scheme is case-insensitive, then one or more spaces (RFC 9110 §11.1, §11.4)
  if (header.size() < 7 || lowercase(header.substr(0, 6)) != "bearer" || header[6] != ' ') return false;
  std::size_t start = 6;
  while (start < header.size() && header[start] == ' ') ++start;
  if (header.size() - start != config.token.size()) return false;
  unsigned char diff = 0;  // constant time in the token's length
  for (std::size_t i = 0; i < config.token.size(); ++i)
    diff |= static_cast<unsigned char>(header[start + i] ^ config.token[i]);
  return diff == 0;
}

HandlerResponse HttpServer::Impl::pre_route(const Request& req, Response& res) {
  current_request().routed = true;
  current_request().route = match_route(req.method, req.path);
  try {
    if (!current_request().route) {
      const std::string allowed = allowed_methods(req.path);
      if (!allowed.empty()) {
        ApiError e(405, "method_not_allowed", req.method + " is not allowed on " + printable_path(req.path) + "; allowed: " + allowed);
        e.headers.emplace_back("Allow", allowed);
        throw e;
      }
      if (req.method != "GET" && req.method != "HEAD") throw not_found("there is no route " + req.method + " " + printable_path(req.path));
    }
    check_request(req);
    const Route* route = current_request().route;
    if (route && route->needs_token && !config.token.empty() && !authorized(req)) {
      ApiError e(401, "unauthorized", "this server requires `Authorization: Bearer <token>`");
      e.headers.emplace_back("WWW-Authenticate", "Bearer realm=\"gaitsynth\"");
      throw e;
    }
    if (route && route->query.empty() && route->id != RouteId::kIndex && !req.params.empty()) {
      const std::string name = req.params.begin()->first;
      throw ApiError(400, "unknown_parameter", quoted_excerpt(name) + ": unknown query parameter", name);
    }
  } catch (const ApiError& e) {
    send_problem(req, res, e);
    const std::string length = req.get_header_value("Content-Length");
    if (req.has_header("Transfer-Encoding") || (!length.empty() && length != "0")) {
      current_request().close_after = true;  // the body was not read
      res.set_header("Connection", "close");
    }
    return HandlerResponse::Handled;
  }
  return HandlerResponse::Unhandled;
}

JobRecord HttpServer::Impl::require_job(const std::string& id) {
  auto job = jobs.get(id);
  if (!job) throw not_found("there is no job " + id);
  return std::move(*job);
}

void HttpServer::Impl::handle(const Route& route, const Request& req, Response& res) {
  const RequestLimits& limits = config.limits;
  switch (route.id) {
    case RouteId::kIndex: return static_files.serve(req, res, true);
    case RouteId::kHealth: {
      const bool down = stopping || jobs.stopping();
      const std::string store_problem = storage.health_problem();
      json store = {{"status", store_problem.empty() ? "ok" : "error"}};
      if (!store_problem.empty()) store["error"] = store_problem;
      send_json(res, down || !store_problem.empty() ? 503 : 200,
                {{"status", down ? "stopping" : store_problem.empty() ? "ok" : "store_error"},
                 {"store", std::move(store)},
                 {"schema_version", storage.schema_version()},
                 {"workers", config.workers},
                 {"busy_workers", jobs.busy_workers()},
                 {"queue_length", jobs.queue_length()},
                 {"study_cells_waiting", jobs.study_cells_waiting()},
                 {"queue_capacity", config.queue_length},
                 {"images", Artifacts::images_available()}});
      return;
    }
    case RouteId::kOpenApi: return send_body(req, res, openapi, kDocumentCacheControl);
    case RouteId::kMetrics:
      res.set_content(metrics.exposition(), "text/plain; version=0.0.4; charset=utf-8");
      return;
    case RouteId::kRobot: return send_body(req, res, robot, kDocumentCacheControl);
    case RouteId::kLimits: return send_body(req, res, limits_doc, kDocumentCacheControl);
    case RouteId::kCreateJob:
    case RouteId::kCreateSweep: {
      const JobKind kind = route.id == RouteId::kCreateSweep ? JobKind::kSweep : JobKind::kOptimize;
      const JobRequest request = parse_job_request(req.body, kind, limits);
      const JobRecord job = jobs.submit(request);
      res.set_header("Location", "/v1/jobs/" + job.id);
      send_json(res, 202, job_document(job, Artifacts::images_available()));
      return;
    }
    case RouteId::kListJobs: {
      const ListQuery query = parse_list_query(req.params, limits);
      const JobPage page = jobs.list(query);
      json list = json::array();
      for (const JobRecord& j : page.jobs) {
        list.push_back(job_document(j, Artifacts::images_available()));
        // the convergence history is for one job's document, not for every entry of a page
        if (list.back()["result_summary"].is_object()) list.back()["result_summary"].erase("convergence");
      }
      json doc = {{"jobs", std::move(list)}};
      if (page.more && !page.jobs.empty()) doc["next_page_token"] = encode_page_token(page.jobs.back().seq);
      send_json(res, 200, doc);
      return;
    }
    case RouteId::kGetJob: {
      const std::string id = require_id(req);
      const std::string key = id + "/job";
      if (auto hit = cache.get(key)) return send_body(req, res, hit, kDocumentCacheControl);
      const std::uint64_t deletions = jobs.deletions();
      const JobRecord job = require_job(id);
      auto body = json_body(job_document(job, Artifacts::images_available()));
      if (is_finished(job.status)) {  // immutable from now on, until deleted
        cache.put(key, body);
        if (jobs.deletions() != deletions) cache.erase_prefix(id + "/");
      }
      return send_body(req, res, body, kDocumentCacheControl);
    }
    case RouteId::kDeleteJob:
      jobs.remove(require_id(req));
      res.status = 204;
      return;
    case RouteId::kCancelJob: {
      const JobRecord job = jobs.cancel(require_id(req));
      send_json(res, job.status == JobStatus::kCancelled ? 200 : 202, job_document(job, Artifacts::images_available()));
      return;
    }
    case RouteId::kEvents: {
      const std::string id = require_id(req);
      if (!jobs.get(id)) throw not_found("there is no job " + id);
      return event_streams.open(id, res);
    }
    case RouteId::kImportRobot: return send_json(res, 200, import_robot(req.get_header_value("Content-Type"), req.body));
    case RouteId::kRobotUrdf: return send_body(req, res, rabbit_urdf(), kDocumentCacheControl);
    case RouteId::kCreateSimulation: {
      const JobRecord source = require_job(require_id(req));
      const JobRequest request = parse_simulation_request(req.body, source, storage, limits);
      const JobRecord job = jobs.submit(request);
      res.set_header("Location", "/v1/jobs/" + job.id);
      send_json(res, 202, job_document(job, Artifacts::images_available()));
      return;
    }
    case RouteId::kRobotModelXml: return send_body(req, res, Artifacts::rabbit_model_xml(), kDocumentCacheControl);
    case RouteId::kCreateStudy:
    case RouteId::kGetStudy:
    case RouteId::kDeleteStudy:
    case RouteId::kCancelStudy:
    case RouteId::kStudyCells:
    case RouteId::kStudyEvents:
    case RouteId::kStudyPlot: return study_routes.handle(route, req, res);
    default: break;
  }

  // artefacts of a finished job
  const std::string id = require_id(req);
  const std::uint64_t deletions = jobs.deletions();
  ArtifactBody body;
  // a simulation job draws its own walk and has no gait of its own (server/simulation_artifacts.cpp)
  if (route.id == RouteId::kAnimation || route.id == RouteId::kPlot || route.id == RouteId::kTrajectory ||
      route.id == RouteId::kFrame || route.id == RouteId::kJobUrdf) {
    const JobRecord job = require_job(id);
    const bool simulation_plot = route.id == RouteId::kPlot && (req.matches[2] == "tracking" || req.matches[2] == "limit-cycle");
    if (job.kind == JobKind::kSimulation || simulation_plot) {
      const std::string source = job.request.value("source_job", "");
      if (route.id == RouteId::kAnimation || route.id == RouteId::kPlot) {
        reject_gait_image_parameters(req.params);
        const ImageQuery query = parse_image_query(req.params, ImageKind::kPlot, limits);
        body = route.id == RouteId::kAnimation ? artifacts.simulation_animation(job, query)
                                               : artifacts.simulation_plot(job, req.matches[2].str(), query);
      } else if (route.id == RouteId::kJobUrdf) {
        const auto source_job = jobs.get(source);
        if (!source_job) throw not_found("the simulated job " + source + " was deleted; its robot is gone with it");
        body = job_urdf(*source_job, limits);
      } else {
        throw not_found("job " + id + " is a simulation: its samples are in /v1/jobs/" + id +
                        "/result (gaitsynth.simulation/1), the planned gait's in /v1/jobs/" + source + "/trajectory");
      }
      if (jobs.deletions() != deletions) cache.erase_prefix(id + "/");
      return send_artifact(req, res, std::move(body), kArtifactCacheControl);
    }
  }
  switch (route.id) {
    case RouteId::kResult: body = artifacts.result(require_job(id)); break;
    case RouteId::kJobModelXml: body = artifacts.model_xml(require_job(id), limits); break;
    case RouteId::kVirtualConstraints: body = artifacts.virtual_constraints(require_job(id)); break;
    case RouteId::kJobUrdf: body = job_urdf(require_job(id), limits); break;
    case RouteId::kTrajectory: {
      const TrajectoryQuery query = parse_trajectory_query(req.params, limits);
      body = artifacts.trajectory(require_job(id), query);
      break;
    }
    case RouteId::kAnimation: {
      const ImageQuery query = parse_image_query(req.params, ImageKind::kAnimation, limits);
      body = artifacts.animation(require_job(id), query);
      break;
    }
    case RouteId::kFrame: {
      const auto k = parse_frame_index(req.matches[2].str());
      if (!k) throw not_found("frame " + quoted_excerpt(req.matches[2].str()) + " does not exist (frames are numbered from 0)");
      const ImageQuery query = parse_image_query(req.params, ImageKind::kFrame, limits);
      body = artifacts.frame(require_job(id), *k, query);
      break;
    }
    case RouteId::kPlot: {
      const ImageQuery query = parse_image_query(req.params, ImageKind::kPlot, limits);
      body = artifacts.plot(require_job(id), req.matches[2].str(), query);
      break;
    }
    default: throw ApiError(500, "internal_error", "unhandled route");
  }
  if (jobs.deletions() != deletions) cache.erase_prefix(id + "/");  // deleted meanwhile: cache nothing of it
  send_artifact(req, res, std::move(body), kArtifactCacheControl);
}

// --- HttpServer -------------------------------------------------------------------------------

HttpServer::HttpServer(const ServerConfig& config, JobManager& jobs, Artifacts& artifacts, Metrics& metrics,
                       Storage& storage, ArtifactCache& cache)
    : impl_(std::make_unique<Impl>(config, jobs, artifacts, metrics, storage, cache)) {}

HttpServer::~HttpServer() = default;

int HttpServer::bind() {
  const ServerConfig& c = impl_->config;
  int port = c.port;
  if (port == 0) {
    port = impl_->server.bind_to_any_port(c.host);
    if (port <= 0) throw std::runtime_error("cannot listen on " + c.host + ": no free port");
  } else if (!impl_->server.bind_to_port(c.host, c.port)) {
    throw std::runtime_error("cannot listen on " + c.host + ":" + std::to_string(c.port) + ": " + std::strerror(errno));
  }
  impl_->server.widen_backlog(std::max(128, c.max_connections));
  return port;
}

bool HttpServer::listen() { return impl_->server.listen_after_bind(); }

void HttpServer::stop() {
  impl_->stopping = true;
  impl_->event_streams.begin_shutdown();
  impl_->study_routes.begin_shutdown();
  // event streams notice within one wait (0.5 s) and end with a `shutdown` event
  for (int i = 0; i < 40 && impl_->event_streams.open_count() > 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  impl_->server.stop();
}

}  // namespace gaitsynth::server
