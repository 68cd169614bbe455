#include "server/simulation_jobs.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>

#include "server/problem.hpp"
#include "server/simulation_settings.hpp"
#include "sim/simulation_io.hpp"

namespace gaitsynth::server {

using json = nlohmann::json;

namespace {

constexpr const char* kSourceField = kSimulationSourceField;
constexpr const char* kPointField = kSimulationPointField;  // sweeps: which speed's gait

// Half steps and durations the request's limits are checked against.
double half_step_duration_of(const io::StoredGait& gait) {
  return gait.result.ss_duration + gait.result.ds_duration;
}

io::StoredGait gait_of_document(const json& doc) {
  io::StoredGait gait = io::result_from_json(doc);
  if (!gait.result.defined) throw io::DocumentError("", "the gait is undefined (no half step exists there)");
  return gait;
}

// The gait document of a stored result: the result itself, or point k of a sweep.
const json& gait_document(const json& doc, const std::optional<int>& point) {
  if (!point) return doc;
  const json& points = doc.at("points");
  if (*point < 0 || *point >= static_cast<int>(points.size()))
    throw bad_field(kPointField, std::to_string(*point) + " does not exist; the sweep has " + std::to_string(points.size()) +
                                     " points (0 to " + std::to_string(points.size() - 1) + ")");
  return points[*point];
}

std::optional<int> point_of(const json& request) {
  if (!request.is_object() || !request.contains(kPointField)) return std::nullopt;
  const json& p = request[kPointField];
  if (!p.is_number_integer() || p.get<long long>() < 0 || p.get<long long>() > 100000)
    throw bad_field(kPointField, "must be the index of a speed of the sweep, an integer from 0");
  return static_cast<int>(p.get<long long>());
}

}  // namespace

const std::vector<std::string>& simulation_plot_names_offered() {
  static const std::vector<std::string> names = {"tracking", "limit-cycle"};
  return names;
}

io::StoredGait simulation_source_gait(const JobRecord& source, Storage& storage, const std::optional<int>& point) {
  const std::string& id = source.id;
  if (source.kind != JobKind::kOptimize && source.kind != JobKind::kSweep)
    throw ApiError(409, "not_a_gait",
                   "job " + id + " is a " + to_string(source.kind) +
                       " job; simulations run the gait of a succeeded optimize job or of a sweep's point");
  if (source.kind == JobKind::kSweep && !point)
    throw bad_field(kPointField, "required for a sweep: the index of the speed whose gait is simulated");
  if (source.kind != JobKind::kSweep && point)
    throw bad_field(kPointField, "only for sweeps; job " + id + " optimized a single speed");
  switch (source.status) {
    case JobStatus::kQueued:
    case JobStatus::kRunning:
      throw ApiError(409, "not_ready", "job " + id + " is " + to_string(source.status) +
                                           "; its gait can be simulated once it has succeeded");
    case JobStatus::kFailed:
    case JobStatus::kCancelled:
      throw ApiError(409, "no_result", "job " + id + " " + to_string(source.status) + " (" + source.error +
                                           "); it has no gait to simulate");
    case JobStatus::kSucceeded: break;
  }
  const auto stored = storage.result(id);
  if (!stored) throw not_found("job " + id + " has no stored result");
  const json doc = json::parse(stored->document, nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) throw ApiError(500, "stored_result_invalid", "the stored result is not JSON");
  const json& gait_doc = gait_document(doc, point);
  if (!gait_doc.value("defined", false))
    throw ApiError(409, "undefined_gait", "the gait of job " + id + (point ? " at point " + std::to_string(*point) : "") +
                                              " is undefined (no half step exists there); there is nothing to simulate");
  try {
    return gait_of_document(gait_doc);
  } catch (const io::DocumentError& e) {
    throw ApiError(500, "stored_result_invalid", std::string("the stored result cannot be read: ") + e.what());
  }
}

JobRequest parse_simulation_request(std::string_view body, const JobRecord& source, Storage& storage,
                                    const RequestLimits& limits) {
  // An empty body is the defaults (20 half steps of the plan as it is).
  json doc = body.empty() ? json::object() : parse_json_body(body, limits.max_json_depth);
  if (!doc.is_object()) throw bad_field("", std::string("the body must be a JSON object, got ") + doc.type_name());
  if (doc.contains(kSourceField))
    throw bad_field(kSourceField, "unknown field: the simulated job is the one in the path");
  const io::StoredGait gait = simulation_source_gait(source, storage, point_of(doc));
  const sim::SimulationSettings settings = stored_simulation_settings(doc, limits, half_step_duration_of(gait));
  // the simulated time allowed is part of the stored request, so that a worker with other limits
  // runs the same simulation
  if (!doc.contains("max_time")) doc["max_time"] = settings.max_time;
  JobRequest out;
  out.kind = JobKind::kSimulation;
  out.request = gait.request;
  doc[kSourceField] = source.id;
  out.document = std::move(doc);
  return out;
}

double simulation_time_budget_s(const JobRecord& record) {
  // About 10 µs per 1 ms physics step is measured (BM_Simulate); allow 200 µs, for a loaded
  // machine. A request that cannot be read gets the largest walk (execute_simulation reports why).
  double steps = kMaxSimulationPhysicsSteps;
  try {
    const double max_time = record.request.value("max_time", 300.0), timestep = record.request.value("timestep", 0.001);
    if (std::isfinite(max_time) && std::isfinite(timestep) && timestep > 0) steps = std::min(steps, max_time / timestep);
  } catch (const std::exception&) {
  }
  return 30.0 + 2e-4 * steps;
}

json simulation_summary(const json& doc) {
  json s = {{"walked", doc.value("walked", false)},
            {"fell", doc.value("fell", false)},
            {"verdict", doc.value("verdict", "")},
            {"half_steps_requested", doc.value("half_steps_requested", 0)},
            {"half_steps_completed", doc.value("half_steps_completed", 0)},
            {"simulated_time", doc.value("simulated_time", 0.0)},
            {"source_job", doc.value(kSourceField, "")}};
  for (const char* key : {"speed", "step_length"})
    if (doc.contains(key)) s[key] = doc[key];
  s["fall_reason"] = doc.contains("fall") && doc["fall"].is_object() ? doc["fall"].value("reason", json(nullptr))
                                                                     : json(nullptr);
  return s;
}

JobOutcome execute_simulation(const JobRecord& record, Storage& storage, const RequestLimits& limits,
                              const SimulationProgressCallback& progress, CancelToken* cancel) {
  return guarded_outcome([&](JobOutcome& out) {
    const std::string source_id = record.request.value(kSourceField, "");
    const auto stored = storage.result(source_id);
    if (!stored) {
      out.status = JobStatus::kFailed;
      out.error = "the simulated job " + source_id + " was deleted (or has no result) before the simulation ran";
      return;
    }
    const json source = gait_document(json::parse(stored->document), point_of(record.request));
    const io::StoredGait gait = gait_of_document(source);
    const sim::SimulationSettings settings = stored_simulation_settings(record.request, limits, half_step_duration_of(gait));
    const auto started = std::chrono::steady_clock::now();
    const sim::SimulationProgress on_progress = [&](double t, int completed) {
      if (progress)
        progress({{"simulated_time", t},
                  {"half_steps_completed", completed},
                  {"half_steps_requested", settings.half_steps},
                  {"elapsed_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count()}});
      return !(cancel && cancel->is_cancelled());
    };
    const sim::SimulationReport report = sim::simulate(gait, settings, on_progress);
    json doc = sim::report_to_json(report, settings);
    doc[kSourceField] = source_id;
    doc["gait"] = source;
    out.result_document = doc.dump(-1, ' ', false, json::error_handler_t::replace);
    out.summary = simulation_summary(doc);
  });
}

void add_simulation_links(json& links, const JobRecord& job, bool images) {
  const std::string self = "/v1/jobs/" + job.id;
  const std::string source = job.request.value(kSourceField, "");
  if (!source.empty()) links["source"] = "/v1/jobs/" + source;
  links["model_xml"] = self + "/model.xml";
  if (job.status != JobStatus::kSucceeded) return;
  links["result"] = self + "/result";
  if (!images) return;
  links["animation"] = self + "/animation.gif";
  json plots = json::object();
  for (const std::string& name : simulation_plot_names_offered()) plots[name] = self + "/plots/" + name + ".png";
  links["plots"] = plots;
}

}  // namespace gaitsynth::server
