// The settings of a closed-loop simulation (docs/simulation.md): controller gains, the plant's
// variations, pushes, what counts as a fall. Apart from the simulation itself (sim/simulate.hpp),
// so that reading and checking a request needs no MuJoCo.
#pragma once

#include <vector>

#include "sim/mjcf.hpp"

namespace gaitsynth::sim {

// Single support: gains of the linearizing (computed-torque) law on the controller's nominal model,
// the error e of every joint obeys ë + kd ė + kp e = 0 when the model is right (1/s², 1/s).
// Double support: joint PD gains around the planned torques (N m/rad, N m s/rad).
struct Gains {
  double kp = 0, kd = 0;
};

struct Push {
  double impulse = 0;  // N s, horizontal (+x forward) at the hip
  double time = 0;     // s
};

struct SimulationSettings {
  int half_steps = 20;
  double max_time = 60;      // s of simulated time
  double timestep = 0.001;   // s
  Gains ss_gains{10000, 200};
  Gains ds_gains{400, 40};
  // double support by the linearizing law on α and the front leg (true) or joint PD around the
  // planned torques (false; ds_gains then in N m/rad, N m s/rad)
  bool ds_computed_torque = true;
  // double support lasts what the touch-down state needs to keep the plan's α̈ at its ends
  // (double_support_duration, sim/simulate.hpp; true) or the planned duration (false)
  bool adapt_ds_duration = true;
  // Event-based speed regulation: after each half step the DS lift-off α̇ target moves by this
  // times the relative speed error of the half step (integral action; 0, the default, turns it off:
  // measured here, it destabilized the walk at gains 0.5 and 1).
  double speed_regulation_gain = 0;
  PlantVariation plant;
  double initial_alpha_dot_error = 0;  // rad/s added to the gait's initial α̇
  std::vector<Push> pushes;
  double sample_dt = 0.01;  // s between stored samples
  bool open_loop = false;   // planned torques against time only (a consistency check of plan and plant)
  // what counts as a fall
  double min_hip_height = 0.5;   // m
  double max_torso_lean = 0.8;   // rad from upright
  double max_foot_slip = 0.02;   // m a supporting foot may slide
  double max_ss_duration_ratio = 3;  // a single support this many times the plan's: stalled
};

// Throws io::DocumentError naming the field when a setting is out of range.
void validate(const SimulationSettings& settings);

}  // namespace gaitsynth::sim
