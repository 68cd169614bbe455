// The optimizer : the 0.3 m/s optimum re-checked independently from its sampled
// trajectory, local optimality, multistart agreement, determinism, cancellation, bad requests.
#include <atomic>
#include <chrono>
#include <cmath>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "engine/initial_guess.hpp"
#include "engine/io/documents.hpp"
#include "engine/optimizer.hpp"
#include "engine/trajectory.hpp"

namespace gaitsynth {
namespace {

const OptimizeResult& optimum_03() {
  static const OptimizeResult r = optimize(rabbit_request(0.3));
  return r;
}

TEST(Optimizer, FindsAFeasibleOptimumAtPaperSpeed) {
  const OptimizeResult& r = optimum_03();
  ASSERT_TRUE(r.feasible) << io::status_name(r.status) << " limited by " << r.limiting_constraint;
  EXPECT_EQ(r.status, OptimizeStatus::kOptimal);
  // magnitudes of docs/method.md §4 (step near 0.3 m, SS near 0.9 s, DS a few hundredths)
  EXPECT_NEAR(r.parameters[kStepLength], 0.3, 0.06);
  EXPECT_NEAR(r.ss_duration, 0.9, 0.15);
  EXPECT_GT(r.ds_duration, 0.01);
  EXPECT_LT(r.ds_duration, 0.2);
  EXPECT_NEAR(r.parameters[kStepLength], 0.3 * (r.ss_duration + r.ds_duration), 1e-6);  // (22)
}

// Independent re-evaluation from the sampled trajectory (dense uniform time grid, not the
// optimizer's Chebyshev nodes): every physical limit of docs/method.md §3 holds.
TEST(Optimizer, OptimumIsFeasibleOnItsSampledTrajectory) {
  const OptimizeResult& r = optimum_03();
  const OptimizeRequest q = rabbit_request(0.3);
  const GaitEvaluator ev(q.robot, q.limits, verification_settings(q));
  const Trajectory traj = sample_trajectory(ev, r.parameters, 2, 0.001);
  const Limits& lim = q.limits;
  const double pi = std::numbers::pi;
  double min_normal_ds = 1e9, max_template = -1e9, max_cone = -1e9, min_clearance = 1e9;
  int monotonic_breaks = 0;
  for (size_t i = 0; i < traj.samples.size(); ++i) {
    const TrajectorySample& s = traj.samples[i];
    for (int j = 0; j < 4; ++j) {
      max_template = std::max(max_template, std::abs(s.motor_torques[j]) - lim.max_torque(std::abs(s.joint_rates[j])));
      EXPECT_LE(std::abs(s.joint_rates[j]), lim.max_joint_rate);
    }
    // joint stops in the paper's convention: δ = −joint − π per joint (model.hpp)
    const double hip_a = -s.joint_angles[kHipA] - pi, hip_b = -s.joint_angles[kHipB] - pi;
    const double knee_a = -s.joint_angles[kKneeA] - pi, knee_b = -s.joint_angles[kKneeB] - pi;
    for (double h : {hip_a, hip_b}) {
      EXPECT_GE(h, lim.joint_stops.hip_min - 1e-6);
      EXPECT_LE(h, lim.joint_stops.hip_max + 1e-6);
    }
    for (double k : {knee_a, knee_b}) {
      EXPECT_GE(k, lim.joint_stops.knee_min - 1e-6);
      EXPECT_LE(k, lim.joint_stops.knee_max + 1e-6);
    }
    const bool a_supports = s.support != Support::kLegB, b_supports = s.support != Support::kLegA;
    for (const auto& [supports, R] : {std::pair{a_supports, s.reaction_a}, {b_supports, s.reaction_b}}) {
      if (!supports) {
        EXPECT_EQ(R.norm(), 0.0);
        continue;
      }
      max_cone = std::max(max_cone, std::abs(R.x()) - lim.friction_coefficient * R.y());
      if (s.support == Support::kDouble) min_normal_ds = std::min(min_normal_ds, R.y());
      else EXPECT_GE(R.y(), lim.min_normal_force - 1e-3);
    }
    if (s.support != Support::kDouble) {
      const Eigen::Vector2d stance = s.support == Support::kLegA ? s.foot_a : s.foot_b;
      const Eigen::Vector2d swing = s.support == Support::kLegA ? s.foot_b : s.foot_a;
      const double x = swing.x() - stance.x(), d = traj.step_length;
      min_clearance = std::min(min_clearance, swing.y() - lim.swing_clearance * (1 - x * x / (d * d)));
    }
    if (i > 0 && traj.samples[i - 1].support == s.support && traj.samples[i - 1].half_step == s.half_step &&
        s.t > traj.samples[i - 1].t && !(s.q[0] < traj.samples[i - 1].q[0]))
      ++monotonic_breaks;
  }
  // the exact friction law: a node-free grid may see |τ| a hair above the template where the
  // template is inactive it is far below; RABBIT at 0.3 m/s stays far inside 140 N m
  EXPECT_LT(max_template, -50.0);
  EXPECT_LE(max_cone, 0.05);                     // N
  EXPECT_GE(min_normal_ds, lim.min_normal_force - 0.05);
  EXPECT_LE(min_normal_ds, lim.min_normal_force + 1.0) << "the 20 N bound is active in DS (paper, Fig. 5)";
  EXPECT_GE(min_clearance, -1e-4);               // m
  EXPECT_EQ(monotonic_breaks, 0) << "α must decrease within each phase";
  EXPECT_NEAR(traj.step_length / (traj.ss_duration + traj.ds_duration), 0.3, 1e-6);
}

// A local minimum: feasible points along random directions do not have a lower criterion.
TEST(Optimizer, OptimumIsALocalMinimum) {
  const OptimizeResult& r = optimum_03();
  const OptimizeRequest q = rabbit_request(0.3);
  const GaitEvaluator ev(q.robot, q.limits, verification_settings(q));
  Evaluation e = ev.make_evaluation();
  std::mt19937_64 rng(42);
  std::normal_distribution<double> n(0, 1);
  int tested = 0;
  // The optimum lies on the dense grid's active constraints (docs/method.md §12): most random
  // directions leave them at once, so small steps too.
  for (int trial = 0; trial < 400 && tested < 15; ++trial) {
    Parameters dir;
    for (int i = 0; i < kParameterCount; ++i) dir[i] = n(rng);
    dir.normalize();
    for (double h : {1e-5, 1e-4, 1e-3}) {
      Parameters p = r.parameters + h * dir;
      make_consistent(ev, p, true);  // back onto the two equalities
      ev.evaluate(p, e);
      if (!ev.feasible(e)) continue;
      ++tested;
      EXPECT_GE(e.criterion, r.criterion - 1e-4 * r.criterion) << "direction " << trial << " step " << h;
    }
  }
  EXPECT_GE(tested, 5) << "too few feasible perturbations to say anything";
}

// The paper: "we have tried many random initial conditions ... and always found the same optimal
// solution". Ours: most random starts reach the default start's optimum.
TEST(Optimizer, RandomStartsReachTheSameOptimum) {
  const OptimizeRequest q = rabbit_request(0.3);
  const GaitEvaluator ev(q.robot, q.limits, verification_settings(q));
  const Parameters guess = initial_guess(ev, 0.3);
  std::mt19937_64 rng(7);
  std::vector<double> criteria;
  for (int k = 0; k < 6; ++k) {
    OptimizeRequest rq = q;
    rq.warm_start = perturbed_guess(ev, guess, 0.5, rng);
    const OptimizeResult r = optimize(rq);
    if (r.feasible) criteria.push_back(r.criterion);
  }
  ASSERT_GE(criteria.size(), 4u) << "most random starts must end feasible";
  const double best = *std::min_element(criteria.begin(), criteria.end());
  int same = 0;
  for (double c : criteria) same += (c - best) / best < 0.01;
  EXPECT_GE(same, static_cast<int>(criteria.size()) - 1) << "criteria spread beyond 1 %";
  EXPECT_NEAR(best, optimum_03().criterion, 0.01 * best);
}

TEST(Optimizer, SameSeedSameResult) {
  OptimizeRequest q = rabbit_request(0.35);
  q.solver.multistart = 1;
  q.solver.seed = 11;
  const OptimizeResult a = optimize(q), b = optimize(q);
  EXPECT_EQ(a.parameters, b.parameters);
  EXPECT_EQ(a.criterion, b.criterion);
}

// Random starts land far from the optimum, where SLSQP's steps often cross the edge of the
// computable region and each crossing takes a projection (31) by an inner solve. Counted with those
// inner evaluations, 4 random starts at 0.4 m/s took 14626 evaluations while each inner solve
// started from the last defined point, 5332 when it starts from the last projection nearby
// (docs/method.md §12), 3917 with the cheaper gradient's roundings.
TEST(Optimizer, RandomStartsStayWithinABudgetOfEvaluations) {
  OptimizeRequest q = rabbit_request(0.4);
  q.solver.multistart = 4;
  const OptimizeResult r = optimize(q);
  EXPECT_TRUE(r.feasible);
  EXPECT_LE(r.evaluations, 8000);
  EXPECT_LE(r.criterion, optimize(rabbit_request(0.4)).criterion);
}

TEST(Optimizer, ReportsProgress) {
  std::vector<Progress> seen;
  const OptimizeResult r = optimize(rabbit_request(0.3), [&](const Progress& p) { seen.push_back(p); });
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back().level, 5);
  for (size_t i = 1; i < seen.size(); ++i) EXPECT_GT(seen[i].evaluations, seen[i - 1].evaluations);
  EXPECT_EQ(seen.back().evaluations, r.evaluations);
}

// Cancelled from another thread once the default start has finished (an event, not a time): the
// run stops at its next evaluation and keeps the default start's optimum.
TEST(Optimizer, CancellationStopsAtTheNextEvaluationAndKeepsTheBestPoint) {
  OptimizeRequest q = rabbit_request(0.3);
  q.solver.multistart = 40;  // far more work than the test waits for
  CancelToken cancel;
  std::atomic<long> evaluations_when_cancelled{-1}, last_evaluation{0};
  std::atomic<bool> second_start{false};
  OptimizeResult r;
  std::thread worker([&] {
    r = optimize(q,
                 [&](const Progress& p) {
                   last_evaluation = p.evaluations;
                   if (p.start >= 1) second_start = true;
                 },
                 &cancel);
  });
  // hang guard only: the first start takes a fraction of a second
  for (int i = 0; i < 60000 && !second_start; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  evaluations_when_cancelled = last_evaluation.load();
  cancel.cancel();
  worker.join();
  ASSERT_TRUE(second_start.load());
  EXPECT_EQ(r.status, OptimizeStatus::kCancelled);
  // at most the evaluation under way when the token was set, and the projection's inner solve
  // (which also checks the token at each of its evaluations)
  EXPECT_LE(r.evaluations - evaluations_when_cancelled, 2);
  EXPECT_TRUE(r.parameters.allFinite());
  EXPECT_TRUE(r.feasible) << "the default start had finished: its optimum is the best so far";
}

// A time limit far below one optimization's work ends the run `time_limit`, having done less than
// a whole optimization.
TEST(Optimizer, TimeLimitIsHonoured) {
  OptimizeRequest q = rabbit_request(0.3);
  q.solver.time_limit_s = 0.01;
  q.solver.multistart = 40;
  const OptimizeResult r = optimize(q);
  EXPECT_EQ(r.status, OptimizeStatus::kTimeLimit);
  EXPECT_LT(r.evaluations, optimum_03().evaluations * 41);
}

TEST(Optimizer, BadRequestsAreRejectedClearly) {
  for (double v : {-0.3, 0.0, 100.0, std::nan("")}) {
    try {
      optimize(rabbit_request(v));
      ADD_FAILURE() << "speed " << v << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("speed"), std::string::npos) << e.what();
    }
  }
}

// A robot whose legs are far too short for its torso to walk at this speed: the optimizer ends
// (no crash, no hang) with feasible = false and names what stops it.
TEST(Optimizer, ImpossibleRobotEndsInfeasibleWithAReason) {
  OptimizeRequest q = rabbit_request(0.6);
  q.robot.torso.mass = 400;
  q.robot.torso.inertia = 40;
  q.solver.time_limit_s = 10;
  const OptimizeResult r = optimize(q);
  EXPECT_FALSE(r.feasible);
  EXPECT_FALSE(r.limiting_constraint.empty());
  EXPECT_TRUE(r.parameters.allFinite());
}

TEST(Optimizer, WarmStartedSweepIsFeasibleAndCriterionGrowsWithSpeed) {
  const std::vector<OptimizeResult> s = sweep(rabbit_request(0.3), {0.4, 0.2, 0.3});
  ASSERT_EQ(s.size(), 3u);
  for (const OptimizeResult& r : s) EXPECT_TRUE(r.feasible) << io::status_name(r.status);
  EXPECT_LT(s[0].criterion, s[1].criterion);  // sorted by speed: 0.2, 0.3, 0.4
  EXPECT_LT(s[1].criterion, s[2].criterion);
  EXPECT_NEAR(s[0].parameters[kStepLength] / (s[0].ss_duration + s[0].ds_duration), 0.2, 1e-6);
}

}  // namespace
}  // namespace gaitsynth
