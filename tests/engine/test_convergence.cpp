// Criterion (24) and T_ss converge as the Chebyshev quadrature and the time sampling are refined,
// at the feasible optimum. What the numbers show, and what is asserted:
// - T_ss = ∫ dα/α̇ has a smooth integrand whatever the friction law: spectral convergence.
// - Without Coulomb friction the criterion's integrand is smooth too: spectral in SS and in DS,
//   and the trapezoid rule over the trajectory's samples converges as dt² to the same value.
// - With the smoothed law ω/√(ω²+ε²) the integrand is analytic but has a feature of width
//   ≈ ε/|ω̇| where a joint rate crosses 0: convergence is spectral only once the grid resolves it
//   (ε = 0.2 rad/s: ~1e-5 at 64 intervals, ~1e-7 at 128, ~1e-11 at 256; ε = 0.05 is still at
//   ~1e-5 at 256).
// - With the exact sign law the integrand Γᵀ Γ jumps by 4 τ Γs where a joint rate changes sign.
//   A plain Clenshaw–Curtis sum is then only O(1/N) and erratic (measured before the engine split
//   the sign term at the zero crossings: ~1e-4 relative at 96 intervals, 2.3e-3 at 128). With
//   the split (gait.cpp, SignSplitQuadrature) SS is spectral again (48 intervals agree with 384
//   to 1e-13). DS is not: there the allocation (29) makes R2x, hence the "smooth" part of the
//   torque, jump with sign(ω) too, and the clipping to the friction cones adds kinks; the DS
//   part converges algebraically (relative 6.5e-6, 2e-6, 6e-8 at 32, 64, 128 DS intervals against
//   256). The trapezoid rule over the trajectory's samples, an independent integral that is only
//   O(dt) across the jumps, agrees to ~3e-5 at dt = 1e-4 s.
#include <gtest/gtest.h>

#include <cstdio>

#include "tests/engine/test_support.hpp"

namespace gaitsynth::test {
namespace {

struct Value {
  double criterion, ss_duration;
};

Value evaluate_at(const Parameters& p, int ss, int ds, double eps, bool coulomb) {
  EvaluationSettings s = settings_with(ss, ds, eps);
  s.coulomb_friction = coulomb;
  const GaitEvaluator ev(rabbit(), default_limits(), s);
  Evaluation e = ev.make_evaluation();
  ev.evaluate(p, e);
  EXPECT_TRUE(e.defined);
  return {e.criterion, e.ss_duration};
}

// (1/d) ∫ Γᵀ Γ dt over the samples of one half step, by the trapezoid rule within each phase.
double trapezoid_criterion(const Parameters& p, double dt, double eps, bool coulomb) {
  EvaluationSettings s = settings_with(96, 32, eps);
  s.coulomb_friction = coulomb;
  const GaitEvaluator ev(rabbit(), default_limits(), s);
  const Trajectory t = sample_trajectory(ev, p, 1, dt);
  double integral = 0;
  for (size_t i = 0; i + 1 < t.samples.size(); ++i) {
    const TrajectorySample &a = t.samples[i], &b = t.samples[i + 1];
    if (a.support != b.support) continue;
    double ga = 0, gb = 0;
    for (int j = 0; j < 4; ++j) ga += a.motor_torques[j] * a.motor_torques[j], gb += b.motor_torques[j] * b.motor_torques[j];
    integral += 0.5 * (b.t - a.t) * (ga + gb);
  }
  return integral / t.step_length;
}

class Convergence : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(feasible_optimum().feasible); }
  const Parameters& p() const { return feasible_optimum().parameters; }
};

TEST_F(Convergence, SingleSupportDurationIsSpectral) {
  const double reference = evaluate_at(p(), 256, 32, 0.0, true).ss_duration;
  const int n[] = {8, 16, 24, 32, 48};
  const double bound[] = {1e-2, 1e-6, 1e-8, 1e-10, 1e-13};  // measured 2.7e-4, 6.3e-8, 9.7e-10, 4.2e-12, 2.6e-15 s
  for (int k = 0; k < 5; ++k) {
    const double err = std::abs(evaluate_at(p(), n[k], 12, 0.0, true).ss_duration - reference);
    EXPECT_LT(err, bound[k]) << n[k] << " intervals";
  }
  // the trajectory's own clock (a finer Chebyshev series) agrees, and so does the speed equality
  const GaitEvaluator ev(rabbit(), default_limits(), settings_with(96, 32, 0.0));
  const Trajectory t = sample_trajectory(ev, p(), 1, 0.01);
  EXPECT_NEAR(t.ss_duration, reference, 1e-12);
  EXPECT_NEAR(t.step_length / (t.ss_duration + t.ds_duration), 0.3, 1e-8);
}

TEST_F(Convergence, CriterionWithoutCoulombFrictionIsSpectralInBothPhases) {
  const double reference = evaluate_at(p(), 256, 128, 0.0, false).criterion;
  const int n[] = {8, 16, 24, 32, 48};
  const double ss_bound[] = {1e-2, 3e-5, 1e-7, 1e-9, 1e-13};  // measured 2.6e-3, 2.8e-6, 6.7e-9, 5.7e-11, 4.6e-15
  for (int k = 0; k < 5; ++k) {
    const double err = std::abs(evaluate_at(p(), n[k], 128, 0.0, false).criterion / reference - 1);
    EXPECT_LT(err, ss_bound[k]) << n[k] << " SS intervals";
  }
  const double ds_err8 = std::abs(evaluate_at(p(), 256, 8, 0.0, false).criterion / reference - 1);
  const double ds_err16 = std::abs(evaluate_at(p(), 256, 16, 0.0, false).criterion / reference - 1);
  EXPECT_LT(ds_err8, 1e-5);   // measured 6.2e-7
  EXPECT_LT(ds_err16, 1e-12);  // measured 2.5e-14
}

TEST_F(Convergence, SampledCriterionConvergesAsDtSquaredWithoutCoulombFriction) {
  const double quadrature = evaluate_at(p(), 96, 32, 0.0, false).criterion;
  double previous = 0;
  for (double dt : {8e-4, 4e-4, 2e-4}) {
    const double err = std::abs(trapezoid_criterion(p(), dt, 0.0, false) / quadrature - 1);
    EXPECT_LT(err, 2e-5 * (dt / 8e-4) * (dt / 8e-4));  // measured 1.0e-5 at 8e-4 (extrapolated from 4e-4)
    if (previous > 0) {
      EXPECT_GT(previous / err, 3.5);
      EXPECT_LT(previous / err, 4.5);
    }
    previous = err;
  }
}

TEST_F(Convergence, CriterionWithSmoothedFrictionConvergesOnceTheSmoothingIsResolved) {
  const double eps = 0.2;  // the solver's first continuation value
  const double reference = evaluate_at(p(), 384, 64, eps, true).criterion;
  const double e64 = std::abs(evaluate_at(p(), 64, 64, eps, true).criterion / reference - 1);
  const double e128 = std::abs(evaluate_at(p(), 128, 64, eps, true).criterion / reference - 1);
  const double e192 = std::abs(evaluate_at(p(), 192, 64, eps, true).criterion / reference - 1);
  EXPECT_LT(e64, 1e-3);
  EXPECT_LT(e128, 1e-6);
  EXPECT_LT(e192, 1e-8);
  EXPECT_LT(e192, 1e-3 * e64);  // faster than any low algebraic order
}

TEST_F(Convergence, CriterionWithExactFrictionConvergesAndAgreesWithTheSampledIntegral) {
  // SS, with the DS grid fixed: spectral thanks to the split at the sign changes
  const double ss_reference = evaluate_at(p(), 384, 64, 0.0, true).criterion;
  for (int n : {48, 96}) {
    const double err = std::abs(evaluate_at(p(), n, 64, 0.0, true).criterion / ss_reference - 1);
    EXPECT_LT(err, 1e-10) << n << " SS intervals";  // measured 3.6e-13 at 48
  }
  // DS, with the SS grid fixed: algebraic
  const double reference = evaluate_at(p(), 96, 256, 0.0, true).criterion;
  const int n[] = {32, 64, 128};
  const double bound[] = {3e-5, 1e-5, 1e-6};  // measured 6.5e-6, 2.0e-6, 6e-8
  double previous = 1;
  for (int k = 0; k < 3; ++k) {
    const double err = std::abs(evaluate_at(p(), 96, n[k], 0.0, true).criterion / reference - 1);
    EXPECT_LT(err, bound[k]) << n[k] << " DS intervals";
    EXPECT_LT(err, previous);
    previous = err;
  }
  const double sampled = trapezoid_criterion(p(), 1e-4, 0.0, true);
  EXPECT_LT(std::abs(sampled / reference - 1), 2e-4);  // O(dt) across the jumps: ~3e-5 measured
  // and the optimizer's reported criterion and durations are those of its verification evaluator
  const OptimizeRequest req = default_request(0.3);
  const GaitEvaluator ev(req.robot, req.limits, verification_settings(req));
  Evaluation e = ev.make_evaluation();
  ev.evaluate(p(), e);
  EXPECT_NEAR(feasible_optimum().criterion, e.criterion, 1e-12 * e.criterion);
  EXPECT_NEAR(feasible_optimum().ss_duration, e.ss_duration, 1e-14);
  EXPECT_NEAR(feasible_optimum().ds_duration, e.ds_duration, 1e-14);
}

}  // namespace
}  // namespace gaitsynth::test
