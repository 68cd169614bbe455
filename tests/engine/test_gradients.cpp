// Every derivative the engine provides (evaluate_with_gradient: criterion and every constraint
// row, by automatic differentiation) against central finite differences of evaluate(), by one
// harness over all rows (docs/architecture.md §6): new rows are covered automatically. The exact Coulomb law is
// discontinuous in ω, so the evaluator uses the smoothed law (ε > 0) as the optimizer does.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>
#include <string>

#include "tests/engine/test_support.hpp"

namespace gaitsynth::test {
namespace {

using Jacobian = Eigen::Matrix<double, Eigen::Dynamic, kParameterCount, Eigen::RowMajor>;

// Row 0: the criterion; rows 1..: the constraint rows g.
struct Derivatives {
  Jacobian rows;
  Eigen::VectorXd values;
};

Derivatives analytic(const GaitEvaluator& ev, const Parameters& p) {
  Evaluation e = ev.make_evaluation();
  ev.evaluate_with_gradient(p, e);
  Derivatives d;
  d.rows.resize(e.g.size() + 1, kParameterCount);
  d.rows.row(0) = e.criterion_gradient;
  d.rows.bottomRows(e.g.size()) = e.jacobian;
  d.values.resize(e.g.size() + 1);
  d.values << e.criterion, e.g;
  return d;
}

// Central differences of evaluate() with step h·scale_i in parameter i.
Derivatives numeric(const GaitEvaluator& ev, const Parameters& p, double h) {
  Evaluation plus = ev.make_evaluation(), minus = ev.make_evaluation(), centre = ev.make_evaluation();
  ev.evaluate(p, centre);
  Derivatives d;
  const Eigen::Index n = centre.g.size();
  d.rows.resize(n + 1, kParameterCount);
  d.values.resize(n + 1);
  d.values << centre.criterion, centre.g;
  for (int i = 0; i < kParameterCount; ++i) {
    const double step = h * parameter_scale()[i];
    Parameters pp = p, pm = p;
    pp[i] += step;
    pm[i] -= step;
    ev.evaluate(pp, plus);
    ev.evaluate(pm, minus);
    d.rows(0, i) = (plus.criterion - minus.criterion) / (2 * step);
    d.rows.col(i).tail(n) = (plus.g - minus.g) / (2 * step);
  }
  return d;
}

struct Report {
  double max_error = 0;  // max over rows of ‖analytic − numeric‖∞ / max(‖analytic‖∞, ‖numeric‖∞, floor)
  int worst_row = -1, worst_column = -1;
  int rows = 0;
};

// The harness: every row, relative to the row's own size (the rows are scaled to O(1); `floor`
// keeps rows whose derivative is zero from dividing by nothing).
Report compare(const Jacobian& a, const Jacobian& n, double floor) {
  Report r;
  r.rows = static_cast<int>(a.rows());
  for (Eigen::Index row = 0; row < a.rows(); ++row) {
    const double size = std::max({a.row(row).cwiseAbs().maxCoeff(), n.row(row).cwiseAbs().maxCoeff(), floor});
    Eigen::Index col;
    const double err = (a.row(row) - n.row(row)).cwiseAbs().maxCoeff(&col) / size;
    if (err > r.max_error) r.max_error = err, r.worst_row = static_cast<int>(row), r.worst_column = static_cast<int>(col);
  }
  return r;
}

std::string row_name(const GaitEvaluator& ev, int row) {
  if (row == 0) return "criterion";
  for (const ConstraintGroup& g : ev.layout().groups)
    if (row - 1 >= g.first_row && row - 1 < g.first_row + g.rows)
      return g.name + "[" + std::to_string(row - 1 - g.first_row) + "]";
  return "?";
}

// Step in units of each parameter's typical size. Smaller steps meet rounding: the clearance row
// near touch-down, (y_max (1 − x²/d²) − y)/y_max, divides a cancellation by y_max, so its error
// grows as 1/h (1e-4 relative at h = 1e-6); larger ones meet the kinks of the R2x clipping.
constexpr double kStep = 1e-5;
const double kTolerance = std::pow(kStep, 2.0 / 3);  // 4.6e-4, relative to the row

struct Point {
  std::string name;
  Parameters p;
};

std::vector<Point> points(const GaitEvaluator& ev) {
  std::mt19937_64 rng(2024);
  const Parameters& opt = feasible_optimum().parameters;
  const Parameters guess = initial_guess(ev, 0.3);
  return {{"optimum + 1e-3", perturbed(opt, 1e-3, rng)},
          {"optimum + 1e-2", perturbed(opt, 1e-2, rng)},
          {"optimum + 3e-2", perturbed(opt, 3e-2, rng)},
          {"initial guess", guess},
          {"initial guess + 1e-2", perturbed(guess, 1e-2, rng)}};
}

class Gradients : public ::testing::TestWithParam<double> {};

TEST_P(Gradients, MatchCentralFiniteDifferencesForEveryRow) {
  ASSERT_TRUE(feasible_optimum().feasible);
  const GaitEvaluator ev(rabbit(), default_limits(), settings_with(32, 12, GetParam()));
  for (const Point& pt : points(ev)) {
    SCOPED_TRACE(pt.name);
    Evaluation e = ev.make_evaluation();
    ev.evaluate(pt.p, e);
    ASSERT_TRUE(e.defined) << "the gradient points must be defined";
    const Derivatives a = analytic(ev, pt.p), n = numeric(ev, pt.p, kStep);
    // the two code paths agree on the values
    EXPECT_LT((a.values - n.values).cwiseAbs().maxCoeff(), 1e-12 * (1 + a.values.cwiseAbs().maxCoeff()));
    const Report r = compare(a.rows, n.rows, 1e-6);
    EXPECT_LT(r.max_error, kTolerance) << row_name(ev, r.worst_row) << " d/d " << kParameterNames[r.worst_column];

    // not vacuous: the criterion and every group depend on p
    EXPECT_GT(a.rows.row(0).cwiseAbs().maxCoeff(), 1.0);
    for (const ConstraintGroup& g : ev.layout().groups)
      EXPECT_GT(a.rows.middleRows(1 + g.first_row, g.rows).cwiseAbs().maxCoeff(), 1e-6) << g.name << " has a zero gradient";
  }
}

INSTANTIATE_TEST_SUITE_P(FrictionSmoothing, Gradients, ::testing::Values(0.2, 0.05));

TEST(Gradients, MatchCentralFiniteDifferencesWithSmoothTransitions) {
  // the extra terms of docs/method.md §14 (SS swing curvatures, α̈ at the SS ends by (14), the DS
  // quintics, the ramped normal-force rows) through the same harness
  ASSERT_TRUE(feasible_optimum().feasible);
  EvaluationSettings s = settings_with(32, 12, 0.05);
  s.transitions = Transitions::kSmooth;
  const GaitEvaluator ev(rabbit(), default_limits(), s);
  const GaitEvaluator paper(rabbit(), default_limits(), settings_with(32, 12, 0.05));
  int defined = 0;
  for (const Point& pt : points(ev)) {
    SCOPED_TRACE(pt.name);
    Evaluation e = ev.make_evaluation();
    ev.evaluate(pt.p, e);
    if (!e.defined) continue;  // the initial guess: its DS cannot be computed with these ends
    ++defined;
    // Step 1e-4 and floor 1e-4 instead of 1e-5 and 1e-6: the swing foot now meets the ground with
    // zero acceleration too, its height near touch-down is O(s³), about 1e-6 of y_max at the last
    // interior node, the difference of sextic terms of order one; the clearance row's central
    // differences carry that rounding over h (the error grows as 1/h: measured 2e-4, 8e-4, 1e-2,
    // 0.15 relative at h = 1e-3 … 1e-6), so rows whose derivative is that small are compared
    // absolutely, with a step where the rounding stays below the tolerance.
    const Derivatives a = analytic(ev, pt.p), n = numeric(ev, pt.p, 1e-4);
    EXPECT_LT((a.values - n.values).cwiseAbs().maxCoeff(), 1e-12 * (1 + a.values.cwiseAbs().maxCoeff()));
    const Report r = compare(a.rows, n.rows, 1e-4);
    EXPECT_LT(r.max_error, kTolerance) << row_name(ev, r.worst_row) << " d/d " << kParameterNames[r.worst_column];
    // not vacuous: the smooth gait is another function of p than the paper's
    const Derivatives b = analytic(paper, pt.p);
    EXPECT_GT((a.rows.row(0) - b.rows.row(0)).cwiseAbs().maxCoeff(), 1.0);
  }
  EXPECT_GE(defined, 3);
}

TEST(GradientEntryPoints, AgreeOnTheValuesUnderEveryFrictionLaw) {
  // evaluate() and evaluate_with_gradient() are two code paths (double and dual numbers); whatever
  // the friction law, they must report the same criterion, durations and rows.
  ASSERT_TRUE(feasible_optimum().feasible);
  const OptimizeRequest req = default_request(0.3);
  std::mt19937_64 rng(3);
  for (const EvaluationSettings& s : {settings_with(32, 12, 0.2), settings_with(32, 12, 0.0), verification_settings(req)}) {
    SCOPED_TRACE("friction_smoothing " + std::to_string(s.friction_smoothing) + ", " + std::to_string(s.ss_intervals) +
                 " SS intervals");
    const GaitEvaluator ev(rabbit(), default_limits(), s);
    for (const Parameters& p : {feasible_optimum().parameters, perturbed(feasible_optimum().parameters, 1e-2, rng)}) {
      Evaluation a = ev.make_evaluation(), b = ev.make_evaluation();
      ev.evaluate(p, a);
      ev.evaluate_with_gradient(p, b);
      EXPECT_NEAR(a.criterion, b.criterion, 1e-12 * a.criterion);
      EXPECT_EQ(a.ss_duration, b.ss_duration);
      EXPECT_EQ(a.ds_duration, b.ds_duration);
      EXPECT_EQ(a.defined, b.defined);
      EXPECT_LT((a.g - b.g).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

TEST(GradientHarness, CatchesAWrongDerivative) {
  ASSERT_TRUE(feasible_optimum().feasible);
  const GaitEvaluator ev(rabbit(), default_limits(), settings_with(32, 12, 0.2));
  std::mt19937_64 rng(7);
  const Parameters p = perturbed(feasible_optimum().parameters, 1e-3, rng);
  const Derivatives a = analytic(ev, p), n = numeric(ev, p, kStep);
  ASSERT_LT(compare(a.rows, n.rows, 1e-6).max_error, kTolerance);

  // a 1 % error in one entry of one constraint row
  const int row = 1 + ev.first_row(GaitEvaluator::kNormalForceDs) + 3;
  Eigen::Index col;
  a.rows.row(row).cwiseAbs().maxCoeff(&col);
  Jacobian wrong = a.rows;
  wrong(row, col) *= 1.01;
  Report r = compare(wrong, n.rows, 1e-6);
  EXPECT_GT(r.max_error, kTolerance);
  EXPECT_EQ(r.worst_row, row);
  EXPECT_EQ(r.worst_column, col);

  // a forgotten dependency: the criterion's derivative in d set to zero
  wrong = a.rows;
  wrong(0, kStepLength) = 0;
  r = compare(wrong, n.rows, 1e-6);
  EXPECT_GT(r.max_error, kTolerance);
  EXPECT_EQ(r.worst_row, 0);

}

}  // namespace
}  // namespace gaitsynth::test
