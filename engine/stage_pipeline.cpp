#include "engine/stage_pipeline.hpp"

#include "engine/semi_infinite.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <optional>
#include <string>

namespace gaitsynth {

namespace {

using Clock = std::chrono::steady_clock;

// Diagnostics on stderr, one line per stage: GAITSYNTH_DEBUG_OPT.
const bool kDebugStages = std::getenv("GAITSYNTH_DEBUG_OPT") != nullptr;

// Rounds of verification-driven group margins on the search grid.
constexpr int kMarginRounds = 3;
// Exchange rounds, and how close to its limit (scaled rows) a dense row must be to join the search
// linearized (the rows further inside are left to the search grid's own rows).
constexpr int kExchangeRounds = 3;
constexpr double kExchangeBand = 0.01;

// How far the exchange is carried (docs/method.md §12).
struct ExchangePolicy {
  // each linearized row is held this far inside its limit (scaled), for the linearization's own
  // error (a few 1e-5 after one step)
  double pad;
  // the dense criterion's and equalities' gradients replace the search grid's
  // (NlpProblem::DenseCorrection; the equalities' values are corrected either way)
  bool correct_gradients;
  // a round that linearized the dense rows where they were violated by more than this ends a step
  // away from where they were linearized, at the linearized rows' optimum rather than the dense
  // problem's: one more round linearizes them there
  double relinearize_violation;
};

// Without Coulomb friction every dense row and the criterion are smooth, and the exchange is carried
// to the dense problem's own optimum: measured from 0.1 to 0.8 m/s (by 0.05) at most 0.006 % above
// the optimum searched on the dense grid itself, where pad 3e-5, the search grid's criterion and
// one linearization had left 0.034 % at 0.1 m/s (the pad: the active joint stop's multiplier is
// large there) and 0.019 % at 0.55 (its search ended 0.02 outside the dense normal force).
// With the exact Coulomb law the rows have kinks where a joint's rate crosses zero, the exact
// criterion's gradient misleads and the answer is set by the friction smoothing (docs/method.md
// §12): the exchange stops at the first verified point, the pad saving a round (0.3 m/s cold: 87
// evaluations; 102 with the pad 0 and the second linearization, 149 with the gradients' correction
// too, and no closer to the dense grid's optimum).
ExchangePolicy exchange_policy(bool coulomb_friction) {
  if (coulomb_friction)
    return {.pad = 3 * kConstraintTolerance, .correct_gradients = false, .relinearize_violation = HUGE_VAL};
  return {.pad = 0, .correct_gradients = true, .relinearize_violation = 1e-3};
}

// Smoothing of the last polish: small enough that the exact law's verification agrees within
// tolerance, large enough that SLSQP still sees a differentiable problem.
constexpr double kPolishSmoothing = 0.005;
// NLopt 2.7.1's SLSQP may stop on ftol/xtol at an infeasible iterate: restarts from there.
constexpr int kMaxRestarts = 4;
constexpr int kMaxWorkingSetRounds = 4;
constexpr double kWorkingSetThreshold = 0.3;  // scaled rows below −0.3 wait outside the working set
// The criterion is scaled so that its gradient in the scaled variables starts at this size:
// SLSQP's first step is a gradient step (identity Hessian), which must not leap across the strongly
// nonlinear region around the start.
constexpr double kInitialSlope = 0.05;
constexpr double kRefinementTrust = 1.0;  // scaled units: refinement stages only correct
// Relative disagreement of the search grid's criterion and the verified one above which a feasible
// result is polished on the dense grid: measured 0.24 % at 0.3 m/s (no polish), 0.7 % at 0.1 m/s
// (where the polish takes it from 3910.7 to 3902.9 N²·m·s for 200 dense evaluations).
constexpr double kPolishBias = 0.005;
// A preconditioned stage that ends where the step is undefined, or with its criterion above this
// many times its start's, is run again with the plain scales: far from an optimum (the default
// guess on a coarse grid, a study cell) the first preconditioned steps once leapt into a region
// where the step is defined but absurd (C_Γ 10⁸ from 1.8·10⁴); run again, the cell ended feasible.
constexpr double kPreconditionedRiseLimit = 2.0;

}  // namespace

StagePipeline::StagePipeline(const OptimizeRequest& request, const ProgressCallback& progress,
                             const CancelToken* cancel)
    : request_(request),
      progress_(progress),
      cancel_(cancel),
      verifier_(request.robot, request.limits, verification_settings(request)),
      verified_(verifier_.make_evaluation()) {}

double StagePipeline::elapsed() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
double StagePipeline::remaining() const { return request_.solver.time_limit_s - elapsed(); }
bool StagePipeline::stop_requested() const { return (cancel_ && cancel_->is_cancelled()) || remaining() <= 0; }

EvaluationSettings StagePipeline::search_settings(double smoothing, int ss_intervals, int ds_intervals) const {
  EvaluationSettings s;
  s.speed = request_.speed;
  s.ss_intervals = ss_intervals;
  s.ds_intervals = ds_intervals;
  s.friction_smoothing = smoothing;
  s.coulomb_friction = request_.coulomb_friction;
  s.transitions = request_.transitions;
  return s;
}

StageResult StagePipeline::run_stage(const GaitEvaluator& ev, const Parameters& start_p, NlpProblem::Mode mode,
                                     int level, const StageOptions& options) {
  const bool full = mode == NlpProblem::Mode::kFull;
  const Robot& robot = request_.robot;
  double c_scale = 0.1 * std::pow(robot.total_mass() * robot.gravity * robot.leg_length(), 2);
  bool start_defined = false;
  Evaluation e0 = ev.make_evaluation();
  if (full) {
    ev.evaluate_with_gauss_newton(start_p, e0);
    start_defined = e0.computable;
    if (e0.computable) {
      const Parameters scale = search_scale(start_p);
      double slope = 0;
      for (int i = 0; i < kParameterCount; ++i) slope = std::max(slope, std::abs(e0.criterion_gradient[i] * scale[i]));
      c_scale = std::max(slope / kInitialSlope, 1e-6 * std::abs(e0.criterion) + 1e-12);
    }
  }
  NlpProblem problem(ev, start_p, mode, full ? 0.0 : kReachLevelMargin, c_scale, level);
  if (options.row_margins) problem.set_row_margins(*options.row_margins);
  if (options.linear_rows) problem.set_linear_rows(*options.linear_rows);
  if (options.dense_correction) problem.set_dense_correction(*options.dense_correction);
  if (start_defined && options.preconditioner_floor > 0)
    problem.precondition(e0.gauss_newton, options.preconditioner_floor);
  if (start_defined) problem.set_last_defined(start_p);
  problem.should_stop = [this] { return stop_requested(); };
  problem.on_projection = [this](int n) { evaluations_ += n; };
  problem.on_evaluation = [&](const Evaluation& e, int n) {
    ++evaluations_;
    if (!progress_) return;
    Progress pr;
    pr.level = level;
    pr.iteration = n;
    pr.criterion = e.defined ? e.criterion : std::numeric_limits<double>::quiet_NaN();
    pr.max_violation = e.g.maxCoeff();
    pr.evaluations = evaluations_;
    pr.elapsed_s = elapsed();
    pr.start = start_index_;
    progress_(pr);
  };

  Parameters lo, hi;
  parameter_bounds(robot.leg_length(), lo, hi);
  if (options.trust > 0) {
    lo = lo.cwiseMax(start_p - options.trust * problem.scale());
    hi = hi.cwiseMin(start_p + options.trust * problem.scale());
  }
  problem.set_box(lo, hi);
  const bool auglag = request_.solver.algorithm == Algorithm::kAuglag;
  auto make_opt = [&] {
    nlopt::opt opt(auglag ? nlopt::AUGLAG : nlopt::LD_SLSQP, kParameterCount);
    if (auglag) {
      nlopt::opt local(nlopt::LD_SLSQP, kParameterCount);
      local.set_xtol_rel(kStageStepTolerance);
      local.set_ftol_rel(kStageCriterionTolerance);
      local.set_maxeval(request_.solver.max_iterations);
      opt.set_local_optimizer(local);
    }
    problem.attach(opt);
    opt.set_maxeval(request_.solver.max_iterations);
    opt.set_xtol_rel(kStageStepTolerance);
    opt.set_ftol_rel(kStageCriterionTolerance);
    opt.set_maxtime(std::max(remaining(), 1e-3));
    return opt;
  };

  std::vector<double> x(kParameterCount, 0.0);
  StageResult out;
  nlopt::result code = nlopt::FAILURE;
  double f = 0;
  if (full) problem.update_working_set(problem.evaluate(x.data()), kWorkingSetThreshold);
  for (int round = 0; round < kMaxWorkingSetRounds; ++round) {
    nlopt::opt opt = make_opt();
    // NLopt 2.7.1's SLSQP may stop on ftol/xtol at an infeasible iterate (fixed upstream after
    // 2.7.1): restart it from there, with a fresh quasi-Newton model, while that happens.
    for (int attempt = 0; attempt < kMaxRestarts; ++attempt) {
      try {
        code = opt.optimize(x, f);
      } catch (const StopRequested&) {
        out.cancelled = cancel_ && cancel_->is_cancelled();
        out.timed_out = !out.cancelled;
        break;
      } catch (const nlopt::roundoff_limited&) {
        code = nlopt::ROUNDOFF_LIMITED;
      } catch (const std::exception&) {
        code = nlopt::FAILURE;
      }
      if (problem.stalled()) {
        code = nlopt::FTOL_REACHED;  // converged: the best feasible point is kept below
        break;
      }
      if (code == nlopt::MAXTIME_REACHED || remaining() <= 0) out.timed_out = true;
      if (cancel_ && cancel_->is_cancelled()) out.cancelled = true;
      if (out.timed_out || out.cancelled || code == nlopt::MAXEVAL_REACHED) break;
      if (problem.holds(x.data())) break;
      opt.set_maxtime(remaining());
    }
    if (out.cancelled || out.timed_out || !full) break;
    if (!problem.update_working_set(problem.evaluate(x.data()), kWorkingSetThreshold)) break;
  }
  // NLopt leaves x at its last iterate; prefer the best point that satisfied every row
  out.p = problem.to_p(x.data());
  if (full) {
    const Evaluation& e_last = problem.evaluate(x.data());
    const bool last_ok = e_last.defined && problem.holds(x.data());
    const double last_criterion = e_last.criterion;
    const std::optional<Parameters> best = problem.best_feasible();
    if (best && (!last_ok || problem.evaluate(problem.to_x(*best).data()).criterion < last_criterion)) out.p = *best;
    if (!out.cancelled && !out.timed_out) out.p = problem.settle_equalities(out.p);
  }
  if (out.cancelled) out.timed_out = false;
  out.converged = code != nlopt::MAXEVAL_REACHED;
  out.evaluations = problem.evaluations();
  if (problem.preconditioned() && !out.cancelled && !out.timed_out) {
    const Evaluation& end = problem.evaluate(problem.to_x(out.p).data());
    if (!end.defined || !(end.criterion <= kPreconditionedRiseLimit * e0.criterion)) {
      StageOptions plain_options = options;
      plain_options.preconditioner_floor = 0;
      StageResult plain = run_stage(ev, start_p, mode, level, plain_options);
      plain.evaluations += out.evaluations;
      return plain;
    }
  }
  if (kDebugStages) {
    Evaluation e = ev.make_evaluation();
    ev.evaluate(out.p, e);
    std::string worst;
    double wv = -1e300;
    for (const ConstraintGroup& g : ev.layout().groups)
      if (ev.group_value(g, e.g) > wv) wv = ev.group_value(g, e.g), worst = g.name;
    std::fprintf(stderr, "stage level=%d ss=%d ds=%d eps=%g code=%d evals=%d C=%.9g defined=%d worst=%s %g t=%.3f\n",
                 level, ev.settings().ss_intervals, ev.settings().ds_intervals, ev.settings().friction_smoothing,
                 static_cast<int>(code), out.evaluations, e.criterion, e.defined, worst.c_str(), wv, elapsed());
  }
  return out;
}

// Verification: exact friction law, dense grid.
void StagePipeline::verify(const Parameters& p, OptimizeResult& r, std::vector<double>* group_values) {
  verifier_.evaluate(p, verified_);
  const Evaluation& e = verified_;
  r.parameters = p;
  r.defined = e.defined;
  r.criterion = e.criterion;
  r.ss_duration = e.ss_duration;
  r.ds_duration = e.ds_duration;
  r.feasible = verifier_.feasible(e);
  r.limiting_constraint.clear();
  if (group_values) group_values->clear();
  double worst = -std::numeric_limits<double>::infinity();
  for (const ConstraintGroup& g : verifier_.layout().groups) {
    const double v = verifier_.group_value(g, e.g);
    if (group_values) group_values->push_back(v);
    if (v > worst) worst = v, r.limiting_constraint = g.name;
  }
  if (r.feasible) r.limiting_constraint.clear();
}

OptimizeResult StagePipeline::from_start(const Parameters& p0, int start_index) {
  start_index_ = start_index;
  OptimizeResult r;
  r.algorithm = request_.solver.algorithm;
  Parameters p = p0;
  const std::vector<double>& smoothing = request_.solver.friction_smoothing;
  const int ss0 = request_.solver.ss_intervals, ds0 = request_.solver.ds_intervals;
  // stage 1: levels 0–4 (the half step exists), by the projection (31) of the start
  {
    const GaitEvaluator ev(request_.robot, request_.limits, search_settings(smoothing.front(), ss0, ds0));
    Evaluation e = ev.make_evaluation();
    // the paper's Fig. 3: level by level, each stage keeping the levels before it
    for (int level = 0; level <= ev.layout().max_defining_level; ++level) {
      ev.evaluate(p, e);
      bool holds = true;
      for (const ConstraintGroup& g : ev.layout().groups)
        if (g.level <= level && ev.group_value(g, e.g) > 0) holds = false;
      if (holds) continue;
      StageResult s = run_stage(ev, p, NlpProblem::Mode::kReachLevels, level);
      r.iterations += s.evaluations;
      p = s.p;
      if (s.cancelled || s.timed_out) return finish(p, r, s);
    }
  }
  // stage 2: the full problem, over the friction-smoothing continuation
  StageResult last;
  for (const double eps : smoothing) {
    const GaitEvaluator ev(request_.robot, request_.limits, search_settings(eps, ss0, ds0));
    last = run_stage(ev, p, NlpProblem::Mode::kFull, 5);
    r.iterations += last.evaluations;
    p = last.p;
    if (last.cancelled || last.timed_out) return finish(p, r, last);
  }
  Evaluation search_at_p;  // the search grid's evaluation of the point the rounds below end at
  // Semi-infinite constraints (docs/method.md §12 item 4). First by exchange: the dense, exact
  // verification's own rows near activity, linearized at p, join the search problem and the search
  // resumes, until the verification holds. Where that does not reach it (kinks of the exact
  // Coulomb law in a linearized row), from where it began: what the verification finds between two
  // search nodes becomes a margin of the rows around it on the search grid.
  {
    const GaitEvaluator ev(request_.robot, request_.limits, search_settings(smoothing.back(), ss0, ds0));
    search_at_p = ev.make_evaluation();
    // Verification, and while it fails (or `again` says) and rounds remain, a search resumed from p
    // by `resume`; the stage that was stopped (cancel, time limit), if one was. A round that ends
    // where the step is undefined is undone, and ends the rounds: what the dense grid sees can be
    // out of the search grid's reach (0.05 m/s: its speed 177 scaled units from the search grid's).
    const auto until_verified = [&](const char* how, int rounds, const auto& resume,
                                    const auto& again) -> std::optional<StageResult> {
      std::vector<double> group_values;
      Parameters before = p;
      StageResult last_before = last;
      for (int round = 0;; ++round) {
        verify(p, r, &group_values);
        if (round > 0 && !r.defined) {
          p = before, last = last_before;
          verify(p, r);
          return std::nullopt;
        }
        if (kDebugStages)
          for (size_t g = 0; g < group_values.size(); ++g)
            if (group_values[g] > 0)
              std::fprintf(stderr, "  %s round %d: %s %.3g\n", how, round, verifier_.layout().groups[g].name.c_str(),
                           group_values[g]);
        if ((r.feasible && !again()) || round == rounds) return std::nullopt;
        const StageResult s = resume();
        r.iterations += s.evaluations;
        if (s.cancelled || s.timed_out) return s;
        before = p, last_before = last;
        p = s.p;
        last = s;
      }
    };
    const Parameters p_search = p;
    const StageResult last_search = last;
    const ExchangePolicy policy = exchange_policy(request_.coulomb_friction);
    double linearized_violation = 0;  // the dense rows' worst value where the last round linearized them
    std::optional<StageResult> stopped = until_verified("exchange", kExchangeRounds, [&] {
      verifier_.evaluate_with_gradient(p, verified_);  // its values are the verification's at p
      linearized_violation = verified_.g.maxCoeff();
      if (policy.correct_gradients) ev.evaluate_with_gradient(p, search_at_p);
      else ev.evaluate(p, search_at_p);  // the correction takes its values only
      const std::vector<NlpProblem::LinearRow> rows =
          linearized_dense_rows(verifier_, verified_, kExchangeBand, policy.pad);
      const NlpProblem::DenseCorrection correction =
          dense_correction(ev, search_at_p, verifier_, verified_, policy.correct_gradients);
      const StageOptions options{.trust = kRefinementTrust, .linear_rows = &rows, .dense_correction = &correction};
      return run_stage(ev, p, NlpProblem::Mode::kFull, 5, options);
    }, [&] { return linearized_violation > policy.relinearize_violation; });
    if (!stopped && !r.feasible) {
      p = p_search;
      last = last_search;
      std::vector<double> row_margins(ev.layout().rows, 0.0);
      stopped = until_verified("margin", kMarginRounds, [&] {
        add_verification_margins(ev, verifier_, verified_.g, kConstraintTolerance, row_margins);
        return run_stage(ev, p, NlpProblem::Mode::kFull, 5, {.trust = kRefinementTrust, .row_margins = &row_margins});
      }, [] { return false; });
    }
    if (stopped) return finish(stopped->p, r, *stopped);
    ev.evaluate(p, search_at_p);
  }
  // Accuracy: where the search grid's smoothed criterion and the dense exact one disagree by more
  // than kPolishBias (slow gaits, whose joint rates are small against the smoothing ε), the search
  // grid's optimum is not the dense one's: polish on the dense grid, kept if it verifies lower.
  if (r.feasible && std::abs(search_at_p.criterion - r.criterion) > kPolishBias * r.criterion) {
    EvaluationSettings fine = verification_settings(request_);
    fine.friction_smoothing = kPolishSmoothing;
    const GaitEvaluator ev(request_.robot, request_.limits, fine);
    const StageResult polish = run_stage(ev, p, NlpProblem::Mode::kFull, 5, {.trust = kRefinementTrust});
    r.iterations += polish.evaluations;
    if (polish.cancelled || polish.timed_out) return finish(p, r, last);
    OptimizeResult candidate = r;
    verify(polish.p, candidate);
    if (kDebugStages)
      std::fprintf(stderr, "  accuracy polish: %.9g -> %.9g feasible %d\n", r.criterion, candidate.criterion,
                   candidate.feasible);
    if (candidate.feasible && candidate.criterion < r.criterion) r = candidate, p = polish.p, last = polish;
  }
  // Fallback: the same problem on a grid twice as fine.
  if (!r.feasible) {
    const GaitEvaluator ev(request_.robot, request_.limits,
                           search_settings(smoothing.back(), std::min(2 * ss0, request_.solver.verify_ss_intervals),
                                           std::min(2 * ds0, request_.solver.verify_ds_intervals)));
    const StageResult s = run_stage(ev, p, NlpProblem::Mode::kFull, 5, {.trust = kRefinementTrust});
    r.iterations += s.evaluations;
    if (s.cancelled || s.timed_out) return finish(s.p, r, s);
    OptimizeResult candidate = r;
    verify(s.p, candidate);
    if (candidate.feasible) r = candidate, p = s.p, last = s;
  }
  // Polish on the verification grid itself, friction nearly exact then exact (the smoothed law
  // underestimates |τ| where a joint's rate crosses zero: it matters when the motor template is
  // active), so that the semi-infinite constraints hold between the search nodes.
  for (const double eps : {kPolishSmoothing, 0.0}) {
    if (r.feasible) break;
    EvaluationSettings fine = verification_settings(request_);
    fine.friction_smoothing = eps;
    const GaitEvaluator ev(request_.robot, request_.limits, fine);
    const StageResult polish = run_stage(ev, p, NlpProblem::Mode::kFull, 5, {.trust = kRefinementTrust});
    r.iterations += polish.evaluations;
    OptimizeResult candidate = r;
    verify(polish.p, candidate);
    if (candidate.feasible || polish.cancelled || polish.timed_out) {
      r = candidate;
      p = polish.p;
      last = polish;
    }
    if (polish.cancelled || polish.timed_out) return finish(p, r, last);
  }
  return finish(p, r, last);
}

OptimizeResult StagePipeline::finish(const Parameters& p, OptimizeResult& r, const StageResult& s) {
  verify(p, r);
  r.evaluations = evaluations_;
  r.elapsed_s = elapsed();
  if (s.cancelled) r.status = OptimizeStatus::kCancelled;
  else if (s.timed_out) r.status = OptimizeStatus::kTimeLimit;
  else if (!r.defined) r.status = OptimizeStatus::kUndefined;
  else if (!r.feasible) r.status = OptimizeStatus::kInfeasible;
  else if (!s.converged) r.status = OptimizeStatus::kFeasibleNotConverged;
  else r.status = OptimizeStatus::kOptimal;
  return r;
}

}  // namespace gaitsynth
