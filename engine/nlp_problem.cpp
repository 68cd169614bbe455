#include "engine/nlp_problem.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numeric>

namespace gaitsynth {

namespace {
// Diagnostics on stderr, one line per evaluation: GAITSYNTH_DEBUG_EVAL.
const bool kDebugEvaluations = std::getenv("GAITSYNTH_DEBUG_EVAL") != nullptr;
// Evaluations of the inner solve of the projection (31).
constexpr int kProjectionEvaluations = 60;
// The inner solve of the projection (31) stops when its step is this small relative to the point:
// the point only anchors a first-order extrapolation. Measured: 1e-8 took about 15 evaluations a
// projection, 1e-5 about 8 for the same answers (a cold 0.1 m/s optimum 1.49 → 1.20 s, 0.8 m/s
// 0.48 → 0.31 s); 1e-3 lost the 0.8 m/s optimum (C_Γ +0.3 %).
constexpr double kProjectionStepTolerance = 1e-5;
}  // namespace

Parameters search_scale(const Parameters& at) {
  Parameters v = parameter_scales();
  for (int i : {kAlphaDotIss, kAlphaDotFss}) v[i] = std::clamp(std::abs(at[i]), 0.05, 0.5);
  return v;
}

NlpProblem::NlpProblem(const GaitEvaluator& ev, const Parameters& origin, Mode mode, double margin,
                       double criterion_scale, int max_level)
    : ev_(ev),
      e_(ev.make_evaluation()),
      origin_(origin),
      scale_(search_scale(origin)),
      mode_(mode),
      margin_(margin),
      c_scale_(criterion_scale),
      best_criterion_(std::numeric_limits<double>::infinity()),
      progress_criterion_(std::numeric_limits<double>::infinity()) {
  T_ = scale_.asDiagonal();
  T_inverse_ = scale_.cwiseInverse().asDiagonal();
  for (const ConstraintGroup& g : ev.layout().groups) {
    if (mode == Mode::kReachLevels && g.level > max_level) continue;
    if (mode == Mode::kProject && !g.required_for_evaluation) continue;
    for (int r = 0; r < g.rows; ++r)
      (g.kind == ConstraintKind::kEquality ? equality_rows_ : inequality_rows_).push_back(g.first_row + r);
  }
  for (const ConstraintGroup& g : ev.layout().groups)
    if (g.required_for_evaluation)
      for (int r = 0; r < g.rows; ++r) defining_rows_.push_back(g.first_row + r);
  all_inequality_rows_ = inequality_rows_;
  row_margin_.assign(ev.layout().rows, margin);
  for (const ConstraintGroup& g : ev.layout().groups)
    if (g.kind == ConstraintKind::kEquality)
      for (int r = 0; r < g.rows; ++r) row_margin_[g.first_row + r] = 0;
  hold_defining_rows_inside();
}

void NlpProblem::hold_defining_rows_inside() {
  if (mode_ != Mode::kFull) return;
  for (int r : defining_rows_) row_margin_[r] = std::max(row_margin_[r], kDefiningRowMargin);
}

void NlpProblem::set_row_margins(const std::vector<double>& margins) {
  for (const ConstraintGroup& g : ev_.layout().groups)
    for (int r = g.first_row; r < g.first_row + g.rows; ++r)
      row_margin_[r] = (g.kind == ConstraintKind::kEquality ? 0.0 : margin_) + margins[r];
  hold_defining_rows_inside();
}

// SLSQP's cost grows with the number of rows, and most rows (joint rates, torque template, far-off
// stops) are far from active.
bool NlpProblem::update_working_set(const Evaluation& e, double threshold) {
  std::vector<char> in(e.g.size(), 0);
  if (working_set_active_)
    for (int r : inequality_rows_) in[r] = 1;
  bool grew = false;
  std::vector<int> rows;
  for (int r : all_inequality_rows_) {
    const bool near = e.g[r] > -threshold;
    if (in[r] || near) rows.push_back(r);
    if (!in[r] && near && working_set_active_) grew = true;
  }
  inequality_rows_ = rows;
  working_set_active_ = true;
  if (grew) progress_evaluation_ = evaluations_;  // a new problem: its own window
  return grew;
}

void NlpProblem::precondition(const ParameterMatrix& hessian, double floor) {
  const ParameterMatrix S = scale_.asDiagonal();
  ParameterMatrix M = S * hessian * S / c_scale_;
  M = 0.5 * (M + M.transpose()).eval();
  M.diagonal().array() += floor;
  const Eigen::LLT<ParameterMatrix> llt(M);
  if (llt.info() != Eigen::Success) return;  // keep the diagonal scales
  // M = L Lᵀ; x = Lᵀ (S⁻¹ (p − origin)) has the Hessian L⁻¹ M L⁻ᵀ = I
  const ParameterMatrix L_inverse_t = llt.matrixU().solve(ParameterMatrix::Identity());
  T_ = S * L_inverse_t;
  T_inverse_ = ParameterMatrix(llt.matrixU()) * scale_.cwiseInverse().asDiagonal();
  preconditioned_ = true;
}

void NlpProblem::set_box(const Parameters& lo, const Parameters& hi) {
  // the start (x = 0) itself stays admissible
  box_lo_ = lo.cwiseMin(origin_);
  box_hi_ = hi.cwiseMax(origin_);
  have_box_ = true;
}

Parameters NlpProblem::to_p(const double* x) const {
  return origin_ + T_ * Eigen::Map<const Parameters>(x);
}

std::vector<double> NlpProblem::to_x(const Parameters& p) const {
  std::vector<double> x(kParameterCount);
  Eigen::Map<Parameters>(x.data()) = T_inverse_ * (p - origin_);
  return x;
}

const Evaluation& NlpProblem::evaluate(const double* x) {
  if (have_ && std::equal(x, x + kParameterCount, x_cached_.begin())) return e_;
  std::copy(x, x + kParameterCount, x_cached_.begin());
  const Parameters p = to_p(x);
  evaluated_p_ = p;
  ev_.evaluate_with_gradient(p, e_);
  // Near the edge of the computable region (the optimum of slow gaits lies on f > 0 and α̇ < 0 in
  // SS) the true functions are used a little beyond the limits: projecting there would hand SLSQP
  // a kinked, first-order model at every step across the edge, and it creeps.
  if (mode_ == Mode::kFull && !e_.computable) project(p);
  if (mode_ == Mode::kFull && e_.computable) last_defined_ = p, have_defined_ = true;
  apply_correction(p, e_);
  have_ = true;
  ++evaluations_;
  if (kDebugEvaluations) {
    double worst = -1e300;
    for (int r : inequality_rows_) worst = std::max(worst, e_.g[r] + row_margin_[r]);
    for (int r : equality_rows_) worst = std::max(worst, std::abs(e_.g[r] + row_margin_[r]));
    std::fprintf(stderr, "  eval %d C=%.9g viol=%.3g defined=%d%s\n", evaluations_, e_.criterion, worst, e_.defined,
                 mode_ == Mode::kProject ? " (projection)" : "");
  }
  if (mode_ == Mode::kFull && e_.defined && within_tolerance(e_, p) && e_.criterion < best_criterion_) {
    best_criterion_ = e_.criterion;
    best_p_ = p;
    if (!(best_criterion_ >= progress_criterion_ - kStallImprovement * std::abs(progress_criterion_)))
      progress_criterion_ = best_criterion_, progress_evaluation_ = evaluations_;
  }
  if (on_evaluation) on_evaluation(e_, evaluations_);
  return e_;
}

void NlpProblem::apply_correction(const Parameters& p, Evaluation& e) const {
  const Eigen::Matrix<double, 1, kParameterCount> dp = (p - origin_).transpose();
  e.criterion += correction_.criterion_gradient.dot(dp);
  e.criterion_gradient += correction_.criterion_gradient;
  for (size_t k = 0; k < correction_.rows.size(); ++k) {
    const int r = correction_.rows[k];
    e.g[r] += correction_.values[k] + correction_.gradients[k].dot(dp);
    e.jacobian.row(r) += correction_.gradients[k];
  }
}

void NlpProblem::evaluate_corrected(const Parameters& p, Evaluation& e) const {
  ev_.evaluate_with_gradient(p, e);
  apply_correction(p, e);
}

void NlpProblem::check_stop() {
  if (should_stop && should_stop()) throw StopRequested();
  stalled_ = mode_ == Mode::kFull && progress_criterion_ < std::numeric_limits<double>::infinity() &&
             evaluations_ - progress_evaluation_ > kStallWindow;
  if (stalled_) throw Stalled();
}

double NlpProblem::objective(const double* x, double* grad) {
  check_stop();
  if (mode_ != Mode::kFull) {  // (31): the nearest point (to the origin) where the constraints hold
    double v = 0;
    for (int i = 0; i < kParameterCount; ++i) {
      v += x[i] * x[i];
      if (grad) grad[i] = 2 * x[i];
    }
    return v;
  }
  const Evaluation& e = evaluate(x);
  if (grad) {
    Eigen::Map<Eigen::Matrix<double, 1, kParameterCount>> g(grad);
    g = e.criterion_gradient * T_ / c_scale_;
  }
  return e.criterion / c_scale_;
}

void NlpProblem::constraints(const std::vector<int>& rows, bool inequality, unsigned m, double* result,
                             const double* x, double* grad) {
  check_stop();
  const Evaluation& e = evaluate(x);
  for (unsigned k = 0; k < m; ++k) {
    const int r = rows[k];
    result[k] = e.g[r] + row_margin_[r];
    if (grad) {
      Eigen::Map<Eigen::Matrix<double, 1, kParameterCount>> row(grad + k * kParameterCount);
      if (preconditioned_) row = e.jacobian.row(r) * T_;
      else row = e.jacobian.row(r).cwiseProduct(scale_.transpose());
    }
  }
}

void NlpProblem::linear_row_values(unsigned m, double* result, const double* x, double* grad) const {
  const Parameters dp = to_p(x) - origin_;
  for (unsigned k = 0; k < m; ++k) {
    const LinearRow& row = linear_rows_[k];
    result[k] = row.value + row.gradient.dot(dp.transpose());
    if (grad) {
      Eigen::Map<Eigen::Matrix<double, 1, kParameterCount>> g(grad + k * kParameterCount);
      g = row.gradient * T_;
    }
  }
}

bool NlpProblem::linear_rows_hold(const Parameters& p) const {
  const Parameters dp = p - origin_;
  for (const LinearRow& row : linear_rows_)
    if (row.value + row.gradient.dot(dp.transpose()) > kSearchTolerance) return false;
  return true;
}

// The box lo ≤ p ≤ hi as 2·18 linear rows in x, each in the parameter's scale.
void NlpProblem::box_rows(unsigned m, double* result, const double* x, double* grad) const {
  const Parameters p = to_p(x);
  for (int i = 0; i < kParameterCount; ++i) {
    result[2 * i] = (p[i] - box_hi_[i]) / scale_[i];
    result[2 * i + 1] = (box_lo_[i] - p[i]) / scale_[i];
    if (grad) {
      Eigen::Map<Eigen::Matrix<double, 1, kParameterCount>>(grad + 2 * i * kParameterCount) = T_.row(i) / scale_[i];
      Eigen::Map<Eigen::Matrix<double, 1, kParameterCount>>(grad + (2 * i + 1) * kParameterCount) =
          -T_.row(i) / scale_[i];
    }
  }
}

void NlpProblem::attach(nlopt::opt& opt) {
  if (!linear_rows_.empty())
    opt.add_inequality_mconstraint(
        [](unsigned m, double* r, unsigned, const double* x, double* g, void* d) {
          static_cast<const NlpProblem*>(d)->linear_row_values(m, r, x, g);
        },
        this, std::vector<double>(linear_rows_.size(), kSolverInequalityTolerance));
  if (have_box_) {
    if (!preconditioned_) {
      std::vector<double> xlo(kParameterCount), xhi(kParameterCount);
      for (int i = 0; i < kParameterCount; ++i) {
        xlo[i] = (box_lo_[i] - origin_[i]) / scale_[i];
        xhi[i] = (box_hi_[i] - origin_[i]) / scale_[i];
      }
      opt.set_lower_bounds(xlo);
      opt.set_upper_bounds(xhi);
    } else {
      opt.add_inequality_mconstraint(
          [](unsigned m, double* r, unsigned, const double* x, double* g, void* d) {
            static_cast<const NlpProblem*>(d)->box_rows(m, r, x, g);
          },
          this, std::vector<double>(2 * kParameterCount, kSolverInequalityTolerance));
    }
  }
  opt.set_min_objective(
      [](unsigned, const double* x, double* g, void* d) { return static_cast<NlpProblem*>(d)->objective(x, g); },
      this);
  opt.add_inequality_mconstraint(
      [](unsigned m, double* r, unsigned, const double* x, double* g, void* d) {
        auto* pr = static_cast<NlpProblem*>(d);
        pr->constraints(pr->inequality_rows_, true, m, r, x, g);
      },
      this, std::vector<double>(inequality_rows_.size(), kSolverInequalityTolerance));
  if (!equality_rows_.empty())
    opt.add_equality_mconstraint(
        [](unsigned m, double* r, unsigned, const double* x, double* g, void* d) {
          auto* pr = static_cast<NlpProblem*>(d);
          pr->constraints(pr->equality_rows_, false, m, r, x, g);
        },
        this, std::vector<double>(equality_rows_.size(), kSolverEqualityTolerance));
}

bool NlpProblem::within_tolerance(const Evaluation& e, const Parameters& at) const {
  for (int r : all_inequality_rows_)
    if (e.g[r] + row_margin_[r] > kSearchTolerance) return false;
  for (int r : equality_rows_)
    if (std::abs(e.g[r] + row_margin_[r]) > kSearchTolerance) return false;
  return linear_rows_hold(at);
}

bool NlpProblem::holds(const double* x) { return within_tolerance(evaluate(x), to_p(x)); }

Parameters NlpProblem::settle_equalities(const Parameters& p0, int steps) {
  if (equality_rows_.empty()) return p0;
  const int m = static_cast<int>(equality_rows_.size());
  // the cached evaluation is p0's when SLSQP ended there (the usual case): no need to repeat it
  const bool cached = have_ && evaluated_p_ == p0;
  Evaluation e = cached ? e_ : ev_.make_evaluation();
  if (!cached) evaluate_corrected(p0, e);
  const bool held = e.defined && within_tolerance(e, p0);
  Parameters p = p0;
  for (int step = 0; step < steps; ++step) {
    Eigen::VectorXd h(m);
    Eigen::MatrixXd J(m, kParameterCount);
    for (int k = 0; k < m; ++k) {
      const int r = equality_rows_[k];
      h[k] = e.g[r] + row_margin_[r];
      J.row(k) = e.jacobian.row(r).cwiseProduct(scale_.transpose());
    }
    if (h.cwiseAbs().maxCoeff() < 1e-13) break;
    // a residual SLSQP did not hold to its tolerance is not one to settle: Newton steps from far
    // outside leapt out of the region (0.05 m/s, the dense speed 177 scaled units away)
    if (step == 0 && h.cwiseAbs().maxCoeff() > kConstraintTolerance) return p0;
    // least-norm step in the scaled parameters: dx = −Jᵀ (J Jᵀ)⁻¹ h
    const Eigen::VectorXd dx = -J.transpose() * (J * J.transpose()).ldlt().solve(h);
    p += scale_.cwiseProduct(dx);
    evaluate_corrected(p, e);
    ++evaluations_;
    if (on_evaluation) on_evaluation(e, evaluations_);
  }
  if (!e.defined || (held && !within_tolerance(e, p))) return p0;
  return p;
}

std::optional<Parameters> NlpProblem::best_feasible() const {
  if (best_criterion_ == std::numeric_limits<double>::infinity()) return std::nullopt;
  return best_p_;
}

// The projection (31) for an undefined point p0: the nearest defined p_M, reached by a small inner
// solve, then every value is its first-order extrapolation from p_M (the defining rows keep their
// true values at p0), so the solver sees continuous, finite functions.
void NlpProblem::project(const Parameters& p0) {
  if (!have_defined_) return;  // nothing to project onto: keep the finite safeguarded values
  NlpProblem inner(ev_, p0, Mode::kProject, kProjectionMargin, 1.0);
  inner.should_stop = should_stop;  // a cancel or the time limit stops the inner solve at its next evaluation
  nlopt::opt opt(nlopt::LD_SLSQP, kParameterCount);
  inner.attach(opt);
  opt.set_maxeval(kProjectionEvaluations);
  opt.set_xtol_rel(kProjectionStepTolerance);
  // From the last defined point, or from where the last projection landed when that is less than
  // half as far (the projections of one line search lie close together). Measured on 4 random
  // starts at 0.4 m/s: 14626 → 5332 evaluations (6.2 → 2.5 s); from the nearer of the two always:
  // 4427, but the cold 0.8 m/s optimum then took another path, 547 → 2228 evaluations, C_Γ +0.4 %.
  std::vector<double> x = inner.to_x(last_defined_);
  if (have_projection_) {
    const std::vector<double> x_last = inner.to_x(last_projection_);
    const auto norm2 = [](const std::vector<double>& v) { return std::inner_product(v.begin(), v.end(), v.begin(), 0.0); };
    if (norm2(x_last) < 0.25 * norm2(x)) x = x_last;
  }
  double f;
  try {
    opt.optimize(x, f);
  } catch (const std::exception&) {
    // the inner solve's last point is still the best guess of p_M: checked just below
  }
  if (should_stop && should_stop()) {  // the outer solve stops at its next callback: e_ keeps its safeguarded values
    if (on_projection) on_projection(inner.evaluations());
    return;
  }
  Parameters pm = inner.to_p(x.data());
  Evaluation em = inner.evaluate(x.data());  // cached when the solve ended where it last evaluated
  if (!em.computable) {
    pm = last_defined_;
    ev_.evaluate_with_gradient(pm, em);
  } else {
    last_projection_ = pm, have_projection_ = true;
  }
  if (on_projection) on_projection(inner.evaluations() + (em.computable ? 0 : 1));
  const Parameters dp = p0 - pm;
  std::vector<bool> keep(e_.g.size(), false);
  for (int r : defining_rows_) keep[r] = true;
  for (int r = 0; r < e_.g.size(); ++r) {
    if (keep[r]) continue;
    e_.g[r] = em.g[r] + em.jacobian.row(r).dot(dp.transpose());
    e_.jacobian.row(r) = em.jacobian.row(r);
  }
  e_.criterion = em.criterion + em.criterion_gradient.dot(dp.transpose());
  e_.criterion_gradient = em.criterion_gradient;
}

}  // namespace gaitsynth
