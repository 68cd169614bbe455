// The `transitions` option of the gait family (docs/method.md §14): the paper's mode is the gait of
// §5–§6 unchanged; the smooth mode lands and lifts the feet with zero normal force and continuous
// motor torques. The smooth properties are structural (any defined parameters), so they are checked
// on perturbed points as well as on the smooth optimum.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tests/engine/test_support.hpp"

namespace gaitsynth::test {
namespace {

EvaluationSettings smooth_settings(const OptimizeRequest& request) {
  EvaluationSettings s = verification_settings(request);
  s.transitions = Transitions::kSmooth;
  return s;
}

// The SS end velocity equality made exact: DS starts from p[11], SS ends where its integration
// (13) ends; in the smooth mode the SS shape does not depend on p[11], so one correction suffices.
Parameters with_exact_end_velocity(const GaitEvaluator& ev, Parameters p) {
  Evaluation e = ev.make_evaluation();
  ev.evaluate(p, e);
  p[kAlphaDotFss] += e.g[ev.first_row(GaitEvaluator::kSsEndVelocity)];
  return p;
}

struct Boundary {
  const TrajectorySample* before;
  const TrajectorySample* after;
};

// The samples on either side of every phase change of a sampled trajectory (each phase is sampled
// at both ends, so a boundary appears twice with the same time).
std::vector<Boundary> boundaries(const Trajectory& traj) {
  std::vector<Boundary> out;
  for (size_t i = 1; i < traj.samples.size(); ++i)
    if (traj.samples[i].support != traj.samples[i - 1].support) out.push_back({&traj.samples[i - 1], &traj.samples[i]});
  return out;
}

double normal_force(const TrajectorySample& s, bool leg_a) { return (leg_a ? s.reaction_a : s.reaction_b)[1]; }

void expect_smooth_transitions(const GaitEvaluator& ev, const Parameters& p, const Robot& robot) {
  const Trajectory traj = sample_trajectory(ev, p, 2, 0.01);
  const std::vector<Boundary> b = boundaries(traj);
  ASSERT_EQ(b.size(), 3u);  // touch-down, lift-off, touch-down
  for (const Boundary& x : b) {
    ASSERT_NEAR(x.before->t, x.after->t, 1e-12);
    const bool touch_down = x.after->support == Support::kDouble;
    // the front foot of the DS (the SS swing foot) lands; the rear one (the SS stance foot) lifts
    const bool stance_a = touch_down ? x.before->support == Support::kLegA : x.after->support == Support::kLegB;
    const bool moving_foot_a = touch_down ? !stance_a : stance_a;
    const TrajectorySample& ds = touch_down ? *x.after : *x.before;
    EXPECT_LT(std::abs(normal_force(ds, moving_foot_a)), 1.0) << (touch_down ? "touch-down" : "lift-off");
    EXPECT_LT((moving_foot_a ? ds.reaction_a : ds.reaction_b).norm(), 1.0);
    for (int j = 0; j < 4; ++j)
      EXPECT_NEAR(x.before->motor_torques[j], x.after->motor_torques[j], 1e-6)
          << (touch_down ? "touch-down" : "lift-off") << " joint " << j;
    // the swing foot meets and leaves the ground at rest, also in acceleration (the DS pins it)
    const TrajectorySample& ss = touch_down ? *x.before : *x.after;
    const SampleMechanics mech = sample_mechanics(robot, ss);
    const int swing = ss.support == Support::kLegA ? 1 : 0;
    EXPECT_LT(mech.foot_velocity[swing].norm(), 1e-9);
    EXPECT_LT(mech.foot_acceleration[swing].norm(), 1e-7);
    // the accelerations of the two phases agree
    for (int i = 0; i < 5; ++i) EXPECT_NEAR(x.before->angular_accelerations[i], x.after->angular_accelerations[i], 1e-7);
  }
}

TEST(Transitions, ThePaperModeIsTheGaitOfBefore) {
  // The optimum at 0.3 m/s of the code before the option existed, and its criterion then (exact
  // friction, verification grid): the paper's mode must give it to round-off.
  Parameters p;
  p << 0.07154238598061582, 1.6089542544888897, -2.740942126561994, 1.4938247871670636, 1.5511200266564065,
      -2.69670026106262, 1.436940246453164, 0.2822238541156656, -0.48139827558152026, -0.03678772309505324,
      0.7325491361948018, -0.4533982712183172, 0.4574652294833997, 0.10092804670739733, -2.6551776715636475,
      1.5191173297536225, 0.018751488582740426, 0.06074990212475625;
  const OptimizeRequest request = default_request(0.3);
  const GaitEvaluator ev(request.robot, request.limits, verification_settings(request));
  ASSERT_EQ(ev.settings().transitions, Transitions::kPaper);
  Evaluation e = ev.make_evaluation();
  ev.evaluate(p, e);
  EXPECT_NEAR(e.criterion, 4728.516209814731, 1e-12 * 4728.516209814731);
  EXPECT_NEAR(e.ss_duration, 0.8692037987298056, 1e-14);
  // and the paper's mode jumps: the landing foot takes hundreds of newtons at once
  const Trajectory traj = sample_trajectory(ev, p, 1, 0.01);
  const std::vector<Boundary> b = boundaries(traj);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_GT(normal_force(*b[0].after, false), 200.0);
  // the smooth mode is another gait at the same parameters
  const GaitEvaluator smooth(request.robot, request.limits, smooth_settings(request));
  Evaluation es = smooth.make_evaluation();
  smooth.evaluate(p, es);
  EXPECT_GT(std::abs(es.criterion - e.criterion), 1.0);
}

TEST(Transitions, SmoothLandsAndLiftsWithZeroForceAndContinuousTorques) {
  const OptimizeRequest request = default_request(0.3);
  const GaitEvaluator ev(request.robot, request.limits, smooth_settings(request));
  std::mt19937_64 rng(11);
  const Parameters opt = feasible_optimum().parameters;
  for (const Parameters& p0 : {opt, perturbed(opt, 1e-2, rng), perturbed(opt, 3e-2, rng)}) {
    Evaluation e = ev.make_evaluation();
    ev.evaluate(p0, e);
    ASSERT_TRUE(e.defined);
    expect_smooth_transitions(ev, with_exact_end_velocity(ev, p0), request.robot);
  }
}

TEST(Transitions, TheSmoothOptimumIsFeasibleAndSmooth) {
  OptimizeRequest request = default_request(0.3);
  request.transitions = Transitions::kSmooth;
  const OptimizeResult r = optimize(request);
  ASSERT_TRUE(r.feasible);
  EXPECT_GT(r.criterion, 0.5 * feasible_optimum().criterion);
  const GaitEvaluator ev(request.robot, request.limits, verification_settings(request));
  EXPECT_EQ(ev.settings().transitions, Transitions::kSmooth);
  expect_smooth_transitions(ev, with_exact_end_velocity(ev, r.parameters), request.robot);
  // at the optimum itself (the equality holds to its tolerance) the loads are still below 1 N
  const Trajectory traj = sample_trajectory(ev, r.parameters, 1, 0.01);
  for (const Boundary& x : boundaries(traj)) EXPECT_LT(std::abs(normal_force(*x.after, false)), 1.0);
  std::printf("smooth optimum at 0.3 m/s: C = %.2f (paper %.2f), T_ds = %.4f s\n", r.criterion,
              feasible_optimum().criterion, r.ds_duration);
  // warm-started from the paper's optimum: the nearest smooth gait
  request.warm_start = feasible_optimum().parameters;
  const OptimizeResult w = optimize(request);
  std::printf("smooth from the paper's optimum: feasible %d C = %.2f, T_ds = %.4f s d = %.4f\n", w.feasible, w.criterion,
              w.ds_duration, w.parameters[kStepLength]);
}

}  // namespace
}  // namespace gaitsynth::test
