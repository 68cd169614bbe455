#include "server/openapi.hpp"

#include <cctype>

#include "engine/io/documents.hpp"
#include "engine/io/study_document.hpp"
#include "engine/io/virtual_constraints_io.hpp"
#include "server/limits_document.hpp"
#include "server/problem.hpp"
#include "server/routes.hpp"
#include "sim/simulation_io.hpp"

namespace gaitsynth::server {

using json = nlohmann::json;

namespace {

json ref(const std::string& name) { return {{"$ref", "#/components/schemas/" + name}}; }

json nullable(json schema) { return {{"oneOf", json::array({std::move(schema), {{"type", "null"}}})}}; }

json schemas(const ServerConfig& config) {
  const RequestLimits& l = config.limits;
  json s;
  s["Problem"] = {
      {"type", "object"},
      {"description", "RFC 9457 problem details; `field` names the offending value (body path or query parameter)"},
      {"required", {"type", "title", "status", "detail", "code"}},
      {"properties",
       {{"type", {{"type", "string"}}},
        {"title", {{"type", "string"}}},
        {"status", {{"type", "integer"}}},
        {"detail", {{"type", "string"}}},
        {"code", {{"type", "string"}, {"description", "machine-readable reason, e.g. invalid_field, queue_full"}}},
        {"field", {{"type", "string"}, {"examples", {"speed", "robot.links.torso.mass", "half_steps"}}}},
        {"instance", {{"type", "string"}}}}}};
  s["Health"] = {{"type", "object"},
                 {"required", {"status"}},
                 {"properties",
                  {{"status", {{"type", "string"}, {"enum", {"ok", "stopping", "store_error"}}}},
                   {"store",
                    {{"type", "object"},
                     {"description", "the job store: status ok, or error with what failed (then /healthz answers 503)"},
                     {"properties",
                      {{"status", {{"type", "string"}, {"enum", {"ok", "error"}}}}, {"error", {{"type", "string"}}}}}}},
                   {"version", {{"type", "string"}}},
                   {"schema_version", {{"type", "integer"}}},
                   {"workers", {{"type", "integer"}}},
                   {"busy_workers", {{"type", "integer"}}},
                   {"queue_length", {{"type", "integer"}, {"description", "single jobs waiting (at most queue_capacity)"}}},
                   {"study_cells_waiting", {{"type", "integer"}, {"description", "study cells waiting behind the single jobs"}}},
                   {"queue_capacity", {{"type", "integer"}}},
                   {"images", {{"type", "boolean"}}}}}};
  s["ServerLimits"] = {
      {"type", "object"},
      {"description", "gaitsynth.server_limits/1: the server's caps ({min, max[, default, unit]} each) and every robot "
                      "and limits field with its unit, default and range"},
      {"required", {"schema", "speed", "solver", "fields"}},
      {"properties",
       {{"schema", {{"const", kServerLimitsSchema}}},
        {"speed", {{"type", "object"}}},
        {"sweep_speeds", {{"type", "object"}}},
        {"solver", {{"type", "object"}}},
        {"trajectory", {{"type", "object"}}},
        {"images", {{"type", "object"}}},
        {"page_size", {{"type", "object"}}},
        {"torque_template", {{"type", "object"}}},
        {"fields",
         {{"type", "array"},
          {"items",
           {{"type", "object"},
            {"properties",
             {{"document", {{"type", "string"}, {"enum", {"robot", "limits"}}}},
              {"path", {{"type", "string"}}},
              {"unit", {{"type", "string"}}},
              {"default", {{"type", "number"}}},
              {"min", {{"type", "number"}}},
              {"max", {{"type", "number"}}},
              {"description", {{"type", "string"}}}}}}}}}}}};
  s["Robot"] = {{"type", "object"},
                {"description", "gaitsynth.robot/1 (docs/api.md §1); in a request, the fields given override RABBIT's"},
                {"properties",
                 {{"schema", {{"const", io::kRobotSchema}}},
                  {"name", {{"type", "string"}}},
                  {"gravity", {{"type", "number"}}},
                  {"links", {{"type", "object"}}},
                  {"rotor_inertia", {{"type", "number"}}},
                  {"friction", {{"type", "object"}}}}},
                {"additionalProperties", false}};
  s["Limits"] = {{"type", "object"},
                 {"description", "gaitsynth.limits/1; the fields given override the defaults (docs/method.md §3)"},
                 {"properties",
                  {{"schema", {{"const", io::kLimitsSchema}}},
                   {"torque_template", {{"type", "array"}, {"items", {{"type", "array"}, {"items", {{"type", "number"}}}}}}},
                   {"max_joint_rate", {{"type", "number"}}},
                   {"friction_coefficient", {{"type", "number"}}},
                   {"min_normal_force", {{"type", "number"}}},
                   {"swing_clearance", {{"type", "number"}}},
                   {"joint_stops", {{"type", "object"}}},
                   {"leg_reach_margin", {{"type", "number"}}},
                   {"min_alpha_rate", {{"type", "number"}}}}},
                 {"additionalProperties", false}};
  s["RobotImport"] = {
      {"type", "object"},
      {"description", "POST /v1/robots/import (docs/urdf.md): the robot, the limits the URDF gives, and what was "
                      "read, assumed and ignored"},
      {"required", {"robot", "report"}},
      {"properties",
       {{"robot", ref("Robot")},
        {"limits", ref("Limits")},
        {"report",
         {{"type", "object"},
          {"properties",
           {{"read", {{"type", "array"}, {"items", {{"type", "string"}}}}},
            {"assumed", {{"type", "array"}, {"items", {{"type", "string"}}}}},
            {"ignored", {{"type", "array"}, {"items", {{"type", "string"}}}}}}}}}}},
      {"additionalProperties", false}};
  s["SolverOptions"] = {
      {"type", "object"},
      {"properties",
       {{"algorithm", {{"type", "string"}, {"enum", {"slsqp", "auglag"}}}},
        {"max_iterations", {{"type", "integer"}, {"minimum", 1}, {"maximum", l.max_iterations}}},
        {"time_limit_s",
         {{"type", "number"},
          {"minimum", 0.01},
          {"maximum", l.max_time_limit_s},
          {"default", l.default_time_limit_s},
          {"description", "wall-clock limit of one optimization (a sweep runs one per speed)"}}},
        {"multistart", {{"type", "integer"}, {"minimum", 0}, {"maximum", l.max_multistart}}},
        {"seed", {{"type", "integer"}, {"minimum", 0}}},
        {"friction_smoothing", {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 1}, {"maxItems", 8}}},
        {"ss_intervals", {{"type", "integer"}, {"minimum", 8}, {"maximum", 128}}},
        {"ds_intervals", {{"type", "integer"}, {"minimum", 4}, {"maximum", 64}}}}},
      {"additionalProperties", false}};
  const json common = {{"robot", ref("Robot")},
                       {"coulomb_friction", {{"type", "boolean"}, {"default", true}}},
                       {"limits", ref("Limits")},
                       {"solver", ref("SolverOptions")},
                       {"warm_start",
                        {{"type", "string"},
                         {"pattern", "^[0-9a-f]{32}$"},
                         {"description", "id of a succeeded single-speed job whose gait starts the search"}}}};
  json job_props = common;
  job_props["speed"] = {{"type", "number"}, {"minimum", l.min_speed}, {"maximum", l.max_speed}, {"description", "m/s"}};
  s["JobRequest"] = {{"type", "object"}, {"required", {"speed"}}, {"properties", job_props}, {"additionalProperties", false}};
  json sweep_props = common;
  sweep_props["speeds"] = {{"type", "array"},
                           {"items", {{"type", "number"}, {"minimum", l.min_speed}, {"maximum", l.max_speed}}},
                           {"minItems", 1},
                           {"maxItems", l.max_sweep_speeds},
                           {"description", "m/s, strictly increasing"}};
  s["SweepRequest"] = {{"type", "object"}, {"required", {"speeds"}}, {"properties", sweep_props}, {"additionalProperties", false}};
  json sweep_point = {{"type", "object"},
                     {"properties",
                      {{"speed", {{"type", "number"}}}, {"criterion", nullable({{"type", "number"}})}, {"feasible", {{"type", "boolean"}}}}}};
  json sweep_points = {{"type", "array"}, {"description", "sweeps: every speed, null until solved"}, {"items", nullable(sweep_point)}};
  s["Progress"] = {{"type", "object"},
                   {"properties",
                    {{"level", {{"type", "integer"}, {"description", "4 while reaching the defined region, 5 on the full problem"}}},
                     {"iteration", {{"type", "integer"}}},
                     {"criterion", nullable({{"type", "number"}})},
                     {"max_violation", nullable({{"type", "number"}})},
                     {"evaluations", {{"type", "integer"}}},
                     {"elapsed_s", {{"type", "number"}}},
                     {"solver_elapsed_s", {{"type", "number"}}},
                     {"start", {{"type", "integer"}}},
                     {"point", {{"type", "integer"}, {"description", "sweeps: index of the speed under way, increasing speed order"}}},
                     {"points", sweep_points},
                     {"simulated_time", {{"type", "number"}, {"description", "simulations: simulated seconds so far"}}},
                     {"half_steps_completed", {{"type", "integer"}, {"description", "simulations"}}},
                     {"half_steps_requested", {{"type", "integer"}, {"description", "simulations"}}}}}};
  s["Job"] = {{"type", "object"},
              {"required", {"id", "kind", "status", "request", "created_at", "links"}},
              {"properties",
               {{"id", {{"type", "string"}, {"pattern", "^[0-9a-f]{32}$"}}},
                {"kind", {{"type", "string"}, {"enum", {"optimize", "sweep", "simulation", "study_cell"}}}},
                {"status", {{"type", "string"}, {"enum", {"queued", "running", "succeeded", "failed", "cancelled"}}}},
                {"request", {{"type", "object"}}},
                {"created_at", {{"type", "string"}, {"format", "date-time"}}},
                {"started_at", nullable({{"type", "string"}, {"format", "date-time"}})},
                {"finished_at", nullable({{"type", "string"}, {"format", "date-time"}})},
                {"attempts", {{"type", "integer"}}},
                {"cancel_requested", {{"type", "boolean"}}},
                {"progress", nullable(ref("Progress"))},
                {"error", nullable({{"type", "string"}})},
                {"result_summary", nullable({{"type", "object"}})},
                {"links", {{"type", "object"}, {"additionalProperties", {{"oneOf", {{{"type", "string"}}, {{"type", "object"}}}}}}}}}}};
  s["JobList"] = {{"type", "object"},
                  {"required", {"jobs"}},
                  {"properties", {{"jobs", {{"type", "array"}, {"items", ref("Job")}}}, {"next_page_token", {{"type", "string"}}}}}};
  s["Result"] = {{"type", "object"},
                 {"description", "gaitsynth.result/1 (single speed) or gaitsynth.sweep/1 (sweep), docs/api.md §1"},
                 {"required", {"schema"}},
                 {"properties", {{"schema", {{"type", "string"}, {"enum", {io::kResultSchema, io::kSweepSchema, sim::kSimulationSchema}}}}}}};
  s["SimulationRequest"] = {
      {"type", "object"},
      {"description", "Settings of a closed-loop simulation (docs/simulation.md); every field optional, an empty body is "
                      "20 half steps of the plan as it is. Unknown fields, NaN and out-of-range values are 400 naming "
                      "the field."},
      {"properties",
       {{"half_steps", {{"type", "integer"}, {"minimum", 1}, {"maximum", l.max_simulation_half_steps}, {"default", 20}}},
        {"point", {{"type", "integer"}, {"minimum", 0}, {"description", "sweeps only (required there): the index of the speed"}}},
        {"max_time",
         {{"type", "number"},
          {"minimum", 0.01},
          {"maximum", l.max_simulated_time_s},
          {"description", "s of simulated time; default four times the planned duration (at least 60 s), capped"}}},
        {"timestep", {{"type", "number"}, {"minimum", 1e-5}, {"maximum", 0.001}, {"description", "s"}}},
        {"gains", {{"type", "object"}, {"description", "single_support / double_support: {kp, kd}"}}},
        {"mass_scale", {{"oneOf", {{{"type", "number"}}, {{"type", "object"}}}},
                        {"description", "every link's mass and inertia times this, or per link (torso, a_femur, ...)"}}},
        {"torso_mass_add", {{"type", "number"}, {"minimum", 0}, {"maximum", 100}, {"description", "kg at the torso's CoM"}}},
        {"friction", nullable({{"type", "number"}, {"minimum", 0.01}, {"maximum", 10}})},
        {"slope", {{"type", "number"}, {"minimum", -0.3}, {"maximum", 0.3}, {"description", "rad, uphill positive"}}},
        {"initial_alpha_dot_error", {{"type", "number"}, {"minimum", -5}, {"maximum", 5}, {"description", "rad/s"}}},
        {"push",
         {{"type", "object"},
          {"description", "horizontal push at the hip: impulse N s (+ forward) at time s"},
          {"required", {"impulse", "time"}},
          {"properties", {{"impulse", {{"type", "number"}}}, {"time", {{"type", "number"}}}}}}},
        {"pushes", {{"type", "array"}, {"maxItems", 16}, {"items", {{"type", "object"}}}}},
        {"sample_dt", {{"type", "number"}, {"minimum", 0.001}, {"maximum", 1}}},
        {"speed_regulation_gain", {{"type", "number"}, {"minimum", 0}, {"maximum", 2}}},
        {"double_support_control", {{"type", "string"}, {"enum", {"computed_torque", "pd"}}}},
        {"double_support_duration",
         {{"type", "string"},
          {"enum", {"adapted", "planned"}},
          {"description", "adapted: what the touch-down state needs to keep the plan's alpha acceleration; planned: the plan's"}}},
        {"fall", {{"type", "object"}, {"description", "min_hip_height, max_torso_lean, max_foot_slip, max_ss_duration_ratio"}}}}},
      {"additionalProperties", false}};
  s["VirtualConstraints"] = {
      {"type", "object"},
      {"description", "gaitsynth.virtual_constraints/1 (docs/virtual-constraints.md): per phase, each joint's polynomial in "
                      "the phase variable (power series in s and in alpha, Bezier), the alpha range, and tables of "
                      "alpha_dot and the feed-forward motor torques"},
      {"required", {"schema", "single_support", "double_support"}},
      {"properties",
       {{"schema", {{"const", io::kVirtualConstraintsSchema}}},
        {"single_support", {{"type", "object"}}},
        {"double_support", {{"type", "object"}}}}}};
  s["Trajectory"] = {{"type", "object"},
                     {"description", "gaitsynth.trajectory/1, docs/api.md §1"},
                     {"required", {"schema", "samples"}},
                     {"properties", {{"schema", {{"const", io::kTrajectorySchema}}}, {"samples", {{"type", "array"}}}}}};
  // design studies (docs/studies.md)
  const json values = {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 1}};
  const json range = {{"type", "object"},
                      {"required", {"from", "to", "steps"}},
                      {"properties", {{"from", {{"type", "number"}}}, {"to", {{"type", "number"}}}, {"steps", {{"type", "integer"}, {"minimum", 1}}}}}};
  json axis_props = {{"field", {{"type", "string"}, {"description", "robot.<field> or limits.<field>, e.g. robot.links.torso.mass, limits.torque_template[0][1]"}}},
                     {"values", values},
                     {"from", {{"type", "number"}}},
                     {"to", {{"type", "number"}}},
                     {"steps", {{"type", "integer"}, {"minimum", 1}}}};
  s["StudyRequest"] = {
      {"type", "object"},
      {"required", {"axes", "speeds"}},
      {"description", "at most --max-study-cells cells (the product of the axes' sizes and the speeds)"},
      {"properties",
       {{"schema", {{"const", io::kStudySchema}}},
        {"name", {{"type", "string"}}},
        {"base", {{"type", "object"}, {"properties", {{"robot", ref("Robot")}, {"limits", {{"type", "object"}}}, {"coulomb_friction", {{"type", "boolean"}}}, {"solver", {{"type", "object"}}}}}, {"additionalProperties", false}}},
        {"axes", {{"type", "array"}, {"items", {{"type", "object"}, {"required", {"field"}}, {"properties", axis_props}, {"additionalProperties", false}}}}},
        {"speeds", {{"oneOf", {values, range}}, {"description", "m/s, strictly increasing"}}}}},
      {"additionalProperties", false}};
  const json count = {{"type", "integer"}};
  s["Study"] = {{"type", "object"},
                {"required", {"id", "status", "cells", "counts", "progress", "links"}},
                {"properties",
                 {{"id", {{"type", "string"}, {"pattern", "^[0-9a-f]{32}$"}}},
                  {"status", {{"type", "string"}, {"enum", {"queued", "running", "succeeded", "cancelled"}}}},
                  {"cells", count},
                  {"axes", {{"type", "array"}}},
                  {"speeds", {{"type", "array"}, {"items", {{"type", "number"}}}}},
                  {"counts", {{"type", "object"}, {"properties", {{"queued", count}, {"running", count}, {"done", count}, {"feasible", count}, {"failed", count}, {"cancelled", count}}}}},
                  {"progress", {{"type", "number"}, {"minimum", 0}, {"maximum", 1}}},
                  {"eta_s", nullable({{"type", "number"}})},
                  {"links", {{"type", "object"}}}}}};
  s["StudyCells"] = {{"type", "object"},
                     {"required", {"cells"}},
                     {"properties", {{"cells", {{"type", "array"}, {"items", {{"type", "object"}}}}}, {"next_page_token", {{"type", "string"}}}}}};
  return s;
}

json path_parameters(const std::string& path) {
  json params = json::array();
  if (path.find("{id}") != std::string::npos)
    params.push_back({{"name", "id"}, {"in", "path"}, {"required", true}, {"schema", {{"type", "string"}, {"pattern", "^[0-9a-f]{32}$"}}}});
  if (path.find("{k}") != std::string::npos)
    params.push_back({{"name", "k"}, {"in", "path"}, {"required", true}, {"description", "sample index, from 0"},
                      {"schema", {{"type", "integer"}, {"minimum", 0}}}});
  if (path.find("{name}") != std::string::npos)
    params.push_back({{"name", "name"}, {"in", "path"}, {"required", true},
                      {"schema", {{"type", "string"}, {"enum", path.rfind("/v1/studies", 0) == 0
                                                                   ? json::array({"heatmap", "curves", "frontier"})
                                                                   : json::array({"torque-velocity", "normal-forces", "joints", "alpha", "torque-time", "criterion-speed", "tracking", "limit-cycle"})}}}});
  return params;
}

json response(const Route& r, int status) {
  json resp = {{"description", status_reason(status)}};
  const json retry = {{"Retry-After", {{"description", "seconds to wait", "type"}, {"schema", {{"type", "integer"}}}}}};
  if (status == 200 || status == 202) {
    json media = json::object();
    if (*r.schema) media["schema"] = ref(r.schema);
    resp["content"][r.media_type] = media;
    if (r.id == RouteId::kTrajectory) resp["content"]["text/csv"] = json::object();
    if (status == 202) resp["headers"]["Location"] = {{"description", "the job's URL"}, {"schema", {{"type", "string"}}}};
    if (r.method == std::string("GET") && r.id != RouteId::kEvents && r.id != RouteId::kMetrics && r.id != RouteId::kHealth)
      resp["headers"]["ETag"] = {{"description", "strong entity tag; send it back in If-None-Match for a 304"},
                                 {"schema", {{"type", "string"}}}};
  } else if (status >= 400) {
    resp["content"][kProblemContentType]["schema"] = ref("Problem");
    if (status == 429 || status == 503)
      resp["headers"]["Retry-After"] = {{"description", "seconds to wait before retrying"}, {"schema", {{"type", "integer"}}}};
    if (status == 405) resp["headers"]["Allow"] = {{"schema", {{"type", "string"}}}};
  }
  return resp;
}

}  // namespace

json openapi_document(const ServerConfig& config) {
  json doc;
  doc["openapi"] = "3.1.0";
  doc["info"] = {{"title", "gaitsynth"},
                 {"version", "1"},
                 {"description",
                  "Optimal impactless walking gaits for a five-link planar biped (docs/api.md §4). Jobs run on a worker pool; "
                  "errors are application/problem+json naming the field. Every route also answers 405 (with Allow) to "
                  "a wrong method, 500 and 503 (with Retry-After) when overloaded. When the server has a token, the "
                  "routes marked with bearer security require `Authorization: Bearer <token>`."}};
  doc["paths"] = json::object();
  for (const Route& r : routes()) {
    std::string method = r.method;
    for (char& c : method) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    json op = {{"operationId", r.operation_id}, {"summary", r.summary}};
    json params = path_parameters(r.path);
    for (const QueryParameter& q : r.query)
      params.push_back({{"name", q.name}, {"in", "query"}, {"required", false}, {"description", q.description},
                        {"schema", {{"type", q.type}}}});
    if (!params.empty()) op["parameters"] = params;
    if (*r.request_schema)
      op["requestBody"] = {{"required", true}, {"content", {{"application/json", {{"schema", ref(r.request_schema)}}}}}};
    if (r.id == RouteId::kImportRobot) {
      const json urdf = {{"schema", {{"type", "string"}, {"description", "a URDF (docs/urdf.md), at most 1 MiB"}}}};
      op["requestBody"] = {{"required", true}, {"content", {{"application/xml", urdf}, {"text/xml", urdf}}}};
    }
    json responses = json::object();
    std::vector<int> statuses = r.statuses;
    statuses.push_back(405);
    statuses.push_back(500);
    statuses.push_back(503);
    for (int st : statuses) responses[std::to_string(st)] = response(r, st);
    op["responses"] = responses;
    op["security"] = r.needs_token ? json::array({{{"bearer", json::array()}}, json::object()}) : json::array();
    doc["paths"][r.path][method] = op;
  }
  doc["components"]["schemas"] = schemas(config);
  doc["components"]["securitySchemes"]["bearer"] = {{"type", "http"}, {"scheme", "bearer"}};
  return doc;
}

}  // namespace gaitsynth::server
