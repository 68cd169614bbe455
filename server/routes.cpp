#include "server/routes.hpp"

#include <algorithm>
#include <string_view>

namespace gaitsynth::server {

namespace {

const std::vector<QueryParameter> kImageQuery = {
    {"width", "integer", "image width, px (32 to --max-image-size; default 640)"},
    {"height", "integer", "image height, px (32 to --max-image-size; default 480)"},
    {"half_steps", "integer", "half steps of the trajectory drawn (default 2)"},
    {"dt", "number", "sampling step of the trajectory, s (default 0.005)"},
    {"point", "integer", "sweeps: index of the speed whose gait is drawn"},
};

}  // namespace

const std::vector<Route>& routes() {
  static const std::vector<Route> table = {
      {RouteId::kIndex, "GET", "/", R"(/)", "getIndex", "The web front-end (web/index.html)", false, "text/html", "", "",
       {200, 304, 404}, {}},
      {RouteId::kHealth, "GET", "/healthz", R"(/healthz)", "getHealth", "Liveness and readiness", false,
       "application/json", "Health", "", {200}, {}},
      {RouteId::kOpenApi, "GET", "/openapi.json", R"(/openapi.json)", "getOpenApi", "This document", false,
       "application/json", "", "", {200, 304}, {}},
      {RouteId::kMetrics, "GET", "/metrics", R"(/metrics)", "getMetrics", "Prometheus metrics (text format 0.0.4)", true,
       "text/plain", "", "", {200, 401}, {}},
      {RouteId::kRobot, "GET", "/v1/robots/rabbit", R"(/v1/robots/rabbit)", "getRobotRabbit",
       "The default robot document (gaitsynth.robot/1)", true, "application/json", "Robot", "", {200, 304, 401}, {}},
      {RouteId::kCreateJob, "POST", "/v1/jobs", R"(/v1/jobs)", "createJob",
       "Submit an optimization at one speed; 202 with Location and the job document", true, "application/json", "Job",
       "JobRequest", {202, 400, 401, 409, 411, 413, 415}, {}},
      {RouteId::kListJobs, "GET", "/v1/jobs", R"(/v1/jobs)", "listJobs", "Jobs, newest first, paged", true,
       "application/json", "JobList", "", {200, 400, 401},
       {{"page_size", "integer", "jobs per page, 1 to 100 (default 20)"},
        {"page_token", "string", "next_page_token of the previous page"},
        {"status", "string", "only jobs in these states: one of queued, running, succeeded, failed, cancelled, or a comma-separated list"}}},
      {RouteId::kCreateSweep, "POST", "/v1/sweeps", R"(/v1/sweeps)", "createSweep",
       "Submit optimizations over several speeds (result: gaitsynth.sweep/1, criterion vs speed)", true,
       "application/json", "Job", "SweepRequest", {202, 400, 401, 409, 411, 413, 415}, {}},
      {RouteId::kGetJob, "GET", "/v1/jobs/{id}", R"(/v1/jobs/([^/]+))", "getJob", "A job: status, progress, links", true,
       "application/json", "Job", "", {200, 304, 401, 404}, {}},
      {RouteId::kDeleteJob, "DELETE", "/v1/jobs/{id}", R"(/v1/jobs/([^/]+))", "deleteJob",
       "Delete a finished job and its result", true, "", "", "", {204, 401, 404, 409}, {}},
      {RouteId::kCancelJob, "POST", "/v1/jobs/{id}/cancel", R"(/v1/jobs/([^/]+)/cancel)", "cancelJob",
       "Cancel a job: a queued one at once (200), a running one within an evaluation (202)", true, "application/json",
       "Job", "", {200, 202, 401, 404, 409, 411, 413, 415}, {}},
      {RouteId::kEvents, "GET", "/v1/jobs/{id}/events", R"(/v1/jobs/([^/]+)/events)", "getJobEvents",
       "Server-Sent Events: `progress` events (job documents) until an `end` event; `timeout` when the stream's time is up",
       true, "text/event-stream", "", "", {200, 401, 404, 429}, {}},
      {RouteId::kResult, "GET", "/v1/jobs/{id}/result", R"(/v1/jobs/([^/]+)/result)", "getJobResult",
       "The result document (gaitsynth.result/1, or gaitsynth.sweep/1 for a sweep)", true, "application/json", "Result",
       "", {200, 304, 401, 404, 409}, {}},
      {RouteId::kTrajectory, "GET", "/v1/jobs/{id}/trajectory", R"(/v1/jobs/([^/]+)/trajectory)", "getJobTrajectory",
       "The gait sampled in time (gaitsynth.trajectory/1, or CSV with format=csv)", true, "application/json",
       "Trajectory", "", {200, 304, 400, 401, 404, 409},
       {{"half_steps", "integer", "half steps, 1 to --max-half-steps (default 2)"},
        {"dt", "number", "sampling step, s, --min-dt to 0.1 (default 0.005)"},
        {"format", "string", "json (default) or csv"},
        {"point", "integer", "sweeps: index of the speed"}}},
      {RouteId::kAnimation, "GET", "/v1/jobs/{id}/animation.gif", R"(/v1/jobs/([^/]+)/animation\.gif)",
       "getJobAnimation",
       "The stick figure walking, as a looping GIF played at real time; for a simulation job the simulated walk "
       "with the planned figure ghosted", true, "image/gif", "", "",
       {200, 304, 400, 401, 404, 409, 501}, kImageQuery},
      {RouteId::kFrame, "GET", "/v1/jobs/{id}/frames/{k}.png", R"(/v1/jobs/([^/]+)/frames/([^/]+)\.png)",
       "getJobFrame", "Sample k of the trajectory drawn as a PNG", true, "image/png", "", "",
       {200, 304, 400, 401, 404, 409, 501}, kImageQuery},
      {RouteId::kPlot, "GET", "/v1/jobs/{id}/plots/{name}.png", R"(/v1/jobs/([^/]+)/plots/([^/]+)\.png)",
       "getJobPlot",
       "A plot of the paper: torque-velocity, normal-forces, joints, alpha, torque-time; criterion-speed for sweeps; "
       "tracking and limit-cycle for simulation jobs", true,
       "image/png", "", "", {200, 304, 400, 401, 404, 409, 501}, kImageQuery},
      // URDF in and out (docs/urdf.md); the import's body is XML, so it has no JSON request schema
      {RouteId::kImportRobot, "POST", "/v1/robots/import", R"(/v1/robots/import)", "importRobot",
       "Read a URDF (application/xml or text/xml) into a robot document, the limits it gives and a report of what "
       "was read, assumed and ignored; 422 names the link or joint of a URDF the model cannot hold",
       true, "application/json", "RobotImport", "", {200, 400, 401, 411, 413, 415, 422}, {}},
      {RouteId::kRobotUrdf, "GET", "/v1/robots/rabbit/model.urdf", R"(/v1/robots/rabbit/model\.urdf)",
       "getRobotRabbitUrdf", "The default robot and limits as a URDF", true, "application/xml", "", "",
       {200, 304, 401}, {}},
      {RouteId::kJobUrdf, "GET", "/v1/jobs/{id}/model.urdf", R"(/v1/jobs/([^/]+)/model\.urdf)", "getJobUrdf",
       "The robot and limits a job was submitted with, as a URDF", true, "application/xml", "", "",
       {200, 304, 401, 404}, {}},
      {RouteId::kLimits, "GET", "/v1/limits", R"(/v1/limits)", "getLimits",
       "What this server accepts: speed range, solver caps, image and trajectory limits, and the unit, "
       "default and range of every robot and limits field (gaitsynth.server_limits/1)",
       true, "application/json", "ServerLimits", "", {200, 304, 401}, {}},
      // closed-loop simulation in MuJoCo (docs/simulation.md) and the gait as a controller reads it
      // (docs/virtual-constraints.md); an empty body is a simulation with the default settings
      {RouteId::kCreateSimulation, "POST", "/v1/jobs/{id}/simulations", R"(/v1/jobs/([^/]+)/simulations)",
       "createSimulation",
       "Simulate the gait of a succeeded optimize job (or a sweep's `point`) in closed loop (MuJoCo): 202 with "
       "Location and the job document "
       "of a `simulation` job, whose result is gaitsynth.simulation/1; 409 when the job has no gait to simulate",
       true, "application/json", "Job", "SimulationRequest", {202, 400, 401, 404, 409, 411, 413, 415}, {}},
      {RouteId::kJobModelXml, "GET", "/v1/jobs/{id}/model.xml", R"(/v1/jobs/([^/]+)/model\.xml)", "getJobModelXml",
       "The robot a job was submitted with as a MuJoCo model (MJCF); for a simulation job the plant it ran on", true,
       "application/xml", "", "", {200, 304, 401, 404}, {}},
      {RouteId::kRobotModelXml, "GET", "/v1/robots/rabbit/model.xml", R"(/v1/robots/rabbit/model\.xml)",
       "getRobotRabbitModelXml", "The default robot and limits as a MuJoCo model (MJCF)", true, "application/xml", "",
       "", {200, 304, 401}, {}},
      {RouteId::kVirtualConstraints, "GET", "/v1/jobs/{id}/virtual-constraints", R"(/v1/jobs/([^/]+)/virtual-constraints)",
       "getJobVirtualConstraints",
       "The gait's joint references as functions of the phase variable (gaitsynth.virtual_constraints/1)", true,
       "application/json", "VirtualConstraints", "", {200, 304, 401, 404, 409}, {}},
      // design studies (server/studies.cpp, docs/studies.md)
      {RouteId::kCreateStudy, "POST", "/v1/studies", R"(/v1/studies)", "createStudy",
       "Submit a study: a base request, axes over robot or limits fields, speeds; every combination is a job of kind "
       "study_cell. 202 with Location and the study document; 400 names every bad field",
       true, "application/json", "Study", "StudyRequest", {202, 400, 401, 411, 413, 415}, {}},
      {RouteId::kGetStudy, "GET", "/v1/studies/{id}", R"(/v1/studies/([^/]+))", "getStudy",
       "A study: status, counts (queued, running, done, feasible, failed, cancelled), progress, ETA, links", true,
       "application/json", "Study", "", {200, 304, 401, 404}, {}},
      {RouteId::kDeleteStudy, "DELETE", "/v1/studies/{id}", R"(/v1/studies/([^/]+))", "deleteStudy",
       "Delete a finished study, its cells and their results", true, "", "", "", {204, 401, 404, 409}, {}},
      {RouteId::kCancelStudy, "POST", "/v1/studies/{id}/cancel", R"(/v1/studies/([^/]+)/cancel)", "cancelStudy",
       "Cancel every cell of a study that has not finished (queued ones at once, running ones within an evaluation)", true,
       "application/json", "Study", "", {202, 401, 404, 411, 413, 415}, {}},
      {RouteId::kStudyCells, "GET", "/v1/studies/{id}/cells", R"(/v1/studies/([^/]+)/cells)", "getStudyCells",
       "The cells of a study in index order, paged; format=csv: the whole table (axis values, speed, feasible, C_Γ, "
       "step length, T_ss, T_ds, limiting constraint, elapsed)",
       true, "application/json", "StudyCells", "", {200, 304, 400, 401, 404},
       {{"page_size", "integer", "cells per page, 1 to 1000 (default 100)"},
        {"page_token", "string", "next_page_token of the previous page"},
        {"format", "string", "json (default) or csv"}}},
      {RouteId::kStudyEvents, "GET", "/v1/studies/{id}/events", R"(/v1/studies/([^/]+)/events)", "getStudyEvents",
       "Server-Sent Events: `progress` events (study documents) whenever a cell changes, until an `end` event", true,
       "text/event-stream", "", "", {200, 401, 404, 429}, {}},
      {RouteId::kStudyPlot, "GET", "/v1/studies/{id}/plots/{name}.png", R"(/v1/studies/([^/]+)/plots/([^/]+)\.png)",
       "getStudyPlot",
       "A plot of a study as it stands: heatmap (C_Γ over two axes at one speed, infeasible cells in the colour of "
       "their limiting constraint and crossed), curves (C_Γ against speed, one curve per value of an axis), frontier "
       "(the highest feasible speed against an axis); the other axes at their first value",
       true, "image/png", "", "", {200, 400, 401, 404, 501},
       {{"x", "string", "heatmap: the field of the horizontal axis (default the study's first axis)"},
        {"y", "string", "heatmap: the field of the vertical axis (default the second axis)"},
        {"speed", "number", "heatmap: the speed, one of the study's (default the first)"},
        {"axis", "string", "curves and frontier: the field of the axis (default the first)"},
        {"width", "integer", "image width, px (32 to --max-image-size; default 640)"},
        {"height", "integer", "image height, px (32 to --max-image-size; default 480)"}}},
  };
  return table;
}

namespace {

// Matches one path segment against a template segment: "jobs" literally, "{id}" any non-empty
// segment, "{k}.png" any non-empty segment ending in ".png".
bool segment_matches(std::string_view tmpl, std::string_view seg) {
  const auto open = tmpl.find('{');
  if (open == std::string_view::npos) return tmpl == seg;
  const auto close = tmpl.find('}', open);
  const std::string_view prefix = tmpl.substr(0, open), suffix = tmpl.substr(close + 1);
  return seg.size() > prefix.size() + suffix.size() && seg.substr(0, prefix.size()) == prefix &&
         seg.substr(seg.size() - suffix.size()) == suffix;
}

// The same language as the route's regular expression, without std::regex on every request.
bool template_matches(std::string_view tmpl, std::string_view path) {
  if (tmpl == "/" || path == "/") return tmpl == path;
  while (true) {
    if (tmpl.empty() || path.empty()) return tmpl.empty() && path.empty();
    if (tmpl[0] != '/' || path[0] != '/') return false;
    tmpl.remove_prefix(1);
    path.remove_prefix(1);
    const auto t_end = std::min(tmpl.find('/'), tmpl.size());
    const auto p_end = std::min(path.find('/'), path.size());
    if (!segment_matches(tmpl.substr(0, t_end), path.substr(0, p_end))) return false;
    tmpl.remove_prefix(t_end);
    path.remove_prefix(p_end);
  }
}

}  // namespace

const Route* match_route(const std::string& method, const std::string& path) {
  const std::string_view m = method == "HEAD" ? std::string_view("GET") : std::string_view(method);
  for (const Route& r : routes())
    if (m == r.method && template_matches(r.path, path)) return &r;
  return nullptr;
}

std::string allowed_methods(const std::string& path) {
  std::string out;
  for (const Route& r : routes()) {
    if (!template_matches(r.path, path)) continue;
    const std::string m = r.method;
    if (out.find(m) != std::string::npos) continue;
    out += (out.empty() ? "" : ", ") + m;
    if (m == "GET") out += ", HEAD";
  }
  return out;
}

}  // namespace gaitsynth::server
