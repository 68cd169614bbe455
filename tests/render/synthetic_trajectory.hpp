// A synthetic but kinematically plausible `gaitsynth.trajectory/1` document for the render tests
// and benchmarks: a five-link walker with RABBIT's link lengths, feet planted one step length
// apart, knees from the leg's inverse geometry (bent forward), the swing foot on an arc above
// the clearance parabola, SS on leg a for even half steps and b for odd ones, each phase sampled
// at a uniform dt and at both of its ends (so a phase boundary appears twice, docs/api.md §2).
// Derivatives are finite differences; torques and reactions are smooth made-up values inside the
// default limits, which the document carries as its "limits". Nothing here comes from the engine:
// the renderer only needs the document.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace gaitsynth::render::testing {

struct SyntheticGait {
  double step_length = 0.3;     // m
  double single_support = 0.5;  // s
  double double_support = 0.1;  // s
  int half_steps = 2;
  double dt = 0.005;           // s
  double hip_height = 0.74;    // m
  double torso_lean = 0.06;    // rad, forward
  double swing_height = 0.08;  // m, apex of the swing foot
};

struct SyntheticPose {
  std::array<double, 2> hip, top, com;
  std::array<std::array<double, 2>, 2> knee, foot;  // per leg a, b
  std::array<double, 5> angle;                      // torso, a_femur, b_femur, a_tibia, b_tibia
};

inline constexpr double kThigh = 0.4, kShank = 0.4, kTorso = 0.625;
inline constexpr double kTorsoMass = 12, kFemurMass = 6.8, kTibiaMass = 3.2;

// The pose at time tau into half step k (phase 0 = SS, 1 = DS).
inline SyntheticPose synthetic_pose(const SyntheticGait& g, int k, int phase, double tau) {
  const double d = g.step_length, T = g.single_support + g.double_support, v = d / T;
  const int stance = k % 2;  // leg index standing in SS
  const int swing = 1 - stance;
  const double xs = k * d;
  SyntheticPose p{};
  p.hip = {xs - 0.2 * d + v * tau, g.hip_height + 0.01 * std::cos(2 * M_PI * tau / T)};
  p.foot[stance] = {xs, 0.0};
  if (phase == 0) {
    const double u = tau / g.single_support, s = 0.5 - 0.5 * std::cos(M_PI * u);
    const double x = xs - d + 2 * d * s;
    p.foot[swing] = {x, g.swing_height * (1 - (x - xs) * (x - xs) / (d * d))};
  } else {
    p.foot[swing] = {xs + d, 0.0};
  }
  const double lean = M_PI / 2 - g.torso_lean;
  p.top = {p.hip[0] + kTorso * std::cos(lean), p.hip[1] + kTorso * std::sin(lean)};
  p.angle[0] = lean;
  for (int leg = 0; leg < 2; ++leg) {
    // inverse geometry, knee on the +x side of the hip-foot line
    const double dx = p.foot[leg][0] - p.hip[0], dy = p.foot[leg][1] - p.hip[1];
    const double D = std::min(std::hypot(dx, dy), 0.999 * (kThigh + kShank));
    const double beta = std::atan2(dy, dx), gamma = std::acos(D / (kThigh + kShank));
    const double femur = beta + gamma, tibia = beta - gamma;
    p.knee[leg] = {p.hip[0] + kThigh * std::cos(femur), p.hip[1] + kThigh * std::sin(femur)};
    p.angle[1 + leg] = femur;
    p.angle[3 + leg] = tibia;
  }
  // centre of mass: torso CoM 0.24 m from the hip, femur 0.11 m from the hip, tibia 0.24 m from the knee
  double mx = kTorsoMass * (p.hip[0] + 0.24 * std::cos(lean)), my = kTorsoMass * (p.hip[1] + 0.24 * std::sin(lean));
  for (int leg = 0; leg < 2; ++leg) {
    mx += kFemurMass * (p.hip[0] + 0.11 / kThigh * (p.knee[leg][0] - p.hip[0]));
    my += kFemurMass * (p.hip[1] + 0.11 / kThigh * (p.knee[leg][1] - p.hip[1]));
    mx += kTibiaMass * (p.knee[leg][0] + 0.24 / kShank * (p.foot[leg][0] - p.knee[leg][0]));
    my += kTibiaMass * (p.knee[leg][1] + 0.24 / kShank * (p.foot[leg][1] - p.knee[leg][1]));
  }
  const double mass = kTorsoMass + 2 * kFemurMass + 2 * kTibiaMass;
  p.com = {mx / mass, my / mass};
  return p;
}

// A `gaitsynth.limits/1` document with RABBIT's default limits (docs/method.md §3).
inline nlohmann::json synthetic_limits() {
  return {{"schema", "gaitsynth.limits/1"},
          {"torque_template", {{0.0, 140.0}, {12.0, 140.0}}},
          {"max_joint_rate", 12.0},
          {"friction_coefficient", 0.7},
          {"min_normal_force", 20.0},
          {"swing_clearance", 0.05}};
}

inline nlohmann::json synthetic_trajectory(const SyntheticGait& g = {}) {
  using nlohmann::json;
  const double T = g.single_support + g.double_support;
  const double mass = kTorsoMass + 2 * kFemurMass + 2 * kTibiaMass, weight = mass * 9.81;
  const char* links[5] = {"torso", "a_femur", "b_femur", "a_tibia", "b_tibia"};
  const auto vec = [](const std::array<double, 2>& p) { return json::array({p[0], p[1]}); };
  const auto joints = [](const SyntheticPose& p) {
    // hip = φ_femur − φ_torso + π, knee = φ_tibia − φ_femur (docs/method.md §2)
    const auto wrap = [](double a) { return std::remainder(a, 2 * M_PI); };
    return std::array<double, 4>{wrap(p.angle[1] - p.angle[0] + M_PI), p.angle[3] - p.angle[1],
                                 wrap(p.angle[2] - p.angle[0] + M_PI), p.angle[4] - p.angle[2]};
  };
  json samples = json::array();
  double criterion = 0;
  for (int k = 0; k < g.half_steps; ++k) {
    const int stance = k % 2, swing = 1 - stance;
    for (int phase = 0; phase < 2; ++phase) {
      const double duration = phase == 0 ? g.single_support : g.double_support;
      const double start = k * T + (phase == 0 ? 0.0 : g.single_support);
      const int n = static_cast<int>(std::ceil(duration / g.dt - 1e-9));
      for (int i = 0; i <= n; ++i) {
        const double local = std::min(i * g.dt, duration);
        const double tau = (phase == 0 ? 0.0 : g.single_support) + local;
        // finite differences inside the phase
        const double h = 1e-4;
        const double ta = std::max(tau - h, phase == 0 ? 0.0 : g.single_support);
        const double tb = std::min(tau + h, phase == 0 ? g.single_support : T);
        const SyntheticPose p = synthetic_pose(g, k, phase, tau);
        const SyntheticPose pa = synthetic_pose(g, k, phase, ta), pb = synthetic_pose(g, k, phase, tb);
        const double span = tb - ta;
        const auto q = joints(p), qa = joints(pa), qb = joints(pb);

        json s;
        s["t"] = start + local;
        s["support"] = phase == 1 ? "double" : (stance == 0 ? "a" : "b");
        s["hip"] = vec(p.hip);
        s["hip_velocity"] = json::array({(pb.hip[0] - pa.hip[0]) / span, (pb.hip[1] - pa.hip[1]) / span});
        s["hip_acceleration"] = json::array({0.0, 0.0});
        for (int l = 0; l < 5; ++l) {
          s["angles"][links[l]] = p.angle[l];
          s["angular_velocities"][links[l]] = (pb.angle[l] - pa.angle[l]) / span;
          s["angular_accelerations"][links[l]] = 0.0;
        }
        s["knees"] = {{"a", vec(p.knee[0])}, {"b", vec(p.knee[1])}};
        s["feet"] = {{"a", vec(p.foot[0])}, {"b", vec(p.foot[1])}};
        s["torso_top"] = vec(p.top);
        s["com"] = vec(p.com);
        const char* motors[4] = {"a_hip", "a_knee", "b_hip", "b_knee"};
        const double w = 2 * M_PI * tau / T;
        for (int m = 0; m < 4; ++m) {
          const double rate = (qb[m] - qa[m]) / span;
          const bool stance_motor = (m / 2) == stance;
          const double torque = phase == 0 ? (stance_motor ? 45 * std::sin(w + m) + 10 : 20 * std::cos(w + m))
                                           : 30 * std::cos(3 * w + m) - 15;
          s["joint_angles"][motors[m]] = q[m];
          s["joint_rates"][motors[m]] = rate;
          s["motor_torques"][motors[m]] = torque;
          s["joint_torques"][motors[m]] = torque - 3 * (rate > 0 ? 1 : rate < 0 ? -1 : 0) - 2 * rate;
          criterion += torque * torque * (i < n ? g.dt : 0.0);
        }
        std::array<std::array<double, 2>, 2> reaction{};
        if (phase == 0) {
          const double u = tau / g.single_support;
          reaction[stance] = {0.08 * weight * std::sin(2 * M_PI * u), weight * (1 + 0.15 * std::sin(2 * M_PI * u))};
        } else {
          const double u = (tau - g.single_support) / g.double_support;
          reaction[swing] = {0.0, weight * (0.1 + 0.8 * u)};  // the front foot takes the load
          reaction[stance] = {0.0, weight * (0.9 - 0.8 * u)};
        }
        s["reactions"] = {{"a", vec(reaction[0])}, {"b", vec(reaction[1])}};
        // q = [α, δ1..δ4]: leg 1 is the SS stance leg, in DS the front (former swing) leg
        const int leg1 = phase == 0 ? stance : swing, leg2 = 1 - leg1;
        const double alpha = std::atan2(p.knee[leg1][1] - p.foot[leg1][1], p.knee[leg1][0] - p.foot[leg1][0]);
        const double hip1 = q[2 * leg1], knee1 = q[2 * leg1 + 1], hip2 = q[2 * leg2], knee2 = q[2 * leg2 + 1];
        s["q"] = json::array({alpha, knee1, hip1, hip1 - hip2, knee2});
        samples.push_back(std::move(s));
      }
    }
  }
  json robot = {{"schema", "gaitsynth.robot/1"},
                {"name", "rabbit"},
                {"gravity", 9.81},
                {"links",
                 {{"torso", {{"length", kTorso}, {"mass", kTorsoMass}, {"com", 0.24}, {"inertia", 1.33}}},
                  {"femur", {{"length", kThigh}, {"mass", kFemurMass}, {"com", 0.11}, {"inertia", 0.47}}},
                  {"tibia", {{"length", kShank}, {"mass", kTibiaMass}, {"com", 0.24}, {"inertia", 0.20}}}}},
                {"rotor_inertia", 0.83},
                {"friction", {{"coulomb", {{"hip", 3.0}, {"knee", 3.0}}}, {"viscous", {{"hip", 2.0}, {"knee", 2.0}}}}}};
  return {{"schema", "gaitsynth.trajectory/1"},
          {"robot", robot},
          {"speed", g.step_length / T},
          {"step_length", g.step_length},
          {"single_support_duration", g.single_support},
          {"double_support_duration", g.double_support},
          {"criterion", criterion / (g.step_length * g.half_steps)},
          {"half_steps", g.half_steps},
          {"limits", synthetic_limits()},
          {"samples", samples}};
}

// A `gaitsynth.sweep/1` document: C_Γ a parabola in speed, one infeasible speed.
inline nlohmann::json synthetic_sweep(bool coulomb_friction) {
  using nlohmann::json;
  json points = json::array();
  for (int i = 0; i <= 10; ++i) {
    const double v = 0.1 + 0.05 * i;
    const bool feasible = i != 9;
    json p = {{"schema", "gaitsynth.result/1"}, {"speed", v}, {"feasible", feasible}};
    p["criterion"] =
        feasible ? json((coulomb_friction ? 900.0 : 600.0) + 4000.0 * (v - 0.3) * (v - 0.3)) : json(nullptr);
    points.push_back(p);
  }
  return {{"schema", "gaitsynth.sweep/1"}, {"coulomb_friction", coulomb_friction}, {"points", points}};
}

}  // namespace gaitsynth::render::testing
