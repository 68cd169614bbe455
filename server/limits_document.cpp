#include "server/limits_document.hpp"

#include <algorithm>

#include "engine/io/documents.hpp"

namespace gaitsynth::server {

using json = nlohmann::json;

json limits_document(const RequestLimits& limits) {
  // the solver's own ranges (engine/io) narrowed by the server's caps
  return {{"schema", kServerLimitsSchema},
          {"speed", {{"min", limits.min_speed}, {"max", limits.max_speed}, {"unit", "m/s"}}},
          {"sweep_speeds", {{"min", 1}, {"max", limits.max_sweep_speeds}}},
          {"solver",
           {{"multistart", {{"min", 0}, {"max", limits.max_multistart}}},
            {"max_iterations", {{"min", 1}, {"max", limits.max_iterations}}},
            {"time_limit_s",
             {{"min", 0.01},
              {"max", limits.max_time_limit_s},
              {"default", std::min(limits.default_time_limit_s, limits.max_time_limit_s)},
              {"unit", "s"}}}}},
          {"trajectory",
           {{"half_steps", {{"min", 1}, {"max", limits.max_half_steps}}},
            {"dt", {{"min", limits.min_dt}, {"max", limits.max_dt}, {"unit", "s"}}},
            {"max_samples", limits.max_samples}}},
          {"images",
           {{"size", {{"min", 32}, {"max", limits.max_image_size}, {"unit", "px"}}},
            {"gif_half_steps", {{"min", 1}, {"max", limits.max_gif_half_steps}}}}},
          {"page_size", {{"min", 1}, {"max", limits.max_page_size}}},
          {"simulation",
           {{"half_steps", {{"min", 1}, {"max", limits.max_simulation_half_steps}}},
            {"max_time", {{"min", 0.01}, {"max", limits.max_simulated_time_s}, {"unit", "s"}}}}},
          {"torque_template", {{"default", io::default_torque_template_json()}, {"unit", {"rad/s", "N m"}}}},
          {"fields", io::field_table_json()}};
}

}  // namespace gaitsynth::server
