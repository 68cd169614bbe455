// Sampling a gait in time: p → the states of N half steps in the world frame with legs named a and
// b (`gaitsynth.trajectory/1`, docs/api.md §2). Not on the optimizer's hot path.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Dense>

#include "engine/gait.hpp"

namespace gaitsynth {

enum class Support { kLegA, kLegB, kDouble };

// Link order of the documents (docs/api.md §2): torso, a_femur, b_femur, a_tibia, b_tibia.
enum LinkName { kTorso = 0, kFemurA, kFemurB, kTibiaA, kTibiaB };
// Joint order of the documents (docs/api.md §2): a_hip, a_knee, b_hip, b_knee.
enum JointName { kHipA = 0, kKneeA, kHipB, kKneeB };

struct TrajectorySample {
  double t = 0;
  Support support = Support::kLegA;
  Eigen::Vector2d hip, hip_velocity, hip_acceleration;
  std::array<double, 5> angles{}, angular_velocities{}, angular_accelerations{};
  Eigen::Vector2d knee_a, knee_b, foot_a, foot_b, torso_top, com;
  std::array<double, 4> joint_angles{}, joint_rates{}, motor_torques{}, joint_torques{};
  Eigen::Vector2d reaction_a, reaction_b;
  Eigen::Matrix<double, 5, 1> q;  // paper coordinates, leg 1 = SS stance leg / DS front leg
  int half_step = 0;
};

struct Trajectory {
  double speed = 0, step_length = 0, ss_duration = 0, ds_duration = 0, criterion = 0;
  int half_steps = 0;
  Limits limits;  // the evaluator's: what the gait was planned against (drawn by the renderer)
  std::vector<TrajectorySample> samples;
};

// Each phase sampled every `dt` seconds and at both of its ends (a phase boundary appears twice).
// The evaluator's settings decide the friction law; `criterion` is the evaluator's value.
Trajectory sample_trajectory(const GaitEvaluator& evaluator, const Parameters& p, int half_steps, double dt);

}  // namespace gaitsynth
