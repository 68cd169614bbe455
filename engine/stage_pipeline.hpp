// The stages of one optimization from one starting point (docs/method.md §12):
// levels 0–4 one after another (the paper's Fig. 3), the full problem over the friction-smoothing
// continuation, then verification on the dense exact grid with its fallbacks.
#pragma once

#include <chrono>

#include "engine/nlp_problem.hpp"
#include "engine/optimizer.hpp"

namespace gaitsynth {

struct StageResult {
  Parameters p = Parameters::Zero();
  int evaluations = 0;
  bool cancelled = false, timed_out = false;
  bool converged = false;  // the solver's own convergence test fired (not the evaluation budget)
};

// The full problem's variables are preconditioned by the Gauss–Newton Hessian of C_Γ at each
// stage's start (docs/method.md §12); the floor, relative to the plain parameter scales, bounds the
// steps the first model allows along directions the criterion hardly bends (the constraints decide
// there). Measured on the 0.1–0.8 m/s sweep: 1e-2 costs 14 % more evaluations, 1e-4 leaps out of
// the region. 0 turns preconditioning off.
inline constexpr double kDefaultPreconditionerFloor = 1e-3;

// What a stage adds to the plain problem on its grid.
struct StageOptions {
  double trust = 0;  // > 0: every scaled variable within ±trust of the start (refinement stages)
  const std::vector<double>* row_margins = nullptr;  // NlpProblem::set_row_margins
  double preconditioner_floor = kDefaultPreconditionerFloor;
  // The exchange (docs/method.md §12): the dense rows near activity, linearized, and the dense
  // evaluation's first order less the search grid's at the start.
  const std::vector<NlpProblem::LinearRow>* linear_rows = nullptr;
  const NlpProblem::DenseCorrection* dense_correction = nullptr;
};

class StagePipeline {
 public:
  StagePipeline(const OptimizeRequest& request, const ProgressCallback& progress, const CancelToken* cancel);

  // The whole pipeline from p0; `start_index` is reported in the progress (0 = default or warm start).
  OptimizeResult from_start(const Parameters& p0, int start_index);

  EvaluationSettings search_settings(double smoothing, int ss_intervals, int ds_intervals) const;
  double elapsed() const;
  bool stop_requested() const;
  long evaluations() const { return evaluations_; }

 private:
  StageResult run_stage(const GaitEvaluator& ev, const Parameters& start_p, NlpProblem::Mode mode, int level,
                        const StageOptions& options = {});
  void verify(const Parameters& p, OptimizeResult& r, std::vector<double>* group_values = nullptr);
  OptimizeResult finish(const Parameters& p, OptimizeResult& r, const StageResult& s);
  double remaining() const;

  const OptimizeRequest& request_;
  const ProgressCallback& progress_;
  const CancelToken* cancel_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  long evaluations_ = 0;
  int start_index_ = 0;
  // The exact-law, dense-grid evaluator every answer is checked with, built once per run.
  const GaitEvaluator verifier_;
  Evaluation verified_;
};

}  // namespace gaitsynth
