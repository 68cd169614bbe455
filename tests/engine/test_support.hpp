// Shared fixtures of the engine tests: the default request, the feasible optimum at 0.3 m/s
// (computed once per test binary, about 1 s), and a few independent helpers written from the
// conventions of docs/method.md §2 rather than from the engine's code.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <random>

#include <Eigen/Dense>

#include "engine/gait.hpp"
#include "engine/initial_guess.hpp"
#include "engine/optimizer.hpp"
#include "engine/robot.hpp"
#include "engine/trajectory.hpp"

namespace gaitsynth::test {

constexpr double kPi = std::numbers::pi;

inline OptimizeRequest default_request(double speed = 0.3) { return rabbit_request(speed); }

// The feasible optimum at 0.3 m/s, once per binary (a function-local static).
inline const OptimizeResult& feasible_optimum() {
  static const OptimizeResult result = optimize(default_request(0.3));
  return result;
}

inline EvaluationSettings settings_with(int ss_intervals, int ds_intervals, double friction_smoothing,
                                        double speed = 0.3) {
  EvaluationSettings s;
  s.speed = speed;
  s.ss_intervals = ss_intervals;
  s.ds_intervals = ds_intervals;
  s.friction_smoothing = friction_smoothing;
  return s;
}

// Difference of two angles, wrapped to (−π, π].
inline double angle_difference(double a, double b) {
  return std::remainder(a - b, 2 * kPi);
}

// Typical size of each of the 18 parameters (the engine's parameter table), for perturbations and
// finite-difference steps.
inline const Parameters& parameter_scale() {
  static const Parameters s = parameter_scales();
  return s;
}

inline Parameters perturbed(const Parameters& p, double size, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Parameters q = p;
  for (int i = 0; i < kParameterCount; ++i) q[i] += size * parameter_scale()[i] * n(rng);
  return q;
}

// --- world-frame mechanics of a trajectory sample, from the definitions of docs/method.md §2 only ------------
// (links: torso hip→top, femur hip→knee, tibia knee→foot; `com` from the proximal joint)
struct SampleMechanics {
  Eigen::Vector2d link_com[5];      // link order of docs/api.md §2: torso, a_femur, b_femur, a_tibia, b_tibia
  Eigen::Vector2d link_com_velocity[5];
  Eigen::Vector2d knee_velocity[2];  // a, b
  Eigen::Vector2d foot[2], foot_velocity[2], foot_acceleration[2];
  Eigen::Vector2d com;
  double kinetic_links = 0, kinetic_rotors = 0, potential = 0;
};

inline Eigen::Vector2d u(double a) { return {std::cos(a), std::sin(a)}; }
inline Eigen::Vector2d u_perp(double a) { return {-std::sin(a), std::cos(a)}; }

inline SampleMechanics sample_mechanics(const Robot& r, const TrajectorySample& s) {
  SampleMechanics out;
  const LinkParameters* link[5] = {&r.torso, &r.femur, &r.femur, &r.tibia, &r.tibia};
  const auto& phi = s.angles;
  const auto& w = s.angular_velocities;
  const auto& e = s.angular_accelerations;
  // torso and femurs hang from the hip
  for (int i : {kTorso, kFemurA, kFemurB}) {
    out.link_com[i] = s.hip + link[i]->com * u(phi[i]);
    out.link_com_velocity[i] = s.hip_velocity + link[i]->com * w[i] * u_perp(phi[i]);
  }
  const int femur[2] = {kFemurA, kFemurB}, tibia[2] = {kTibiaA, kTibiaB};
  for (int leg = 0; leg < 2; ++leg) {
    const int f = femur[leg], t = tibia[leg];
    const Eigen::Vector2d knee = s.hip + r.femur.length * u(phi[f]);
    const Eigen::Vector2d knee_v = s.hip_velocity + r.femur.length * w[f] * u_perp(phi[f]);
    const Eigen::Vector2d knee_a = s.hip_acceleration + r.femur.length * (e[f] * u_perp(phi[f]) - w[f] * w[f] * u(phi[f]));
    out.knee_velocity[leg] = knee_v;
    out.link_com[t] = knee + r.tibia.com * u(phi[t]);
    out.link_com_velocity[t] = knee_v + r.tibia.com * w[t] * u_perp(phi[t]);
    out.foot[leg] = knee + r.tibia.length * u(phi[t]);
    out.foot_velocity[leg] = knee_v + r.tibia.length * w[t] * u_perp(phi[t]);
    out.foot_acceleration[leg] = knee_a + r.tibia.length * (e[t] * u_perp(phi[t]) - w[t] * w[t] * u(phi[t]));
  }
  double mass = 0;
  out.com.setZero();
  for (int i = 0; i < 5; ++i) {
    const LinkParameters& L = *link[i];
    mass += L.mass;
    out.com += L.mass * out.link_com[i];
    out.kinetic_links += 0.5 * L.mass * out.link_com_velocity[i].squaredNorm() + 0.5 * L.inertia * w[i] * w[i];
    out.potential += L.mass * r.gravity * out.link_com[i].y();
  }
  out.com /= mass;
  for (double rate : s.joint_rates) out.kinetic_rotors += 0.5 * r.rotor_inertia * rate * rate;
  return out;
}

}  // namespace gaitsynth::test
