// Closed-loop simulation in real MuJoCo of the 0.3 m/s optimum (computed once per binary).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "engine/optimizer.hpp"
#include "sim/simulate.hpp"
#include "sim/simulation_io.hpp"

namespace gaitsynth::sim {
namespace {

const io::StoredGait& gait() {
  static const io::StoredGait g = [] {
    OptimizeRequest request;
    request.speed = 0.3;
    request.robot = rabbit();
    request.limits = default_limits();
    const OptimizeResult result = optimize(request);
    return io::StoredGait{request, result};
  }();
  return g;
}

const SimulationReport& nominal_walk() {
  static const SimulationReport r = [] {
    SimulationSettings s;
    s.half_steps = 20;
    return simulate(gait(), s);
  }();
  return r;
}

TEST(Simulate, OpenLoopFeedForwardFollowsThePlanAtFirst) {
  ASSERT_TRUE(gait().result.feasible);
  // Planned motor torques against time, no feedback, from the exact initial state. The plant
  // differs from the plan by its soft contact, the constraint form of Coulomb friction and the
  // 1 ms Euler step; all enter as a small acceleration error δa on the joints, so the joint angle
  // error grows like ½ δa t². A torque error δτ = 1 N m on the smallest joint inertia (the rotor,
  // 0.83 kg m²) bounds δa by 1.2 rad/s²: 6 mrad at 0.1 s, 1.5 mrad at 0.05 s.
  SimulationSettings s;
  s.open_loop = true;
  s.half_steps = 1;
  s.max_time = 0.1;
  s.sample_dt = 0.005;
  const SimulationReport r = simulate(gait(), s);
  const Trajectory plan = io::trajectory_of(gait(), 1, 0.005);
  ASSERT_GE(r.samples.size(), 19u);
  double previous = 0;
  for (size_t k = 1; k < r.samples.size(); ++k) {
    const SimulationSample& sim = r.samples[k];
    // the sample nearest in time
    const TrajectorySample& p = plan.samples[static_cast<size_t>(std::lround(sim.t / 0.005))];
    ASSERT_NEAR(p.t, sim.t, 1e-3);
    double err = 0, rate = 0;
    for (int j = 0; j < 4; ++j) {
      err = std::max(err, std::abs(sim.joint_angles[j] - p.joint_angles[j]));
      rate = std::max(rate, std::abs(p.joint_rates[j]));
    }
    // + the joints' motion over the offset between the two sampling instants, + 0.2 mrad, + a drift
    // of 0.04 rad/s: the soft contact lets the stance foot settle into the ground under its
    // initial 270 N during the first contact time constants, which the pinned plan does not do
    const double bound = 0.5 * (1.0 / 0.83) * sim.t * sim.t + rate * std::abs(sim.t - p.t) + 2e-4 + 0.04 * sim.t;
    EXPECT_LT(err, bound) << "t = " << sim.t;
    // smooth growth: no jump between samples
    EXPECT_LT(std::abs(err - previous), 2e-3) << "t = " << sim.t;
    previous = err;
  }
  EXPECT_FALSE(r.fell);
}

TEST(Simulate, TheOptimumWalksTwentyHalfSteps) {
  const SimulationReport& r = nominal_walk();
  EXPECT_TRUE(r.walked) << r.fall_detail;
  EXPECT_FALSE(r.fell);
  EXPECT_EQ(r.half_steps_completed, 20);
  // the Poincaré sequence (α̇ at each single-support start) settles near the plan's value
  ASSERT_EQ(r.poincare.size(), 21u);
  EXPECT_TRUE(r.poincare_settled);
  for (size_t k = 10; k < r.poincare.size(); ++k) EXPECT_NEAR(r.poincare[k], r.planned_alpha_dot, 0.1 * std::abs(r.planned_alpha_dot));
  // step length and speed are the plan's (docs/simulation.md §5: measured −1.1 %, the bound 10 %)
  EXPECT_NEAR(r.step_length, r.planned_step_length, 0.02 * r.planned_step_length);
  EXPECT_NEAR(r.average_speed, r.planned_speed, 0.1 * r.planned_speed);
  // every single support starts on the plan's zero dynamics: the angular momentum about the new
  // stance foot carries the plan's α̇ within 3 % (measured 0.7 %; it was 2-8 % fast before the
  // double support's duration followed the touch-down state)
  for (size_t k = 1; k < r.poincare_zero_dynamics.size(); ++k)
    EXPECT_NEAR(r.poincare_zero_dynamics[k], r.planned_alpha_dot, 0.03 * std::abs(r.planned_alpha_dot)) << "half step " << k;
  // joints track within a few milliradians; torques inside the template
  EXPECT_LT(r.tracking_rms, 0.01);
  EXPECT_LE(r.peak_torque, 140.0 + 1e-9);
  // contact forces are physical: never pulling, never outside the cone μ = 0.7; both feet carry
  // load through the middle of every double support (measured 9.6 N at the least; before the
  // double support's duration followed the touch-down state the rear foot unloaded early)
  EXPECT_GT(r.min_normal_force, 1.0);
  EXPECT_LE(r.friction_ratio, 0.7 + 1e-6);
  EXPECT_GT(r.criterion, 0.0);
  EXPECT_GT(r.samples.size(), 500u);
}

TEST(Simulate, TheSpeedDoesNotHangOnTheTimestep) {
  // Half the physics step: the same walk within 3 % (with the planned double-support duration it
  // went from 0.306 to 0.345 m/s, docs/simulation.md §5).
  SimulationSettings s;
  s.half_steps = 20;
  s.timestep = 0.0005;
  const SimulationReport r = simulate(gait(), s);
  ASSERT_TRUE(r.walked) << r.fall_detail;
  EXPECT_NEAR(r.average_speed, nominal_walk().average_speed, 0.03 * nominal_walk().average_speed);
  EXPECT_NEAR(r.average_speed, r.planned_speed, 0.1 * r.planned_speed);
}

TEST(Simulate, APlantTenPercentHeavierStillWalks) {
  // The controller keeps the nominal model. The touch-down state is then farther off and the
  // double support would ask the rear foot to pull; held at zero load instead, the walk goes on
  // (it fell at 7.7 s before, docs/simulation.md §5), a little slower than planned (measured −9 %).
  SimulationSettings s;
  s.half_steps = 20;
  s.plant.mass_scale.fill(1.1);
  const SimulationReport r = simulate(gait(), s);
  EXPECT_TRUE(r.walked) << r.fall_detail;
  EXPECT_NEAR(r.average_speed, r.planned_speed, 0.2 * r.planned_speed);
  EXPECT_GE(r.min_normal_force, 0.0);
}

TEST(Simulate, ZeroDynamicsAlphaDotReadsTheAngularMomentum) {
  // On the plan's single support the state is on the surface: the zero-dynamics α̇ is the α̇.
  const GaitEvaluator evaluator(gait().request.robot, gait().request.limits, verification_settings(gait().request));
  const VirtualConstraints vc = virtual_constraints(evaluator, gait().result.parameters);
  const Trajectory plan = sample_trajectory(evaluator, gait().result.parameters, 1, 0.05);
  const double pi = std::numbers::pi;
  int checked = 0;
  for (const TrajectorySample& p : plan.samples) {
    if (p.support != Support::kLegA) continue;
    Vec5d th, thd;
    th << p.angles[kTibiaA] + pi, p.angles[kFemurA] + pi, p.angles[kTorso], p.angles[kFemurB], p.angles[kTibiaB];
    thd << p.angular_velocities[kTibiaA], p.angular_velocities[kFemurA], p.angular_velocities[kTorso],
        p.angular_velocities[kFemurB], p.angular_velocities[kTibiaB];
    EXPECT_NEAR(zero_dynamics_alpha_dot(evaluator.model(), vc, th, thd), thd[0], 1e-9 * std::abs(thd[0]) + 1e-12);
    // Off the surface: the swing knee 0.3 rad/s faster, α̇ the same. The angular momentum about the
    // stance foot grows by the swing tibia's share 1ᵀM e5 · 0.3, and so does σ / f.
    Vec5d off = thd;
    off[4] += 0.3;
    const Mat5<double> M = mass_matrix(evaluator.model(), th);
    const double f = (M * (thd / thd[0])).sum();
    EXPECT_NEAR(zero_dynamics_alpha_dot(evaluator.model(), vc, th, off), thd[0] + M.col(4).sum() * 0.3 / f, 1e-9);
    ++checked;
  }
  EXPECT_GE(checked, 10);
  // the closed loop reports it at every single-support start; the first is the plan's
  const SimulationReport& r = nominal_walk();
  ASSERT_EQ(r.poincare_zero_dynamics.size(), r.poincare.size());
  EXPECT_NEAR(r.poincare_zero_dynamics.front(), r.planned_alpha_dot, 1e-6);
}

TEST(Simulate, DoubleSupportDurationFollowsTheTouchDownState) {
  const GaitEvaluator evaluator(gait().request.robot, gait().request.limits, verification_settings(gait().request));
  const VirtualConstraints vc = virtual_constraints(evaluator, gait().result.parameters);
  const double T = vc.ds_duration;
  // on the plan, the plan's duration (the grid holds it exactly)
  EXPECT_NEAR(double_support_duration(vc, vc.ds_alpha_start, vc.ds_alpha_dot_start), T, 1e-9 * T);
  // The cubic α(t) between the end states in a duration t: α̈ at both ends, against the plan's.
  auto mismatch = [&](double a0, double ad0, double t) {
    const double delta = vc.ds_alpha_end - a0, v1 = vc.ds_alpha_dot_end;
    const double acc0 = 6 * delta / (t * t) - (4 * ad0 + 2 * v1) / t, acc1 = -6 * delta / (t * t) + (2 * ad0 + 4 * v1) / t;
    const std::vector<double>& c = vc.ds_alpha_of_time;
    double plan1 = 0;
    for (size_t k = 2; k < c.size(); ++k) plan1 += k * (k - 1) * c[k] / (T * T);
    return std::hypot(acc0 - 2 * c[2] / (T * T), acc1 - plan1);
  };
  EXPECT_LT(mismatch(vc.ds_alpha_start, vc.ds_alpha_dot_start, T), 1e-6);
  // A touch-down 4 mrad early and 7 % slow, as measured with the planned duration: in that
  // duration α̈ would be off the plan's by several rad/s² (hundreds of newtons moved between the
  // feet, (26)); a longer double support keeps it closer.
  const double a0 = vc.ds_alpha_start + 0.004, ad0 = 0.93 * vc.ds_alpha_dot_start;
  const double t = double_support_duration(vc, a0, ad0);
  EXPECT_GT(t, 1.05 * T);
  EXPECT_LT(t, 1.3 * T);
  EXPECT_GT(mismatch(a0, ad0, T), 5.0);
  EXPECT_LT(mismatch(a0, ad0, t), 0.5 * mismatch(a0, ad0, T));
  EXPECT_LE(mismatch(a0, ad0, t), mismatch(a0, ad0, 0.99 * t) + 1e-9);
  EXPECT_LE(mismatch(a0, ad0, t), mismatch(a0, ad0, 1.01 * t) + 1e-9);
}

TEST(Simulate, AShrunkTorqueTemplateIsNotReportedAsWalking) {
  io::StoredGait weak = gait();
  // a motor a third as strong as the gait needs (peak 58 N m)
  weak.request.limits.torque_template = {{0, 20}, {12, 20}};
  SimulationSettings s;
  s.half_steps = 6;
  const SimulationReport r = simulate(weak, s);
  EXPECT_TRUE(r.fell || r.saturated_share > 0.05);
  EXPECT_FALSE(r.walked && r.saturated_share == 0);
  EXPECT_LE(r.peak_torque, 20.0 + 1e-9);
}

TEST(Simulate, ALargePushMakesItFallForTheRightReason) {
  SimulationSettings s;
  s.half_steps = 8;
  s.pushes = {{80, 1.2}};  // 80 N s forward at the hip, mid single support
  const SimulationReport r = simulate(gait(), s);
  EXPECT_TRUE(r.fell);
  EXPECT_GT(r.fall_time, 1.2);
  // pushed forward hard: the torso pitches or the stance foot slides; never a numerical failure
  EXPECT_TRUE(r.fall_reason == "torso_lean" || r.fall_reason == "foot_slip" || r.fall_reason == "hip_too_low" ||
              r.fall_reason == "knee_touched_ground")
      << r.fall_reason;
  EXPECT_NE(r.fall_reason, "numerical");
}

TEST(Simulate, BadSettingsNameTheField) {
  SimulationSettings s;
  s.plant.friction_coefficient = std::nan("");
  try {
    simulate(gait(), s);
    FAIL();
  } catch (const io::DocumentError& e) {
    EXPECT_EQ(e.path(), "friction");
  }
  try {
    settings_from_json(io::json::parse(R"({"half_steps": 5, "push": {"impulse": 10}})"), {}, "simulation");
    FAIL();
  } catch (const io::DocumentError& e) {
    EXPECT_EQ(e.path(), "simulation.push.time");
  }
  try {
    settings_from_json(io::json::parse(R"({"mass_scale": {"torso": 0}})"), {}, "simulation");
    FAIL();
  } catch (const io::DocumentError& e) {
    EXPECT_EQ(e.path(), "simulation.mass_scale.torso");
  }
  EXPECT_THROW(settings_from_json(io::json::parse(R"({"speeed": 1})"), {}, ""), io::DocumentError);
  try {
    settings_from_json(io::json::parse(R"({"double_support_duration": "fixed"})"), {}, "simulation");
    FAIL();
  } catch (const io::DocumentError& e) {
    EXPECT_EQ(e.path(), "simulation.double_support_duration");
  }
  EXPECT_FALSE(settings_from_json(io::json::parse(R"({"double_support_duration": "planned"})"), {}).adapt_ds_duration);
  EXPECT_TRUE(settings_from_json(settings_to_json(SimulationSettings{}), {}).adapt_ds_duration);
  SimulationSettings long_walk;
  long_walk.half_steps = 500;
  EXPECT_THROW(validate(long_walk), io::DocumentError);
}

TEST(Simulate, TheReportDocumentCarriesTheVerdict) {
  SimulationSettings s;
  const io::json doc = report_to_json(nominal_walk(), s);
  EXPECT_EQ(doc["schema"], kSimulationSchema);
  EXPECT_EQ(doc["walked"], true);
  EXPECT_EQ(doc["half_steps_completed"], 20);
  EXPECT_EQ(doc["samples"].size(), nominal_walk().samples.size());
  EXPECT_NE(doc["verdict"].get<std::string>().find("walks 20 half steps"), std::string::npos);
  const io::json traj = simulated_trajectory_json(doc);
  EXPECT_EQ(traj["schema"], io::kTrajectorySchema);
}

}  // namespace
}  // namespace gaitsynth::sim
