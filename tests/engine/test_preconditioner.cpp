// The optimizer's curvature and margins (docs/method.md §12): the Gauss–Newton Hessian of C_Γ
// against finite differences of its residuals, the preconditioned variables of the NLP adapter
// against their definition, and where the dense verification's violations land on the search grid.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "engine/nlp_problem.hpp"
#include "engine/semi_infinite.hpp"
#include "tests/engine/test_support.hpp"

namespace gaitsynth::test {
namespace {

struct Fixture {
  EvaluationSettings settings = settings_with(24, 12, 0.05);
  GaitEvaluator ev{rabbit(), default_limits(), settings};
  Parameters p = feasible_optimum().parameters;
};

TEST(GaussNewton, ResidualsSquaredAreTheCriterion) {
  Fixture f;
  Evaluation e = f.ev.make_evaluation();
  f.ev.evaluate_with_gauss_newton(f.p, e);
  EXPECT_EQ(e.residuals.size(), 4 * (f.ev.ss_rule().nodes() + f.ev.ds_rule().nodes()));
  EXPECT_NEAR(e.residuals.squaredNorm(), e.criterion, 1e-10 * e.criterion);
  Evaluation plain = f.ev.make_evaluation();
  f.ev.evaluate_with_gradient(f.p, plain);
  EXPECT_EQ(plain.criterion, e.criterion);
  EXPECT_EQ((plain.criterion_gradient - e.criterion_gradient).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((plain.jacobian - e.jacobian).cwiseAbs().maxCoeff(), 0.0);
}

TEST(GaussNewton, IsTwiceJTransposeJOfTheResidualsByFiniteDifferences) {
  Fixture f;
  Evaluation centre = f.ev.make_evaluation(), plus = f.ev.make_evaluation(), minus = f.ev.make_evaluation();
  f.ev.evaluate_with_gauss_newton(f.p, centre);
  Eigen::MatrixXd J(centre.residuals.size(), kParameterCount);
  const double h = 1e-6;
  for (int i = 0; i < kParameterCount; ++i) {
    const double step = h * parameter_scale()[i];
    Parameters a = f.p, b = f.p;
    a[i] += step;
    b[i] -= step;
    f.ev.evaluate_with_gauss_newton(a, plus);
    f.ev.evaluate_with_gauss_newton(b, minus);
    J.col(i) = (plus.residuals - minus.residuals) / (2 * step);
  }
  const ParameterMatrix expected = 2.0 * J.transpose() * J;
  const ParameterMatrix S = parameter_scale().asDiagonal();
  // compared in the parameter scales, where every entry has the size of the criterion's curvature
  const ParameterMatrix diff = S * (centre.gauss_newton - expected) * S;
  const double size = (S * expected * S).cwiseAbs().maxCoeff();
  EXPECT_LT(diff.cwiseAbs().maxCoeff(), 1e-5 * size);
  // symmetric, positive semi-definite
  EXPECT_LT((centre.gauss_newton - centre.gauss_newton.transpose()).cwiseAbs().maxCoeff(), 1e-9 * size);
  Eigen::SelfAdjointEigenSolver<ParameterMatrix> es(S * centre.gauss_newton * S);
  EXPECT_GT(es.eigenvalues().minCoeff(), -1e-9 * size);
}

TEST(Preconditioner, MakesTheCriterionCurvatureTheIdentityInTheVariables) {
  Fixture f;
  Evaluation e = f.ev.make_evaluation();
  f.ev.evaluate_with_gauss_newton(f.p, e);
  const double c_scale = 250.0, floor = 1e-3;
  NlpProblem problem(f.ev, f.p, NlpProblem::Mode::kFull, 0.0, c_scale);
  const Parameters scale = problem.scale();
  problem.precondition(e.gauss_newton, floor);
  ASSERT_TRUE(problem.preconditioned());
  // T's columns: p(e_i) − origin
  ParameterMatrix T;
  for (int i = 0; i < kParameterCount; ++i) {
    std::vector<double> x(kParameterCount, 0.0);
    x[i] = 1.0;
    T.col(i) = problem.to_p(x.data()) - f.p;
  }
  const ParameterMatrix Sinv = scale.cwiseInverse().asDiagonal();
  const ParameterMatrix model = T.transpose() * (e.gauss_newton / c_scale) * T + floor * T.transpose() * Sinv * Sinv * T;
  EXPECT_LT((model - ParameterMatrix::Identity()).cwiseAbs().maxCoeff(), 1e-8);
  // x ↔ p both ways
  std::mt19937_64 rng(3);
  const Parameters q = perturbed(f.p, 0.1, rng);
  const std::vector<double> x = problem.to_x(q);
  EXPECT_LT((problem.to_p(x.data()) - q).cwiseAbs().maxCoeff(), 1e-12);
  // the objective's gradient in x is the chain rule through T (finite differences along x)
  std::vector<double> grad(kParameterCount);
  const double f0 = problem.objective(x.data(), grad.data());
  for (int i : {0, 5, 11, 17}) {
    std::vector<double> xp = x, xm = x;
    const double h = 1e-6;
    xp[i] += h;
    xm[i] -= h;
    const double fd = (problem.objective(xp.data(), nullptr) - problem.objective(xm.data(), nullptr)) / (2 * h);
    EXPECT_NEAR(grad[i], fd, 1e-5 * (std::abs(fd) + std::abs(f0) * 1e-3)) << i;
  }
}

TEST(Preconditioner, ABadCurvatureKeepsTheDiagonalScales) {
  Fixture f;
  NlpProblem problem(f.ev, f.p, NlpProblem::Mode::kFull, 0.0, 1.0);
  ParameterMatrix H = ParameterMatrix::Zero();
  H(0, 0) = -1e12;  // not positive: no Cholesky factor
  problem.precondition(H, 0.0);
  EXPECT_FALSE(problem.preconditioned());
  std::vector<double> x(kParameterCount, 0.0);
  x[3] = 1.0;
  EXPECT_NEAR((problem.to_p(x.data()) - f.p)[3], problem.scale()[3], 1e-15);
}

// --- margins from the dense verification ---------------------------------------------------------

struct Grids {
  GaitEvaluator search{rabbit(), default_limits(), settings_with(24, 12, 0.05)};
  GaitEvaluator dense{rabbit(), default_limits(), settings_with(128, 96, 0.0)};
  const ConstraintGroup& search_group(int g) const { return search.layout().groups[g]; }
  const ConstraintGroup& dense_group(int g) const { return dense.layout().groups[g]; }
  // every dense inequality well inside its limit, every equality met
  Eigen::VectorXd satisfied() const {
    Eigen::VectorXd v = Eigen::VectorXd::Constant(dense.layout().rows, -1.0);
    for (const ConstraintGroup& group : dense.layout().groups)
      if (group.kind == ConstraintKind::kEquality) v.segment(group.first_row, group.rows).setZero();
    return v;
  }
};

std::vector<int> rows_with_margin(const std::vector<double>& m) {
  std::vector<int> rows;
  for (size_t r = 0; r < m.size(); ++r)
    if (m[r] != 0) rows.push_back(static_cast<int>(r));
  return rows;
}

TEST(VerificationMargins, NoViolationNoMargin) {
  Grids g;
  std::vector<double> m(g.search.layout().rows, 0.0);
  const Eigen::VectorXd dense = g.satisfied();
  add_verification_margins(g.search, g.dense, dense, 1e-5, m);
  EXPECT_TRUE(rows_with_margin(m).empty());
}

TEST(VerificationMargins, APeakBetweenTwoSsNodesTightensTheirRowsOnly) {
  Grids g;
  const int group = GaitEvaluator::kTorqueLeg1Knee;  // 2 rows per node (upper, lower), SS then DS
  // dense SS node 50 (x = cos(50π/128)) lies between search nodes 9 and 10 (x = cos(kπ/24))
  const int j = 50;
  const double xj = g.dense.ss_rule().x()[j];
  int k = 0;
  while (g.search.ss_rule().x()[k + 1] > xj) ++k;
  Eigen::VectorXd dense = g.satisfied();
  dense[g.dense_group(group).first_row + 2 * j + 1] = 0.01;  // the lower bound row of that node
  std::vector<double> m(g.search.layout().rows, 0.0);
  add_verification_margins(g.search, g.dense, dense, 1e-5, m);
  const int first = g.search_group(group).first_row;
  EXPECT_EQ(rows_with_margin(m), (std::vector<int>{first + 2 * k + 1, first + 2 * (k + 1) + 1}));
  EXPECT_DOUBLE_EQ(m[first + 2 * k + 1], 0.01 + 2e-5);
}

TEST(VerificationMargins, DoubleSupportRowsFollowTheSingleSupportOnes) {
  Grids g;
  const int group = GaitEvaluator::kTorqueLeg2Hip;
  const int j = 3;  // dense DS node 3 of 97: between search DS nodes 0 and 1
  Eigen::VectorXd dense = g.satisfied();
  const int dense_ss = g.dense.ss_rule().nodes(), search_ss = g.search.ss_rule().nodes();
  dense[g.dense_group(group).first_row + 2 * (dense_ss + j)] = 0.002;
  std::vector<double> m(g.search.layout().rows, 0.0);
  add_verification_margins(g.search, g.dense, dense, 1e-5, m);
  const int first = g.search_group(group).first_row;
  EXPECT_EQ(rows_with_margin(m), (std::vector<int>{first + 2 * search_ss, first + 2 * (search_ss + 1)}));
}

TEST(VerificationMargins, ClearanceNearThePhaseEndGoesToTheFirstRowInward) {
  Grids g;
  const int group = GaitEvaluator::kSwingClearance;  // rows for SS nodes 1 … n−2
  // dense node 2 (s ≈ 0.0006) lies between search nodes 0 and 1, both within s < 0.05 of the start
  Eigen::VectorXd dense = g.satisfied();
  dense[g.dense_group(group).first_row + 2 - 1] = 0.003;
  std::vector<double> m(g.search.layout().rows, 0.0);
  add_verification_margins(g.search, g.dense, dense, 1e-5, m);
  // the first search node with s ≥ 0.05: s_k = (1 − cos(kπ/24))/2 ≥ 0.05 from k = 4 (s_3 = 0.038)
  const int first = g.search_group(group).first_row;
  EXPECT_EQ(rows_with_margin(m), (std::vector<int>{first + 4 - 1}));
  EXPECT_DOUBLE_EQ(m[first + 4 - 1], 0.003 + 2e-5);  // both ends hand it to that row, once
}

TEST(VerificationMargins, DefiningGroupsCountFromZeroAndEqualitiesTakeTheSignedValue) {
  Grids g;
  Eigen::VectorXd dense = g.satisfied();
  const int fpos = GaitEvaluator::kFPositiveSs;
  dense[g.dense_group(fpos).first_row + 60] = 5e-6;  // below the tolerance, above 0
  dense[g.dense_group(GaitEvaluator::kSpeed).first_row] = -3e-5;
  dense[g.dense_group(GaitEvaluator::kSsEndVelocity).first_row] = 0;
  const int torque = GaitEvaluator::kTorqueLeg1Hip;
  dense[g.dense_group(torque).first_row + 10] = 5e-6;  // below the tolerance: no margin
  std::vector<double> m(g.search.layout().rows, 0.0);
  add_verification_margins(g.search, g.dense, dense, 1e-5, m);
  const std::vector<int> rows = rows_with_margin(m);
  ASSERT_EQ(rows.size(), 3u);  // dense node 60 (x = 0.098) lies between search nodes 11 and 12
  EXPECT_EQ(rows[0], g.search_group(fpos).first_row + 11);
  EXPECT_EQ(rows[1], g.search_group(fpos).first_row + 12);
  EXPECT_EQ(rows[2], g.search_group(GaitEvaluator::kSpeed).first_row);
  EXPECT_DOUBLE_EQ(m[rows[2]], -3e-5);
}

}  // namespace
}  // namespace gaitsynth::test

namespace gaitsynth::test {
namespace {

// --- the exchange: dense rows linearized into the search -------------------------------------------

TEST(Exchange, LinearRowsAreTheirValueAndGradientThroughTheVariables) {
  Fixture f;
  Evaluation e = f.ev.make_evaluation();
  f.ev.evaluate_with_gauss_newton(f.p, e);
  NlpProblem problem(f.ev, f.p, NlpProblem::Mode::kFull, 0.0, 100.0);
  problem.precondition(e.gauss_newton, 1e-3);
  NlpProblem::LinearRow row;
  for (int i = 0; i < kParameterCount; ++i) row.gradient[i] = 0.1 * (i + 1) / parameter_scale()[i];
  row.value = -0.25;
  problem.set_linear_rows({row});
  std::mt19937_64 rng(9);
  const Parameters q = perturbed(f.p, 0.05, rng);
  const std::vector<double> x = problem.to_x(q);
  double value = 0;
  std::vector<double> grad(kParameterCount);
  problem.linear_row_values(1, &value, x.data(), grad.data());
  EXPECT_NEAR(value, -0.25 + row.gradient.dot((q - f.p).transpose()), 1e-12);
  for (int i : {0, 7, 17}) {
    std::vector<double> xp = x, xm = x;
    xp[i] += 1e-6;
    xm[i] -= 1e-6;
    double vp = 0, vm = 0;
    problem.linear_row_values(1, &vp, xp.data(), nullptr);
    problem.linear_row_values(1, &vm, xm.data(), nullptr);
    EXPECT_NEAR(grad[i], (vp - vm) / 2e-6, 1e-7) << i;
  }
}

TEST(Exchange, TakesTheDenseRowsNearTheirLimitsButNotTheImmovableOnes) {
  Grids g;
  Evaluation dense = g.dense.make_evaluation();
  dense.g = g.satisfied();
  dense.jacobian.setZero();
  const int torque = g.dense_group(GaitEvaluator::kTorqueLeg1Knee).first_row + 40;
  const int inside = g.dense_group(GaitEvaluator::kTorqueLeg1Hip).first_row + 40;
  const int flat = g.dense_group(GaitEvaluator::kFrictionConeDs).first_row + 3;
  const int clearance_end = g.dense_group(GaitEvaluator::kSwingClearance).first_row;  // s ≈ 0.0002
  const int clearance_mid = g.dense_group(GaitEvaluator::kSwingClearance).first_row + 63;
  dense.g[torque] = 0.004, dense.jacobian(torque, 2) = 1.0;
  dense.g[inside] = -0.02, dense.jacobian(inside, 2) = 1.0;  // outside the band
  dense.g[flat] = 0.0;                                        // no gradient: zero by construction
  dense.g[clearance_end] = 0.001, dense.jacobian(clearance_end, 5) = 1.0;
  dense.g[clearance_mid] = -0.005, dense.jacobian(clearance_mid, 5) = 1.0;
  const std::vector<NlpProblem::LinearRow> rows = linearized_dense_rows(g.dense, dense, 0.01, 3e-5);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_DOUBLE_EQ(rows[0].value, 0.004 + 3e-5);
  EXPECT_EQ(rows[0].gradient[2], 1.0);
  EXPECT_DOUBLE_EQ(rows[1].value, -0.005 + 3e-5);
  EXPECT_EQ(rows[1].gradient[5], 1.0);
}

// --- settling the equalities after a solve ---------------------------------------------------------

// p moved along the speed row's gradient so that the row reads `residual` there (to first order).
Parameters with_speed_residual(const GaitEvaluator& ev, const Parameters& p, double residual) {
  Evaluation e = ev.make_evaluation();
  ev.evaluate_with_gradient(p, e);
  const int row = ev.layout().groups[GaitEvaluator::kSpeed].first_row;
  const Eigen::Matrix<double, 1, kParameterCount> j = e.jacobian.row(row);
  return p + ((residual - e.g[row]) / j.squaredNorm()) * j.transpose();
}

double speed_row(const GaitEvaluator& ev, const Parameters& p) {
  Evaluation e = ev.make_evaluation();
  ev.evaluate(p, e);
  return e.g[ev.layout().groups[GaitEvaluator::kSpeed].first_row];
}

TEST(SettleEqualities, PutsASpeedHeldToTheSolversToleranceBackToRounding) {
  Fixture f;
  const Parameters q = with_speed_residual(f.ev, f.p, 5e-7);
  ASSERT_GT(std::abs(speed_row(f.ev, q)), 1e-7);
  NlpProblem problem(f.ev, q, NlpProblem::Mode::kFull, 0.0, 100.0);
  const Parameters settled = problem.settle_equalities(q);
  EXPECT_LT(std::abs(speed_row(f.ev, settled)), 1e-12);
  EXPECT_LT(((settled - q).cwiseQuotient(parameter_scale())).cwiseAbs().maxCoeff(), 1e-4);  // a small step
}

// A residual the solver did not hold is not one to settle: Newton steps from there once leapt out
// of the region (docs/method.md §12).
TEST(SettleEqualities, LeavesAResidualBeyondTheConstraintToleranceAlone) {
  Fixture f;
  const Parameters q = with_speed_residual(f.ev, f.p, 1e-3);
  ASSERT_GT(std::abs(speed_row(f.ev, q)), 1e-4);
  NlpProblem problem(f.ev, q, NlpProblem::Mode::kFull, 0.0, 100.0);
  EXPECT_EQ(problem.settle_equalities(q), q);
}

// The search problem corrected at p has the dense evaluation's first order there: the criterion's
// gradient and the equality rows' values and gradients; a step away, the correction is linear in it
// and the inequality rows are the search grid's own.
TEST(Exchange, TheCorrectedSearchHasTheDenseFirstOrderWhereItWasMade) {
  Grids g;
  const Parameters p = feasible_optimum().parameters;
  Evaluation search = g.search.make_evaluation(), dense = g.dense.make_evaluation();
  g.search.evaluate_with_gradient(p, search);
  g.dense.evaluate_with_gradient(p, dense);
  const NlpProblem::DenseCorrection c = dense_correction(g.search, search, g.dense, dense, true);
  NlpProblem problem(g.search, p, NlpProblem::Mode::kFull, 0.0, 100.0);
  problem.set_dense_correction(c);
  const Evaluation& at_p = problem.evaluate(problem.to_x(p).data());
  EXPECT_NEAR((at_p.criterion_gradient - dense.criterion_gradient).cwiseAbs().maxCoeff(), 0.0,
              1e-9 * dense.criterion_gradient.cwiseAbs().maxCoeff());
  EXPECT_EQ(at_p.criterion, search.criterion);  // a constant changes no optimum: left out
  int equalities = 0;
  for (size_t gi = 0; gi < g.search.layout().groups.size(); ++gi) {
    const ConstraintGroup& sg = g.search_group(static_cast<int>(gi));
    if (sg.kind != ConstraintKind::kEquality) continue;
    for (int k = 0; k < sg.rows; ++k, ++equalities) {
      const int r = sg.first_row + k, d = g.dense_group(static_cast<int>(gi)).first_row + k;
      EXPECT_NEAR(at_p.g[r], dense.g[d], 1e-14) << sg.name;
      EXPECT_NEAR((at_p.jacobian.row(r) - dense.jacobian.row(d)).cwiseAbs().maxCoeff(), 0.0, 1e-12) << sg.name;
    }
  }
  EXPECT_EQ(equalities, static_cast<int>(c.rows.size()));
  EXPECT_GE(equalities, 2);
  std::mt19937_64 rng(3);
  const Parameters q = perturbed(p, 0.02, rng);
  Evaluation search_q = g.search.make_evaluation();
  g.search.evaluate_with_gradient(q, search_q);
  const Evaluation& at_q = problem.evaluate(problem.to_x(q).data());
  const Eigen::Matrix<double, 1, kParameterCount> dq = (q - p).transpose();
  EXPECT_NEAR(at_q.criterion, search_q.criterion + c.criterion_gradient.dot(dq), 1e-9 * search_q.criterion);
  const int speed = g.search_group(GaitEvaluator::kSpeed).first_row;
  const size_t k = std::find(c.rows.begin(), c.rows.end(), speed) - c.rows.begin();
  ASSERT_LT(k, c.rows.size());
  EXPECT_NEAR(at_q.g[speed], search_q.g[speed] + c.values[k] + c.gradients[k].dot(dq), 1e-12);
  const int torque = g.search_group(GaitEvaluator::kTorqueLeg1Knee).first_row + 5;
  EXPECT_EQ(at_q.g[torque], search_q.g[torque]);
}

TEST(Exchange, EqualityOffsetsAreTheSignedDenseValues) {
  Grids g;
  Eigen::VectorXd dense = g.satisfied();
  dense[g.dense_group(GaitEvaluator::kSpeed).first_row] = 2e-5;
  dense[g.dense_group(GaitEvaluator::kSsEndVelocity).first_row] = -1e-6;
  dense[g.dense_group(GaitEvaluator::kTorqueLeg1Knee).first_row] = 0.5;  // an inequality: ignored
  std::vector<double> offsets(g.search.layout().rows, 0.0);
  offsets[g.search_group(GaitEvaluator::kSpeed).first_row] = 1e-5;
  add_equality_offsets(g.search, g.dense, dense, offsets);
  EXPECT_DOUBLE_EQ(offsets[g.search_group(GaitEvaluator::kSpeed).first_row], 3e-5);
  EXPECT_DOUBLE_EQ(offsets[g.search_group(GaitEvaluator::kSsEndVelocity).first_row], -1e-6);
  EXPECT_EQ(rows_with_margin(offsets).size(), 2u);
}

}  // namespace
}  // namespace gaitsynth::test
