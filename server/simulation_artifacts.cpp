// What the simulation routes serve (docs/api.md §8): a simulation job's animation and
// plots drawn against its plan, the MuJoCo model (MJCF) of a job's robot, and a gait's virtual
// constraints. Members of Artifacts (artifacts.hpp), derived from stored documents only and cached
// like the other artefacts.
#include <cmath>
#include <set>

#include "engine/io/virtual_constraints_io.hpp"
#include "server/artifact_bodies.hpp"
#include "server/artifacts.hpp"
#include "server/http_util.hpp"
#include "server/log.hpp"
#include "server/simulation_jobs.hpp"
#include "sim/mjcf.hpp"
#include "sim/simulation_io.hpp"

#ifdef GAITSYNTH_HAS_RENDER
#include "render/sim_render.hpp"
#endif

namespace gaitsynth::server {

using json = nlohmann::json;

namespace {

constexpr const char* kMjcfContentType = "application/xml; charset=utf-8";

void require_simulation(const JobRecord& job, const std::string& what) {
  if (job.kind != JobKind::kSimulation)
    throw not_found(what + " is drawn for simulation jobs; job " + job.id + " is a " + to_string(job.kind) +
                    " job (POST /v1/jobs/" + job.id + "/simulations makes one)");
}

// A walk that ended at once (a fall within the first sample interval) has nothing to draw.
void require_samples(const JobRecord& job, const json& simulation) {
  const json& samples = simulation.contains("samples") ? simulation["samples"] : json();
  if (!samples.is_array() || samples.size() < 2)
    throw ApiError(409, "nothing_to_draw", "simulation " + job.id + " ended after " +
                                               io::number_text(simulation.value("simulated_time", 0.0)) +
                                               " s with fewer than two samples (" + simulation.value("verdict", "") +
                                               "); there is no walk to draw");
}

// The planned gait a simulation ran, from its result document.
io::StoredGait simulated_gait(const json& simulation) {
  try {
    return io::result_from_json(simulation.at("gait"));
  } catch (const std::exception& e) {
    throw ApiError(500, "stored_result_invalid", std::string("the stored simulation has no readable gait: ") + e.what());
  }
}

// The plan over the half steps the simulation walked (one more: the one it was in when it
// stopped), sampled as finely as the simulation's samples.
json planned_trajectory(const json& simulation, const io::StoredGait& gait) {
  const int walked = simulation.value("half_steps_completed", 0);
  return io::trajectory_to_json(io::trajectory_of(gait, std::max(1, walked + 1), 0.01), gait.request.robot);
}

std::shared_ptr<const CachedBody> mjcf_body(const Robot& robot, const Limits& limits, const sim::MjcfOptions& options = {},
                                            const sim::PlantVariation& variation = {}) {
  try {
    return std::make_shared<const CachedBody>(body_of(sim::robot_mjcf(robot, limits, options, variation), kMjcfContentType));
  } catch (const std::invalid_argument& e) {
    // the robot was validated at submission: MuJoCo refusing it is the server's inconsistency
    log_event(spdlog::level::err, "internal_inconsistency", {{"where", "mjcf"}, {"what", e.what()}});
    throw ApiError(500, "internal_inconsistency", std::string("the job's robot cannot be written as MJCF: ") + e.what());
  }
}

#ifdef GAITSYNTH_HAS_RENDER
// what a simulation's images may be refused for
const std::set<std::string> kSimulationImageFields = {"width", "height"};
#endif

}  // namespace

void reject_gait_image_parameters(const QueryParams& params) {
  for (const char* name : {"half_steps", "dt", "point"})
    if (params.count(name))
      throw ApiError(400, "invalid_parameter",
                     std::string(name) + ": not used for a simulation job (it draws every simulated sample)", name);
}

std::shared_ptr<const CachedBody> Artifacts::simulation_animation(const JobRecord& job, const ImageQuery& q) {
  require_simulation(job, "this animation");
#ifdef GAITSYNTH_HAS_RENDER
  const std::string key = job.id + "/simulation-animation/" + std::to_string(q.width) + "x" + std::to_string(q.height);
  if (auto hit = cache_.get(key)) return hit;
  const render::RenderOptions options = image_options(q);
  const json doc = parse_stored(result(job)->body);
  require_samples(job, doc);
  const io::StoredGait gait = simulated_gait(doc);
  return cache_.get_or_compute(key, [&] {
    const json plan = planned_trajectory(doc, gait);
    return body_of(renders_.run([&] { return rendered([&] { return render::render_simulation_gif(doc, plan, options); }, kSimulationImageFields); }),
                      "image/gif");
  });
#else
  (void)q;
  throw ApiError(501, "render_unavailable", "this gaitsynth was built without the render layer; images are not available");
#endif
}

std::shared_ptr<const CachedBody> Artifacts::simulation_plot(const JobRecord& job, const std::string& name,
                                                             const ImageQuery& q) {
  require_simulation(job, "plot " + name);
  std::string names;
  bool known = false;
  for (const std::string& n : simulation_plot_names_offered()) {
    names += (names.empty() ? "" : ", ") + n;
    known = known || n == name;
  }
  if (!known) throw not_found("there is no plot \"" + name + "\" of a simulation; its plots are " + names);
#ifdef GAITSYNTH_HAS_RENDER
  const std::string key = job.id + "/simulation-plot/" + name + "/" + std::to_string(q.width) + "x" + std::to_string(q.height);
  if (auto hit = cache_.get(key)) return hit;
  const render::RenderOptions options = image_options(q);
  const json doc = parse_stored(result(job)->body);
  require_samples(job, doc);
  const io::StoredGait gait = simulated_gait(doc);
  return cache_.get_or_compute(key, [&] {
    const json plan = planned_trajectory(doc, gait);
    return body_of(
        renders_.run([&] { return rendered([&] { return render::render_simulation_plot_png(name, doc, plan, options); }, kSimulationImageFields); }),
        "image/png");
  });
#else
  (void)q;
  throw ApiError(501, "render_unavailable", "this gaitsynth was built without the render layer; images are not available");
#endif
}

std::shared_ptr<const CachedBody> Artifacts::virtual_constraints(const JobRecord& job) {
  if (job.kind == JobKind::kSweep)
    throw ApiError(409, "not_a_gait", "job " + job.id + " is a sweep; virtual constraints are of one gait: submit its "
                                      "speed as a job (POST /v1/jobs)");
  const std::string key = job.id + "/virtual-constraints";
  if (auto hit = cache_.get(key)) return hit;
  const json doc = parse_stored(result(job)->body);  // 409 until the job has succeeded
  io::StoredGait gait;
  if (job.kind == JobKind::kSimulation) {
    gait = simulated_gait(doc);
  } else {
    try {
      gait = io::result_from_json(doc);
    } catch (const io::DocumentError& e) {
      throw ApiError(500, "stored_result_invalid", std::string("the stored result cannot be read: ") + e.what());
    }
  }
  if (!gait.result.defined)
    throw ApiError(409, "undefined_gait", "the gait of job " + job.id + " is undefined (no half step exists there)");
  return cache_.get_or_compute(key, [&] {
    const json vc = io::virtual_constraints_to_json(io::virtual_constraints_of(gait));
    return body_of(vc.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
  });
}

std::shared_ptr<const CachedBody> Artifacts::model_xml(const JobRecord& job, const RequestLimits& limits) {
  const std::string key = job.id + "/model.xml";
  if (auto hit = cache_.get(key)) return hit;
  if (job.kind != JobKind::kSimulation) {
    // the stored request was validated at submission: the robot and limits it ran with
    const JobRequest request = job_request_from_json(job.request, job.kind, limits);
    auto body = mjcf_body(request.request.robot, request.request.limits);
    cache_.put(key, body);
    return body;
  }
  // a simulation: the plant it ran on, the source job's robot with the simulation's variations
  const std::string source_id = job.request.value("source_job", "");
  const auto source = storage_.job(source_id);
  if (!source) throw not_found("the simulated job " + source_id + " was deleted; its robot is gone with it");
  const JobRequest request = job_request_from_json(source->request, source->kind, worker_limits());
  const sim::SimulationSettings settings = stored_simulation_settings(job.request, worker_limits(), 0);
  sim::MjcfOptions options;
  options.timestep = settings.timestep;
  auto body = mjcf_body(request.request.robot, request.request.limits, options, settings.plant);
  cache_.put(key, body);
  return body;
}

std::shared_ptr<const CachedBody> Artifacts::rabbit_model_xml() {
  static const std::shared_ptr<const CachedBody> body = mjcf_body(rabbit(), default_limits());
  return body;
}

}  // namespace gaitsynth::server
