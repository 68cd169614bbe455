// The settings of a simulation request (docs/api.md §8.1): the body of POST
// /v1/jobs/{id}/simulations read by sim/simulation_io.hpp, then checked against this server's
// limits. Apart from the jobs (server/simulation_jobs.hpp) so that it builds without MuJoCo or the
// storage (tests/scripts/server_fuzz.sh feeds it).
#pragma once

#include <nlohmann/json.hpp>

#include "server/requests.hpp"
#include "sim/simulation_settings.hpp"

namespace gaitsynth::server {

// Fields of a stored simulation request besides the settings: the simulated job, and for a sweep
// the index of the speed whose gait is simulated.
inline constexpr const char* kSimulationSourceField = "source_job";
inline constexpr const char* kSimulationPointField = "point";

// Physics steps of one simulation at most (max_time / timestep): about 10 s of CPU.
inline constexpr double kMaxSimulationPhysicsSteps = 1e6;

// The settings of a stored simulation request (its `source_job` and `point` set aside), the walk
// of `half_step_duration` s per half step fitting this server's limits. Throws ApiError (400
// naming the field).
sim::SimulationSettings stored_simulation_settings(const nlohmann::json& request, const RequestLimits& limits,
                                                   double half_step_duration);

}  // namespace gaitsynth::server
