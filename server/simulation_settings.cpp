#include "server/simulation_settings.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "server/problem.hpp"
#include "sim/simulation_io.hpp"

namespace gaitsynth::server {

using json = nlohmann::json;

sim::SimulationSettings stored_simulation_settings(const json& request, const RequestLimits& limits,
                                                   double half_step_duration) {
  if (!request.is_object()) throw bad_field("", std::string("must be a JSON object, got ") + request.type_name());
  json body = request;
  body.erase(kSimulationSourceField);
  body.erase(kSimulationPointField);
  sim::SimulationSettings s;
  try {
    s = sim::settings_from_json(body, sim::SimulationSettings{});
  } catch (const io::DocumentError& e) {
    throw ApiError(400, "invalid_field", e.text(), e.path());
  }
  if (s.half_steps > limits.max_simulation_half_steps)
    throw bad_field("half_steps", "must be at most " + std::to_string(limits.max_simulation_half_steps) +
                                      " on this server (--max-simulation-half-steps), got " + std::to_string(s.half_steps));
  // The walk must fit in the simulated time: four times the plan's duration leaves room for a
  // slow or disturbed walk; without a max_time in the body that much is allowed (at least the
  // settings' default), within the server's limit.
  const double needed = s.half_steps * (std::isfinite(half_step_duration) ? half_step_duration : 0);
  if (body.contains("max_time")) {
    if (s.max_time > limits.max_simulated_time_s)
      throw bad_field("max_time", "must be at most " + io::number_text(limits.max_simulated_time_s) +
                                      " s on this server (--max-simulated-time), got " + io::number_text(s.max_time));
  } else {
    s.max_time = std::min(limits.max_simulated_time_s, std::max(s.max_time, 4.0 * needed));
    if (needed > s.max_time)
      throw bad_field("half_steps", std::to_string(s.half_steps) + " half steps of this gait take " +
                                        io::number_text(needed) + " s as planned; this server simulates at most " +
                                        io::number_text(limits.max_simulated_time_s) + " s (--max-simulated-time)");
  }
  for (std::size_t i = 0; i < s.pushes.size(); ++i)
    if (s.pushes[i].time > s.max_time)
      throw bad_field(body.contains("pushes") ? "pushes[" + std::to_string(i) + "].time" : std::string("push.time"),
                      "at " + io::number_text(s.pushes[i].time) + " s is after the end of the simulation (max_time " +
                          io::number_text(s.max_time) + " s)");
  if (s.max_time / s.timestep > kMaxSimulationPhysicsSteps)
    throw bad_field("timestep", io::number_text(s.max_time) + " s at " + io::number_text(s.timestep) + " s are " +
                                    io::number_text(std::ceil(s.max_time / s.timestep)) + " physics steps; at most " +
                                    io::number_text(kMaxSimulationPhysicsSteps) + " (raise timestep or lower max_time)");
  if (s.max_time / s.sample_dt > static_cast<double>(limits.max_samples))
    throw bad_field("sample_dt", io::number_text(s.max_time) + " s every " + io::number_text(s.sample_dt) +
                                     " s are more than the " + std::to_string(limits.max_samples) +
                                     " samples this server stores (--max-samples); raise sample_dt");
  try {
    sim::validate(s);
  } catch (const io::DocumentError& e) {
    throw ApiError(400, "invalid_field", e.text(), e.path());
  }
  return s;
}

}  // namespace gaitsynth::server
