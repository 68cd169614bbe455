#include "sim/simulation_settings.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "engine/io/documents.hpp"

namespace gaitsynth::sim {

namespace {

constexpr double kPi = std::numbers::pi;

void check_range(double v, double lo, double hi, const char* field, const char* unit = "") {
  if (!std::isfinite(v) || v < lo || v > hi)
    throw io::DocumentError(field, "must be a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]" +
                                       (*unit ? std::string(" ") + unit : std::string()));
}

}  // namespace

void validate(const SimulationSettings& s) {
  if (s.half_steps < 1 || s.half_steps > 200) throw io::DocumentError("half_steps", "must be an integer in [1, 200]");
  check_range(s.max_time, 0.01, 300, "max_time", "s");
  check_range(s.timestep, 1e-5, 0.001, "timestep", "s");
  check_range(s.ss_gains.kp, 0, 1e5, "gains.single_support.kp", "N m/rad");
  check_range(s.ss_gains.kd, 0, 1e4, "gains.single_support.kd", "N m s/rad");
  check_range(s.ds_gains.kp, 0, 1e5, "gains.double_support.kp", "N m/rad");
  check_range(s.ds_gains.kd, 0, 1e4, "gains.double_support.kd", "N m s/rad");
  const char* links[5] = {"mass_scale.torso", "mass_scale.a_femur", "mass_scale.b_femur", "mass_scale.a_tibia",
                          "mass_scale.b_tibia"};
  for (int i = 0; i < 5; ++i) check_range(s.plant.mass_scale[i], 0.1, 10, links[i]);
  check_range(s.plant.torso_mass_add, 0, 100, "torso_mass_add", "kg");
  if (s.plant.friction_coefficient >= 0 || !std::isfinite(s.plant.friction_coefficient))
    check_range(s.plant.friction_coefficient, 0.01, 10, "friction");
  check_range(s.plant.slope, -0.3, 0.3, "slope", "rad");
  check_range(s.initial_alpha_dot_error, -5, 5, "initial_alpha_dot_error", "rad/s");
  for (const Push& p : s.pushes) {
    check_range(p.impulse, -500, 500, "push.impulse", "N s");
    check_range(p.time, 0, s.max_time, "push.time", "s");
  }
  check_range(s.sample_dt, 0.001, 1, "sample_dt", "s");
  check_range(s.speed_regulation_gain, 0, 2, "speed_regulation_gain");
  check_range(s.min_hip_height, 0, 10, "min_hip_height", "m");
  check_range(s.max_torso_lean, 0.01, kPi, "max_torso_lean", "rad");
  check_range(s.max_foot_slip, 1e-4, 1, "max_foot_slip", "m");
  check_range(s.max_ss_duration_ratio, 1, 100, "max_ss_duration_ratio");
}

}  // namespace gaitsynth::sim
