// Points p where the half step cannot be computed: every row (and every derivative) stays finite,
// `defined` is false, and the violated level 0–4 groups are the ones that say why (the projection
// (31) of the optimizer relies on exactly this).
#include <gtest/gtest.h>

#include <random>
#include <set>
#include <string>
#include <vector>

#include "engine/nlp_problem.hpp"
#include "engine/tolerances.hpp"
#include "tests/engine/test_support.hpp"

namespace gaitsynth::test {
namespace {

using Names = std::set<std::string>;

struct Outcome {
  bool defined = false, finite = false, finite_gradient = false;
  Names violated;  // level 0–4 groups with a row > 0 that make the step incomputable
  Names violated_stops;  // level-2 joint stops (important, but they do not make it incomputable)
};

Outcome outcome(const GaitEvaluator& ev, const Parameters& p) {
  Evaluation e = ev.make_evaluation(), eg = ev.make_evaluation();
  ev.evaluate(p, e);
  ev.evaluate_with_gradient(p, eg);
  Outcome o;
  o.defined = e.defined;
  EXPECT_EQ(e.defined, eg.defined);
  o.finite = e.g.allFinite() && std::isfinite(e.criterion) && std::isfinite(e.ss_duration) && std::isfinite(e.ds_duration);
  o.finite_gradient = eg.g.allFinite() && eg.jacobian.allFinite() && eg.criterion_gradient.allFinite() &&
                      std::isfinite(eg.criterion);
  for (const ConstraintGroup& g : ev.layout().groups) {
    if (g.level > ev.layout().max_defining_level || ev.group_value(g, e.g) <= 0) continue;
    (g.required_for_evaluation ? o.violated : o.violated_stops).insert(g.name);
  }
  return o;
}

std::string str(const Names& n) {
  std::string s;
  for (const auto& x : n) s += (s.empty() ? "" : ", ") + x;
  return "{" + s + "}";
}

class Undefined : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(feasible_optimum().feasible); }
  const GaitEvaluator ev{rabbit(), default_limits(), settings_with(32, 12, 0.2)};
  Parameters optimum() const { return feasible_optimum().parameters; }

  void expect(const char* what, const Parameters& p, const Names& expected) {
    SCOPED_TRACE(what);
    const Outcome o = outcome(ev, p);
    EXPECT_FALSE(o.defined);
    EXPECT_TRUE(o.finite);
    EXPECT_TRUE(o.finite_gradient);
    EXPECT_EQ(o.violated, expected) << "violated " << str(o.violated) << ", expected " << str(expected);
  }
};

TEST_F(Undefined, TheOptimumItselfIsDefined) {
  const Outcome o = outcome(ev, optimum());
  EXPECT_TRUE(o.defined && o.finite && o.finite_gradient);
  EXPECT_TRUE(o.violated.empty()) << str(o.violated);
}

TEST_F(Undefined, UnreachableConfigurations) {
  Parameters p = optimum();
  p[kStepLength] = 2.0;  // the rear foot 2 m behind: DS start and end cannot reach it
  const Outcome o = outcome(ev, p);
  EXPECT_FALSE(o.defined);
  EXPECT_TRUE(o.finite && o.finite_gradient);
  EXPECT_TRUE(o.violated.count("reach.configurations") && o.violated.count("reach.double_support")) << str(o.violated);

  p = optimum();
  p[kSwingFootYInt] = 2.0;  // the swing foot 1.2 m above the hip at mid-stance
  const Outcome mid = outcome(ev, p);
  EXPECT_FALSE(mid.defined);
  EXPECT_TRUE(mid.finite && mid.finite_gradient);
  EXPECT_TRUE(mid.violated.count("reach.configurations")) << str(mid.violated);
  EXPECT_FALSE(mid.violated.count("alpha_order")) << str(mid.violated);
}

TEST_F(Undefined, AlphaNotMonotonic) {
  Parameters p = optimum();
  std::swap(p[kAlphaIds], p[kAlphaFds]);  // α increases over DS (and the SS boundaries move)
  const Outcome o = outcome(ev, p);
  EXPECT_FALSE(o.defined);
  EXPECT_TRUE(o.finite && o.finite_gradient);
  EXPECT_TRUE(o.violated.count("alpha_order")) << str(o.violated);

  p = optimum();
  p[kAlphaDotFss] = 0.4;  // DS starts moving backwards
  expect("alpha_dot_fss > 0", p, {"monotonic.double_support"});

  p = optimum();
  p[kAlphaDotIss] = -0.05;  // too slow a start: α̇ reverses before the end of SS (σ² < 0)
  expect("alpha_dot_iss too slow", p, {"monotonic.single_support"});
}

TEST_F(Undefined, AngularMomentumFactorVanishes) {
  // Between the optimum's δ2 slopes and large ones, f(α) changes sign at some node: bisect to
  // the point where min f = 0 (to rounding) at a node, where (13) and (14) divide by f.
  const int first = ev.first_row(GaitEvaluator::kFPositiveSs);
  const int rows = ev.layout().groups[GaitEvaluator::kFPositiveSs].rows;
  const double f_zero_row = 0.05;  // row = (0.05 f_ref − f)/f_ref: f = 0 at row 0.05
  auto at = [&](double t) {
    Parameters p = optimum();
    p[kDelta2SlopeIss] += t * (5.0 - p[kDelta2SlopeIss]);
    p[kDelta2SlopeFss] += t * (5.0 - p[kDelta2SlopeFss]);
    return p;
  };
  Evaluation e = ev.make_evaluation();
  auto excess = [&](double t) {
    ev.evaluate(at(t), e);
    return e.g.segment(first, rows).maxCoeff() - f_zero_row;
  };
  double lo = 0, hi = 1;
  ASSERT_LT(excess(lo), 0);
  ASSERT_GT(excess(hi), 0);
  for (int it = 0; it < 80; ++it) ((excess(0.5 * (lo + hi)) < 0) ? lo : hi) = 0.5 * (lo + hi);
  const Parameters p = at(hi);
  ev.evaluate(p, e);
  EXPECT_NEAR(e.g.segment(first, rows).maxCoeff(), f_zero_row, 1e-12);  // f = 0 at a node
  expect("f = 0", p, {"f_positive.single_support"});
  expect("f < 0", at(1.0), {"f_positive.single_support"});
}

TEST_F(Undefined, DoubleSupportDurationNotPositive) {
  Parameters p = optimum();
  p[kDoubleSupportDuration] = -0.05;
  expect("T_ds < 0", p, {"double_support_duration", "monotonic.double_support"});
  // T_ds = 0 (or below the evaluator's 1e-4 s stand-in) has no DS at all: α(t) over no time.
  for (double t_ds : {0.0, 1e-9}) {
    p[kDoubleSupportDuration] = t_ds;
    const Outcome o = outcome(ev, p);
    EXPECT_TRUE(o.finite && o.finite_gradient);
    EXPECT_FALSE(o.defined) << "T_ds = " << t_ds << " evaluates as defined (the evaluator substitutes 1e-4 s)";
    Evaluation e = ev.make_evaluation();
    ev.evaluate(p, e);
    if (e.defined) {
      EXPECT_EQ(e.ds_duration, t_ds) << "a defined evaluation reports the DS duration it was given";
    }
  }
}

TEST_F(Undefined, DegenerateAndWildPointsStayFinite) {
  // p = 0: the intermediate hip lands on the swing foot (√0, atan2(0, 0) in the leg's geometry)
  const Outcome zero = outcome(ev, Parameters::Zero());
  EXPECT_FALSE(zero.defined);
  EXPECT_TRUE(zero.finite);
  EXPECT_TRUE(zero.finite_gradient);
  EXPECT_TRUE(zero.violated.count("alpha_order")) << str(zero.violated);

  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> box(-4, 4);
  int undefined = 0;
  for (int trial = 0; trial < 300; ++trial) {
    Parameters p;
    for (int i = 0; i < kParameterCount; ++i) p[i] = box(rng);
    if (trial % 3 == 0) p[trial % kParameterCount] = 0;
    const Outcome o = outcome(ev, p);
    EXPECT_TRUE(o.finite) << "trial " << trial;
    EXPECT_TRUE(o.finite_gradient) << "trial " << trial;
    EXPECT_EQ(o.defined, o.violated.empty());
    undefined += !o.defined;
  }
  EXPECT_GT(undefined, 250);
  // and far from the optimum in every direction, one parameter at a time
  for (int i = 0; i < kParameterCount; ++i)
    for (double v : {-1e3, -1e-12, 0.0, 1e-12, 1e3}) {
      Parameters p = optimum();
      p[i] = v;
      const Outcome o = outcome(ev, p);
      EXPECT_TRUE(o.finite && o.finite_gradient) << kParameterNames[i] << " = " << v;
    }
}

// The full problem asks the rows that define the step to hold kDefiningRowMargin inside their
// limits (SLSQP meets an active row from outside, where no step exists); the other rows at their
// limits; a learned margin (set_row_margins) adds to neither's floor. Reaching the levels keeps its
// own, larger margin.
TEST_F(Undefined, TheFullProblemHoldsTheDefiningRowsInside) {
  const Parameters p = optimum();
  Evaluation e = ev.make_evaluation();
  ev.evaluate(p, e);
  std::vector<char> defining(ev.layout().rows, 0);
  for (const ConstraintGroup& g : ev.layout().groups)
    if (g.required_for_evaluation) std::fill_n(defining.begin() + g.first_row, g.rows, 1);
  const auto solver_rows = [&](NlpProblem& problem) {
    const std::vector<int>& rows = problem.inequality_rows();
    std::vector<double> values(rows.size());
    const std::vector<double> x = problem.to_x(p);
    problem.constraints(rows, true, static_cast<unsigned>(rows.size()), values.data(), x.data(), nullptr);
    return values;
  };
  NlpProblem full(ev, p, NlpProblem::Mode::kFull, 0.0, 1.0);
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) full.set_row_margins(std::vector<double>(ev.layout().rows, 0.0));
    const std::vector<double> values = solver_rows(full);
    int defining_rows = 0;
    for (size_t k = 0; k < values.size(); ++k) {
      const int r = full.inequality_rows()[k];
      const double margin = defining[r] ? kDefiningRowMargin : 0.0;
      defining_rows += defining[r];
      EXPECT_NEAR(values[k], e.g[r] + margin, 1e-12) << "row " << r << " pass " << pass;
    }
    EXPECT_GT(defining_rows, 10);
  }
  NlpProblem reach(ev, p, NlpProblem::Mode::kReachLevels, kReachLevelMargin, 1.0);
  const std::vector<double> values = solver_rows(reach);
  for (size_t k = 0; k < values.size(); ++k)
    EXPECT_NEAR(values[k], e.g[reach.inequality_rows()[k]] + kReachLevelMargin, 1e-12);
}

}  // namespace
}  // namespace gaitsynth::test
