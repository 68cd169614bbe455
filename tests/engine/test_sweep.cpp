// Sweeps over speed: the grid of asked speeds, and chains on several threads giving the same points.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "engine/io/documents.hpp"
#include "engine/optimizer.hpp"

namespace gaitsynth {
namespace {

TEST(SpeedGrid, IsTheExactDecimalAsked) {
  const std::vector<double> g = speed_grid(0.1, 0.8, 0.05);
  ASSERT_EQ(g.size(), 15u);
  EXPECT_EQ(g[1], 0.15);  // by accumulation: 0.15000000000000002
  EXPECT_EQ(g[4], 0.3);   // 0.30000000000000004
  EXPECT_EQ(g.back(), 0.8);
  EXPECT_EQ(nlohmann::json(g[1]).dump(), "0.15");
  EXPECT_EQ(speed_grid(0.3, 0.3, 0.1), std::vector<double>{0.3});
  EXPECT_EQ(speed_grid(0.1, 0.35, 0.1).size(), 3u);  // 0.1, 0.2, 0.3: 0.35 is not reached
  EXPECT_TRUE(speed_grid(0.5, 0.4, 0.1).empty());
}

// Two chains at once give the points one chain gives: the same speeds in the same order, each
// feasible, at the same optimum.
TEST(Sweep, TwoThreadsGiveTheSamePointsAsOne) {
  const std::vector<double> speeds = {0.35, 0.2, 0.3, 0.25};
  const std::vector<OptimizeResult> one = sweep(rabbit_request(0.3), speeds, {}, nullptr, 1);
  const std::vector<OptimizeResult> two = sweep(rabbit_request(0.3), speeds, {}, nullptr, 2);
  ASSERT_EQ(one.size(), 4u);
  ASSERT_EQ(two.size(), 4u);
  const double sorted[] = {0.2, 0.25, 0.3, 0.35};
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_TRUE(one[i].feasible && two[i].feasible) << sorted[i];
    EXPECT_NEAR(one[i].parameters[kStepLength] / (one[i].ss_duration + one[i].ds_duration), sorted[i], 1e-6);
    EXPECT_NEAR(two[i].parameters[kStepLength] / (two[i].ss_duration + two[i].ds_duration), sorted[i], 1e-6);
    EXPECT_NEAR(two[i].criterion, one[i].criterion, 2e-3 * one[i].criterion) << sorted[i];
  }
}

// The paper's range on two threads: the chains balance the slow end's expected cost, so 0.1–0.2 m/s
// is one chain and 0.25–0.8 the other, each warm-started from its easier end as the single chain
// is; every point is the single chain's (measured within 3e-7; split into equal halves, 0.45–0.55
// m/s ended up to 0.5 % apart, other nearby optima of the Coulomb law).
TEST(Sweep, TwoThreadsGiveTheOneThreadPointsOverThePapersRange) {
  const std::vector<double> speeds = speed_grid(0.1, 0.8, 0.05);
  const std::vector<OptimizeResult> one = sweep(rabbit_request(0.3), speeds, {}, nullptr, 1);
  const std::vector<OptimizeResult> two = sweep(rabbit_request(0.3), speeds, {}, nullptr, 2);
  ASSERT_EQ(two.size(), speeds.size());
  for (size_t i = 0; i < speeds.size(); ++i) {
    EXPECT_TRUE(two[i].feasible) << speeds[i];
    EXPECT_NEAR(two[i].criterion, one[i].criterion, 1e-5 * one[i].criterion) << speeds[i];
  }
}

TEST(Sweep, ProgressFromTwoThreadsNamesEverySpeed) {
  std::vector<int> seen(3, 0);
  int calls = 0;
  sweep(rabbit_request(0.3), {0.2, 0.3, 0.4},
        [&](const Progress& p) {
          ++calls;  // serialized by the sweep: no lock needed here
          ASSERT_GE(p.sweep_point, 0);
          ASSERT_LT(p.sweep_point, 3);
          ASSERT_EQ(p.sweep_points.size(), 3u);
          seen[p.sweep_point] = 1;
        },
        nullptr, 2);
  EXPECT_GT(calls, 0);
  EXPECT_EQ(seen, (std::vector<int>{1, 1, 1}));
}

TEST(Sweep, BadSpeedIsRejectedBeforeAnyWork) {
  EXPECT_THROW(sweep(rabbit_request(0.3), {0.2, -1.0}, {}, nullptr, 2), std::invalid_argument);
}

}  // namespace
}  // namespace gaitsynth

namespace gaitsynth {
namespace {

// Every speed of the paper's range ends `optimal` (the solver's own convergence test, not the
// evaluation cap) within a budget of evaluations set from measurements (a 2-thread sweep with the
// preconditioned search and the exchange of the dense rows, docs/method.md §12, measured at most
// 145 per point from 0.15 m/s up with Coulomb friction and 165 without; 686 and 306 at 0.1 m/s,
// whose optimum presses f > 0 and α̇ < 0 and, with friction, takes the dense polish. 0.1 m/s with
// friction took 775–1573 depending on the path there until the defining rows were held inside
// (kDefiningRowMargin: 830–960 from any of 0.15–0.4 m/s) and the slow end warm-started along the
// secant (engine/sweep.cpp); before preconditioning: 559 and 2244).
void expect_every_speed_optimal_within_budget(bool coulomb) {
  OptimizeRequest base;
  base.robot = rabbit();
  base.limits = default_limits();
  base.coulomb_friction = coulomb;
  const std::vector<double> speeds = speed_grid(0.1, 0.8, 0.05);
  const std::vector<OptimizeResult> s = sweep(base, speeds, {}, nullptr, 2);
  ASSERT_EQ(s.size(), speeds.size());
  for (size_t i = 0; i < s.size(); ++i) {
    const long budget = speeds[i] < 0.125 ? 1000 : 300;
    EXPECT_EQ(s[i].status, OptimizeStatus::kOptimal) << speeds[i] << ": " << io::status_name(s[i].status);
    EXPECT_LE(s[i].evaluations, budget) << speeds[i];
  }
}

TEST(SweepBudget, EverySpeedOptimalWithCoulombFriction) { expect_every_speed_optimal_within_budget(true); }
TEST(SweepBudget, EverySpeedOptimalWithoutCoulombFriction) { expect_every_speed_optimal_within_budget(false); }

}  // namespace
}  // namespace gaitsynth

namespace gaitsynth {
namespace {

// The default search (24 SS and 12 DS intervals, the dense verification's rows exchanged into it
// and its first order corrected to the dense one's, docs/method.md §12) against the optimum searched
// on the dense grid itself (128 and 96 intervals, warm-started from it), without Coulomb friction:
// measured 0.0056 % at 0.1 m/s, below 1e-5 % at 0.3 and 0.55 and 0.8 (the README's table has every
// speed; with the pad, no criterion correction and one linearization: 0.034 %, 0.0025 %, 0.019 %
// and 0.009 %; with margins instead of the exchange 0.011 % at 0.3 m/s, 0.10 % at 0.5).
TEST(Accuracy, TheDefaultSearchIsWithinTwoHundredthsOfAPercentOfTheDenseGridOptimum) {
  for (const double speed : {0.1, 0.3, 0.55, 0.8}) {
    OptimizeRequest fast = rabbit_request(speed);
    fast.coulomb_friction = false;
    const OptimizeResult a = optimize(fast);
    ASSERT_TRUE(a.feasible) << speed;
    OptimizeRequest dense = fast;
    dense.solver.ss_intervals = 128;
    dense.solver.ds_intervals = 96;
    dense.warm_start = a.parameters;
    const OptimizeResult b = optimize(dense);
    ASSERT_TRUE(b.feasible) << speed;
    EXPECT_LE(a.criterion, b.criterion * (1 + 2e-4)) << speed;
    EXPECT_GE(a.criterion, b.criterion * (1 - 1e-4)) << speed << ": the dense grid's optimum should be the lower";
  }
}

}  // namespace
}  // namespace gaitsynth
