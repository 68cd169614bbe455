// The time base of sampled trajectories: strictly increasing inside each phase, a phase boundary
// the same instant in both of its phases, whatever the number of half steps (docs/api.md,
// "Trajectory document").
#include <gtest/gtest.h>

#include "engine/trajectory.hpp"
#include "tests/engine/test_support.hpp"

namespace gaitsynth::test {
namespace {

constexpr int kMaxHalfSteps = 100;  // the server's largest --max-half-steps

// t never decreases; it stays put only where the support changes (the boundary sample repeated).
void expect_monotonic_time(const Trajectory& traj, double dt) {
  ASSERT_GE(traj.samples.size(), 2u);
  int boundaries = 0;
  for (std::size_t k = 1; k < traj.samples.size(); ++k) {
    const TrajectorySample &a = traj.samples[k - 1], &b = traj.samples[k];
    const bool phase_change = a.support != b.support;
    if (phase_change) {
      ++boundaries;
      EXPECT_EQ(b.t, a.t) << "samples " << k - 1 << " and " << k << " (dt " << dt << ")";
    } else {
      EXPECT_GT(b.t, a.t) << "sample " << k << " (dt " << dt << ")";
      EXPECT_LE(b.t - a.t, dt + 1e-12 * std::max(1.0, b.t)) << "sample " << k;  // a few ulp of t
    }
  }
  EXPECT_EQ(boundaries, 2 * traj.half_steps - 1);
  const double period = traj.ss_duration + traj.ds_duration;
  EXPECT_NEAR(traj.samples.back().t, traj.half_steps * period, 1e-12 * traj.half_steps * period);
}

TEST(TrajectoryTime, IncreasesAcrossEveryHalfStepUpToTheLimit) {
  const OptimizeResult& opt = feasible_optimum();
  const OptimizeRequest request = default_request();
  const GaitEvaluator ev(request.robot, request.limits, verification_settings(request));
  for (const double dt : {0.005, 0.0123, 0.1}) {
    const Trajectory traj = sample_trajectory(ev, opt.parameters, kMaxHalfSteps, dt);
    expect_monotonic_time(traj, dt);
  }
  // the finest step the server allows, over fewer half steps (the prefix test covers the rest)
  expect_monotonic_time(sample_trajectory(ev, opt.parameters, 20, 0.001), 0.001);
}

// A shorter trajectory is the start of a longer one, instant for instant: checking the longest
// one therefore checks every half_steps below it.
TEST(TrajectoryTime, ShorterTrajectoriesArePrefixes) {
  const OptimizeResult& opt = feasible_optimum();
  const OptimizeRequest request = default_request();
  const GaitEvaluator ev(request.robot, request.limits, verification_settings(request));
  const Trajectory longest = sample_trajectory(ev, opt.parameters, kMaxHalfSteps, 0.005);
  for (const int n : {1, 2, 5, 37}) {
    const Trajectory traj = sample_trajectory(ev, opt.parameters, n, 0.005);
    ASSERT_LT(traj.samples.size(), longest.samples.size());
    for (std::size_t k = 0; k < traj.samples.size(); ++k) ASSERT_EQ(traj.samples[k].t, longest.samples[k].t) << k;
  }
}

}  // namespace
}  // namespace gaitsynth::test
