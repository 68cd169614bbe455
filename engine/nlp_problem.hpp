// The optimizer's NLP adapter: one NLopt problem over scaled variables x, p = origin + T x, where T
// is the diagonal of parameter scales or, when a curvature estimate is given, a preconditioner that
// makes the criterion's Hessian about the identity in x (docs/method.md §12), with an evaluation
// cache (objective and constraint callbacks at the same x share one evaluation), the projection
// (31) for points where the half step cannot be computed, a working set of near-active rows and
// the best point seen that satisfied every row.
#pragma once

#include <array>
#include <functional>
#include <optional>
#include <vector>

#include <nlopt.hpp>

#include "engine/gait.hpp"

namespace gaitsynth {

// Typical size of each parameter around a point (the parameter table's scales). The two α̇ take
// the size of their own value: slow gaits have slow α̇, and a fixed scale leaves SLSQP badly
// conditioned there.
Parameters search_scale(const Parameters& at);

// Thrown out of NLopt's callbacks when the run must stop (cancel or time limit).
class StopRequested : public std::exception {};
// A full-problem solve has stalled when the best point that satisfies every row has not improved by
// kStallImprovement (relative) over the last kStallWindow evaluations: SLSQP's own criterion
// tolerance is tight (kStageCriterionTolerance) and along the edge of the computable region (slow
// gaits, docs/method.md §12) its steps gain 1e-8 each for hundreds of evaluations. The callbacks
// then stop NLopt (which reports any exception as a failure: NlpProblem::stalled() tells).
class Stalled : public std::exception {};
inline constexpr int kStallWindow = 50;
inline constexpr double kStallImprovement = 1e-6;

class NlpProblem {
 public:
  // kReachLevels: the nearest point where levels 0..max_level hold (stage 1); kProject: the
  // nearest point where the step is computable (31); kFull: the whole problem.
  enum class Mode { kReachLevels, kProject, kFull };

  NlpProblem(const GaitEvaluator& ev, const Parameters& origin, Mode mode, double margin, double criterion_scale,
             int max_level = 4);

  // Rows linear in p, value + gradient·(p − origin) ≤ 0: the dense verification's own rows near
  // activity, linearized where the stage starts (docs/method.md §12).
  struct LinearRow {
    Eigen::Matrix<double, 1, kParameterCount> gradient;
    double value = 0;
  };
  void set_linear_rows(std::vector<LinearRow> rows) { linear_rows_ = std::move(rows); }

  // The dense, exact evaluation's first order at the origin less the search grid's, added to the
  // search grid's criterion (its gradient: a constant changes no optimum) and to its equality rows
  // (value and gradient): where the two grids differ smoothly (the quadrature of a slow gait's SS
  // duration, the criterion's), the search's optimum then meets the dense problem's first-order
  // conditions (docs/method.md §12). Its inequalities are the exchange's linear rows.
  struct DenseCorrection {
    Eigen::Matrix<double, 1, kParameterCount> criterion_gradient = Eigen::Matrix<double, 1, kParameterCount>::Zero();
    std::vector<int> rows;  // equality rows of the search layout
    std::vector<double> values;
    std::vector<Eigen::Matrix<double, 1, kParameterCount>> gradients;
  };
  void set_dense_correction(DenseCorrection correction) { correction_ = std::move(correction); }

  // Per-row margins (rows ≤ −margin), learned from the dense verification (engine/semi_infinite.hpp):
  // they absorb what the search grid cannot see between its nodes. An equality's margin is a signed
  // offset (row + offset = 0).
  void set_row_margins(const std::vector<double>& margins);

  // Working set: only rows above −threshold go to the solver; the others are checked after each
  // solve and added when violated. Returns whether the set grew.
  bool update_working_set(const Evaluation& e, double threshold);

  // Variables preconditioned by the curvature estimate H (∂²C/∂p², e.g. Gauss–Newton): T is chosen
  // so that Tᵀ (H / criterion_scale) T + floor·I ≈ I in the parameter scales, so SLSQP's first
  // quasi-Newton model (the identity) is already close and its steps need not be learnt.
  void precondition(const ParameterMatrix& hessian, double floor);
  // The search box in p (the parameter bounds, a trust region): NLopt's bounds while T is
  // diagonal, linear rows otherwise.
  void set_box(const Parameters& lo, const Parameters& hi);

  Parameters to_p(const double* x) const;
  std::vector<double> to_x(const Parameters& p) const;

  // Evaluation (with gradient) at x, cached.
  const Evaluation& evaluate(const double* x);

  // NLopt callbacks.
  double objective(const double* x, double* grad);
  void constraints(const std::vector<int>& rows, bool inequality, unsigned m, double* result, const double* x,
                   double* grad);
  void linear_row_values(unsigned m, double* result, const double* x, double* grad) const;
  // Hands objective and constraints (the current working set) to `opt`.
  void attach(nlopt::opt& opt);

  // Newton steps onto the equality rows (with their offsets) from p, of least norm in the scaled
  // parameters: SLSQP may stop with the speed or the SS end rate held to its tolerance only, and
  // those are what the trajectory's speed and velocity continuity are made of. Returns p itself if
  // an equality is further than kConstraintTolerance from its value there, or the steps would end
  // undefined or leave a row outside kSearchTolerance that held there before.
  Parameters settle_equalities(const Parameters& p, int steps = 2);

  // Every row of `e` (evaluated at `at`) within its margin, and every linear row at `at`, to
  // kSearchTolerance.
  bool within_tolerance(const Evaluation& e, const Parameters& at) const;
  // within_tolerance at x, with the (cached) evaluation there.
  bool holds(const double* x);
  // The best point seen that satisfied every row (SLSQP's last iterate need not be it).
  std::optional<Parameters> best_feasible() const;

  const std::vector<int>& inequality_rows() const { return inequality_rows_; }
  const std::vector<int>& equality_rows() const { return equality_rows_; }
  int evaluations() const { return evaluations_; }
  const Parameters& scale() const { return scale_; }
  bool preconditioned() const { return preconditioned_; }
  bool stalled() const { return stalled_; }
  void set_last_defined(const Parameters& p) { last_defined_ = p, have_defined_ = true; }

  // Hooks set by the stage pipeline: every evaluation of this problem, and the evaluations of each
  // projection's inner solve (31), counted as work but not reported as iterates.
  std::function<void(const Evaluation&, int)> on_evaluation;
  std::function<void(int)> on_projection;
  std::function<bool()> should_stop;

 private:
  // In the full problem, the rows that define the step keep at least kDefiningRowMargin.
  void hold_defining_rows_inside();
  void check_stop();
  void box_rows(unsigned m, double* result, const double* x, double* grad) const;
  bool linear_rows_hold(const Parameters& p) const;
  void project(const Parameters& p0);
  void evaluate_corrected(const Parameters& p, Evaluation& e) const;
  void apply_correction(const Parameters& p, Evaluation& e) const;

  const GaitEvaluator& ev_;
  Evaluation e_;
  Parameters origin_, scale_;
  ParameterMatrix T_, T_inverse_;  // p = origin + T x
  bool preconditioned_ = false;
  Parameters box_lo_, box_hi_;
  std::vector<LinearRow> linear_rows_;
  DenseCorrection correction_;
  Parameters evaluated_p_ = Parameters::Zero();  // where e_ was evaluated
  bool have_box_ = false;
  Mode mode_;
  double margin_, c_scale_;
  std::vector<double> row_margin_;
  std::vector<int> inequality_rows_, equality_rows_, defining_rows_, all_inequality_rows_;
  bool working_set_active_ = false;
  std::array<double, kParameterCount> x_cached_{};
  bool have_ = false;
  int evaluations_ = 0;
  Parameters last_defined_ = Parameters::Zero();
  bool have_defined_ = false;
  Parameters last_projection_ = Parameters::Zero();  // where the last projection (31) landed
  bool have_projection_ = false;
  double best_criterion_;
  Parameters best_p_ = Parameters::Zero();
  // the best criterion when it last improved by kStallImprovement, and the evaluation it did at
  double progress_criterion_;
  int progress_evaluation_ = 0;
  bool stalled_ = false;
};

}  // namespace gaitsynth
