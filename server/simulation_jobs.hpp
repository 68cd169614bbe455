// Simulation jobs (docs/api.md §8): POST /v1/jobs/{id}/simulations runs the gait of a succeeded
// optimize job (or of one point of a sweep) in closed loop on MuJoCo (sim/, docs/simulation.md) as
// a job of kind `simulation`, through the same queue, progress, cancellation and storage as the
// optimizations, locally (JobManager) or on a shared store's workers (QueueWorker).
//
// The stored request is the body as sent (the settings of sim/simulation_io.hpp; for a sweep,
// `point` names the speed) plus `source_job`, the id of the job whose gait is simulated, and
// `max_time` when the body left it to the server; the worker reads the source job's stored result
// when it starts. The result is the `gaitsynth.simulation/1` report with two more fields:
// `source_job` and `gait`, the simulated gait's `gaitsynth.result/1` document, so that the
// simulation can be drawn against its plan and read on its own even after its source is deleted.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "engine/io/documents.hpp"
#include "engine/optimizer.hpp"
#include "server/job.hpp"
#include "server/job_execution.hpp"
#include "server/requests.hpp"
#include "server/simulation_settings.hpp"
#include "server/storage.hpp"

namespace gaitsynth::server {

// The gait of `source` (a job record with live status), point k of it for a sweep: 404 when its
// result is gone, 409 when it is not a succeeded optimize job or sweep with a defined gait there,
// 400 naming `point` when it is missing for a sweep, given for another job or out of range.
io::StoredGait simulation_source_gait(const JobRecord& source, Storage& storage, const std::optional<int>& point);

// Body of POST /v1/jobs/{source}/simulations: the source's gait (above, `point` from the body),
// then the settings checked (every field by name, sim/simulation_io.hpp), then this server's
// limits on half steps, simulated time and physics steps. `max_time` defaults to what the half
// steps need (four times the plan's duration, at least 60 s), capped by the limit. Throws ApiError.
JobRequest parse_simulation_request(std::string_view body, const JobRecord& source, Storage& storage,
                                    const RequestLimits& limits);

// Wall-clock seconds a simulation job may take (its physics steps at a pessimistic cost), before
// any deadline margin.
double simulation_time_budget_s(const JobRecord& record);

// Progress of a simulation: {simulated_time, half_steps_completed, half_steps_requested, elapsed_s}.
using SimulationProgressCallback = std::function<void(const nlohmann::json&)>;

// Runs a simulation job to its end, or until `cancel` fires (then the caller's stop reason decides
// the status). Never throws: a missing source, a bad stored request or a MuJoCo error is a failed
// outcome with the reason.
JobOutcome execute_simulation(const JobRecord& record, Storage& storage, const RequestLimits& limits,
                              const SimulationProgressCallback& progress, CancelToken* cancel);

// The job document's result_summary of a simulation result document.
nlohmann::json simulation_summary(const nlohmann::json& simulation_document);

// Links of a simulation job's document (source, result, animation, plots, model).
void add_simulation_links(nlohmann::json& links, const JobRecord& job, bool images);

// The plots a simulation job offers (render's simulation plot names).
const std::vector<std::string>& simulation_plot_names_offered();

}  // namespace gaitsynth::server
