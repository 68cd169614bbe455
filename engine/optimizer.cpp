#include "engine/optimizer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <stdexcept>

#include <nlopt.hpp>

#include "engine/initial_guess.hpp"

namespace gaitsynth {

namespace {

using Clock = std::chrono::steady_clock;

// Diagnostics on stderr: GAITSYNTH_DEBUG_OPT (one line per stage), GAITSYNTH_DEBUG_EVAL (per evaluation).
const bool kDebugStages = std::getenv("GAITSYNTH_DEBUG_OPT") != nullptr;
const bool kDebugEvaluations = std::getenv("GAITSYNTH_DEBUG_EVAL") != nullptr;

// Typical size of each parameter around a point: the optimizer works on x = (p − p_start) / scale.
// The two α̇ take the size of their own value (slow gaits have slow α̇: a fixed scale leaves
// SLSQP badly conditioned there).
Parameters parameter_scale(const Parameters& at) {
  Parameters v;
  v << 0.05, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.1, 0.1, 0.1, 0.05;
  for (int i : {kAlphaDotIss, kAlphaDotFss}) v[i] = std::clamp(std::abs(at[i]), 0.05, 0.5);
  return v;
}

void parameter_bounds(const Robot& robot, Parameters& lo, Parameters& hi) {
  const double pi = std::numbers::pi;
  const double leg = robot.leg_length();
  lo << 0.005, 0, -2 * pi, 0, 0, -2 * pi, 0, 0.02 * leg, -20, -20, -20, -20, -20, -20, -2 * pi, 0, -leg, 0;
  hi << 1.0, pi, 0, pi, pi, 0, pi, 2 * leg, -1e-3, 20, 20, -1e-3, 20, 20, 0, pi, leg, leg;
}

struct StageResult {
  Parameters p;
  int evaluations = 0;
  bool cancelled = false, timed_out = false;
  nlopt::result code = nlopt::FAILURE;
};

class CancelledError : public std::exception {};

// One NLopt problem over the scaled variables, with a cache so that the objective and the
// constraint callbacks at the same x share one evaluation (with gradient).
class Problem {
 public:
  // kReachLevels: nearest point where levels 0..max_level hold (stage 1); kProject: nearest point where the
  // step is computable (31); kFull: the whole problem.
  enum class Mode { kReachLevels, kProject, kFull };

  Problem(const GaitEvaluator& ev, const Parameters& origin, Mode mode, double margin, double criterion_scale,
          int max_level = 4)
      : ev_(ev), e_(ev.make_evaluation()), origin_(origin), scale_(parameter_scale(origin)), mode_(mode), margin_(margin), c_scale_(criterion_scale) {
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
  }

  // Per-group margins (rows ≤ −margin), learned from the dense verification: they absorb what the
  // search grid cannot see between its nodes. Clearance rows next to the phase ends are exempt
  // (foot and parabola both meet the ground there, the row is structurally zero).
  void set_group_margins(const std::vector<double>& group_margin) {
    const ConstraintLayout& layout = ev_.layout();
    const ChebyshevRule& rule = ev_.ss_rule();
    for (size_t gi = 0; gi < layout.groups.size(); ++gi) {
      const ConstraintGroup& g = layout.groups[gi];
      if (g.kind == ConstraintKind::kEquality) continue;
      for (int r = 0; r < g.rows; ++r) {
        double m = margin_ + group_margin[gi];
        if (static_cast<int>(gi) == GaitEvaluator::kSwingClearance) {
          const double s = 0.5 * (1.0 - rule.x()[r + 1]);
          if (s < 0.05 || s > 0.95) m = margin_;
        }
        row_margin_[g.first_row + r] = m;
      }
    }
  }

  // Working set: SLSQP's cost grows with the number of rows, and most rows (joint rates, torque
  // template, far-off stops) are far from active. Only rows above −threshold are handed to the
  // solver; the others are checked after each solve and added when violated. Returns whether
  // the set grew.
  bool update_working_set(const Evaluation& e, double threshold) {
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
    return grew;
  }

  Parameters to_p(const double* x) const {
    Parameters p;
    for (int i = 0; i < kParameterCount; ++i) p[i] = origin_[i] + scale_[i] * x[i];
    return p;
  }
  std::vector<double> to_x(const Parameters& p) const {
    std::vector<double> x(kParameterCount);
    for (int i = 0; i < kParameterCount; ++i) x[i] = (p[i] - origin_[i]) / scale_[i];
    return x;
  }

  // Hooks set by the driver.
  std::function<void(const Evaluation&, int)> on_evaluation;
  std::function<bool()> should_stop;

  const Evaluation& evaluate(const double* x) {
    if (have_ && std::equal(x, x + kParameterCount, x_cached_.begin())) return e_;
    std::copy(x, x + kParameterCount, x_cached_.begin());
    const Parameters p = to_p(x);
    ev_.evaluate_with_gradient(p, e_);
    if (mode_ == Mode::kFull && !e_.defined) project(p);
    if (mode_ == Mode::kFull && e_.defined) last_defined_ = p, have_defined_ = true;
    have_ = true;
    ++evaluations_;
    if (kDebugEvaluations) {
      double worst = -1e300;
      for (int r : inequality_rows_) worst = std::max(worst, e_.g[r] + row_margin_[r]);
      for (int r : equality_rows_) worst = std::max(worst, std::abs(e_.g[r]));
      double dx = 0;
      for (int i = 0; i < kParameterCount; ++i) dx = std::max(dx, std::abs(x[i]));
      std::fprintf(stderr, "  eval %d C=%.6g viol=%.3g |x|=%.3g defined=%d\n", evaluations_, e_.criterion, worst, dx, e_.defined);
    }
    if (mode_ == Mode::kFull && e_.defined && within_tolerance(e_) && e_.criterion < best_criterion_) {
      best_criterion_ = e_.criterion;
      best_p_ = p;
    }
    if (on_evaluation) on_evaluation(e_, evaluations_);
    return e_;
  }

  // Called by NLopt only: a stop request unwinds out of opt.optimize().
  void check_stop() const {
    if (should_stop && should_stop()) throw CancelledError();
  }

  double objective(const double* x, double* grad) {
    check_stop();
    if (mode_ != Mode::kFull) {  // (31): the nearest point where the constraints hold
      double v = 0;
      for (int i = 0; i < kParameterCount; ++i) {
        const double dx = x[i] - target_[i];
        v += dx * dx;
        if (grad) grad[i] = 2 * dx;
      }
      return v;
    }
    const Evaluation& e = evaluate(x);
    if (grad)
      for (int i = 0; i < kParameterCount; ++i) grad[i] = e.criterion_gradient[i] * scale_[i] / c_scale_;
    return e.criterion / c_scale_;
  }

  // Rows of g at x; inequality rows shifted by their margins.
  void constraints(const std::vector<int>& rows, bool inequality, unsigned m, double* result, const double* x,
                   double* grad) {
    check_stop();
    const Evaluation& e = evaluate(x);
    for (unsigned k = 0; k < m; ++k) {
      const int r = rows[k];
      result[k] = e.g[r] + (inequality ? row_margin_[r] : 0.0);
      if (grad)
        for (int i = 0; i < kParameterCount; ++i) grad[k * kParameterCount + i] = e.jacobian(r, i) * scale_[i];
    }
  }

  bool within_tolerance(const Evaluation& e) const {
    for (int r : all_inequality_rows_)
      if (e.g[r] + row_margin_[r] > 1e-7) return false;
    for (int r : equality_rows_)
      if (std::abs(e.g[r]) > 1e-7) return false;
    return true;
  }
  // The best point seen that satisfied every row (SLSQP's last iterate need not be it).
  std::optional<Parameters> best_feasible() const {
    if (best_criterion_ == std::numeric_limits<double>::infinity()) return std::nullopt;
    return best_p_;
  }

  const std::vector<int>& inequality_rows() const { return inequality_rows_; }
  const std::vector<int>& equality_rows() const { return equality_rows_; }
  int evaluations() const { return evaluations_; }
  void set_target(const std::vector<double>& x) { target_ = x; }
  void set_last_defined(const Parameters& p) { last_defined_ = p, have_defined_ = true; }

 private:
  // The projection (31) for an undefined point p0: the nearest defined p_M, reached by a small
  // inner solve, then every value is its first-order extrapolation from p_M (the defining rows
  // keep their true values at p0), so the solver sees continuous, finite functions.
  void project(const Parameters& p0) {
    if (!have_defined_) return;  // nothing to project onto: keep the finite safeguarded values
    Problem inner(ev_, p0, Mode::kProject, 1e-6, 1.0);
    inner.set_target(std::vector<double>(kParameterCount, 0.0));
    nlopt::opt opt(nlopt::LD_SLSQP, kParameterCount);
    opt.set_min_objective(
        [](unsigned, const double* x, double* g, void* d) { return static_cast<Problem*>(d)->objective(x, g); }, &inner);
    std::vector<double> tol(inner.inequality_rows_.size(), 1e-9);
    opt.add_inequality_mconstraint(
        [](unsigned m, double* r, unsigned, const double* x, double* g, void* d) {
          auto* pr = static_cast<Problem*>(d);
          pr->constraints(pr->inequality_rows_, true, m, r, x, g);
        },
        &inner, tol);
    opt.set_maxeval(60);
    opt.set_xtol_rel(1e-8);
    std::vector<double> x = inner.to_x(last_defined_);
    double f;
    try {
      opt.optimize(x, f);
    } catch (const std::exception&) {
    }
    Parameters pm = inner.to_p(x.data());
    Evaluation em = ev_.make_evaluation();
    ev_.evaluate_with_gradient(pm, em);
    if (!em.defined) {
      pm = last_defined_;
      ev_.evaluate_with_gradient(pm, em);
    }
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

  const GaitEvaluator& ev_;
  Evaluation e_;
  Parameters origin_, scale_;
  Mode mode_;
  double margin_, c_scale_;
  std::vector<double> row_margin_;
  std::vector<int> inequality_rows_, equality_rows_, defining_rows_, all_inequality_rows_;
  bool working_set_active_ = false;
  std::array<double, kParameterCount> x_cached_{};
  bool have_ = false;
  int evaluations_ = 0;
  std::vector<double> target_;
  Parameters last_defined_ = Parameters::Zero();
  bool have_defined_ = false;
  double best_criterion_ = std::numeric_limits<double>::infinity();
  Parameters best_p_ = Parameters::Zero();
};

struct Driver {
  const OptimizeRequest& request;
  const ProgressCallback& progress;
  const CancelToken* cancel;
  Clock::time_point start = Clock::now();
  long evaluations = 0;
  int start_index = 0;
  // The exact-law, dense-grid evaluator every answer is checked with, built once per run.
  const GaitEvaluator verifier{request.robot, request.limits, verification_settings(request)};
  Evaluation verified = verifier.make_evaluation();

  double elapsed() const { return std::chrono::duration<double>(Clock::now() - start).count(); }
  double remaining() const { return request.solver.time_limit_s - elapsed(); }
  bool stop_requested() const { return (cancel && cancel->is_cancelled()) || remaining() <= 0; }

  EvaluationSettings search_settings(double smoothing, int ss_intervals, int ds_intervals) const {
    EvaluationSettings s;
    s.speed = request.speed;
    s.ss_intervals = ss_intervals;
    s.ds_intervals = ds_intervals;
    s.friction_smoothing = smoothing;
    s.coulomb_friction = request.coulomb_friction;
    return s;
  }

  // `trust` > 0 keeps every scaled variable within ±trust of the start (refinement stages).
  StageResult run_stage(const GaitEvaluator& ev, const Parameters& start_p, Problem::Mode mode, double margin,
                        int level, double trust = 0, const std::vector<double>* group_margins = nullptr) {
    Parameters lo, hi;
    parameter_bounds(request.robot, lo, hi);
    // Scale the criterion so that its gradient in the scaled variables starts at kInitialSlope:
    // SLSQP's first step is a gradient step (identity Hessian), which must not leap across the
    // strongly nonlinear region around the start.
    double c_scale = 0.1 * std::pow(request.robot.total_mass() * request.robot.gravity * request.robot.leg_length(), 2);
    if (mode == Problem::Mode::kFull) {
      Evaluation e0 = ev.make_evaluation();
      ev.evaluate_with_gradient(start_p, e0);
      if (e0.defined) {
        double slope = 0;
        for (int i = 0; i < kParameterCount; ++i)
          slope = std::max(slope, std::abs(e0.criterion_gradient[i] * parameter_scale(start_p)[i]));
        c_scale = std::max(slope / kInitialSlope, 1e-6 * std::abs(e0.criterion) + 1e-12);
      }
    }
    Problem problem(ev, start_p, mode, margin, c_scale, level);
    if (group_margins) problem.set_group_margins(*group_margins);
    problem.set_target(std::vector<double>(kParameterCount, 0.0));
    if (mode == Problem::Mode::kFull) {
      Evaluation e = ev.make_evaluation();
      ev.evaluate(start_p, e);
      if (e.defined) problem.set_last_defined(start_p);
    }
    problem.should_stop = [this] { return stop_requested(); };
    problem.on_evaluation = [&](const Evaluation& e, int n) {
      ++evaluations;
      if (!progress) return;
      Progress pr;
      pr.level = level;
      pr.iteration = n;
      pr.criterion = e.defined ? e.criterion : std::numeric_limits<double>::quiet_NaN();
      pr.max_violation = e.g.maxCoeff();
      pr.evaluations = evaluations;
      pr.elapsed_s = elapsed();
      pr.start = start_index;
      progress(pr);
    };

    std::vector<double> xlo(kParameterCount), xhi(kParameterCount);
    for (int i = 0; i < kParameterCount; ++i) {
      xlo[i] = (lo[i] - start_p[i]) / parameter_scale(start_p)[i];
      xhi[i] = (hi[i] - start_p[i]) / parameter_scale(start_p)[i];
      if (xlo[i] > 0) xlo[i] = 0;  // the start itself stays admissible
      if (xhi[i] < 0) xhi[i] = 0;
      if (trust > 0) xlo[i] = std::max(xlo[i], -trust), xhi[i] = std::min(xhi[i], trust);
    }
    const nlopt::algorithm alg = request.solver.algorithm == "auglag" ? nlopt::AUGLAG : nlopt::LD_SLSQP;
    auto make_opt = [&] {
      nlopt::opt opt(alg, kParameterCount);
      if (alg == nlopt::AUGLAG) {
        nlopt::opt local(nlopt::LD_SLSQP, kParameterCount);
        local.set_xtol_rel(1e-7);
        local.set_ftol_rel(1e-9);
        local.set_maxeval(request.solver.max_iterations);
        opt.set_local_optimizer(local);
      }
      opt.set_lower_bounds(xlo);
      opt.set_upper_bounds(xhi);
      opt.set_min_objective(
          [](unsigned, const double* x, double* g, void* d) { return static_cast<Problem*>(d)->objective(x, g); },
          &problem);
      std::vector<double> itol(problem.inequality_rows().size(), 1e-8);
      opt.add_inequality_mconstraint(
          [](unsigned m, double* r, unsigned, const double* x, double* g, void* d) {
            auto* pr = static_cast<Problem*>(d);
            pr->constraints(pr->inequality_rows(), true, m, r, x, g);
          },
          &problem, itol);
      if (mode == Problem::Mode::kFull) {
        std::vector<double> etol(problem.equality_rows().size(), 1e-9);
        opt.add_equality_mconstraint(
            [](unsigned m, double* r, unsigned, const double* x, double* g, void* d) {
              auto* pr = static_cast<Problem*>(d);
              pr->constraints(pr->equality_rows(), false, m, r, x, g);
            },
            &problem, etol);
      }
      opt.set_maxeval(request.solver.max_iterations);
      opt.set_xtol_rel(1e-7);
      opt.set_ftol_rel(1e-10);
      opt.set_maxtime(std::max(remaining(), 1e-3));
      return opt;
    };

    std::vector<double> x(kParameterCount, 0.0);
    StageResult out;
    double f = 0;
    if (mode == Problem::Mode::kFull) problem.update_working_set(problem.evaluate(x.data()), kWorkingSetThreshold);
    for (int round = 0; round < kMaxWorkingSetRounds; ++round) {
      nlopt::opt opt = make_opt();
      // NLopt 2.7.1's SLSQP may stop on ftol/xtol at an infeasible iterate (fixed upstream after
      // 2.7.1): restart it from there, with a fresh quasi-Newton model, while that happens.
      for (int attempt = 0; attempt < kMaxRestarts; ++attempt) {
        try {
          out.code = opt.optimize(x, f);
        } catch (const CancelledError&) {
          out.cancelled = cancel && cancel->is_cancelled();
          out.timed_out = !out.cancelled;
          break;
        } catch (const nlopt::roundoff_limited&) {
          out.code = nlopt::ROUNDOFF_LIMITED;
        } catch (const std::exception&) {
          out.code = nlopt::FAILURE;
        }
        if (out.code == nlopt::MAXTIME_REACHED || remaining() <= 0) out.timed_out = true;
        if (cancel && cancel->is_cancelled()) out.cancelled = true;
        if (out.timed_out || out.cancelled || out.code == nlopt::MAXEVAL_REACHED) break;
        if (problem.within_tolerance(problem.evaluate(x.data()))) break;
        opt.set_maxtime(remaining());
      }
      if (out.cancelled || out.timed_out || mode != Problem::Mode::kFull) break;
      if (!problem.update_working_set(problem.evaluate(x.data()), kWorkingSetThreshold)) break;
    }
    // NLopt leaves x at its last iterate; prefer the best point that satisfied every row
    out.p = problem.to_p(x.data());
    if (mode == Problem::Mode::kFull) {
      const Evaluation& e_last = problem.evaluate(x.data());
      const std::optional<Parameters> best = problem.best_feasible();
      if (best && (!e_last.defined || !problem.within_tolerance(e_last) ||
                   problem.evaluate(problem.to_x(*best).data()).criterion < e_last.criterion))
        out.p = *best;
    }
    if (out.cancelled) out.timed_out = false;
    out.evaluations = problem.evaluations();
    if (kDebugStages) {
      Evaluation e = ev.make_evaluation();
      ev.evaluate(out.p, e);
      std::string worst;
      double wv = -1e300;
      for (const ConstraintGroup& g : ev.layout().groups)
        if (ev.group_value(g, e.g) > wv) wv = ev.group_value(g, e.g), worst = g.name;
      std::fprintf(stderr, "stage level=%d ss=%d ds=%d eps=%g code=%d evals=%d C=%g defined=%d worst=%s %g\n", level,
                   ev.settings().ss_intervals, ev.settings().ds_intervals, ev.settings().friction_smoothing,
                   static_cast<int>(out.code), out.evaluations, e.criterion, e.defined, worst.c_str(), wv);
    }
    return out;
  }

  // Verification: exact friction law, dense grid.
  void verify(const Parameters& p, OptimizeResult& r, std::vector<double>* group_values = nullptr) {
    const GaitEvaluator& ev = verifier;
    Evaluation& e = verified;
    ev.evaluate(p, e);
    r.parameters = p;
    r.defined = e.defined;
    r.criterion = e.criterion;
    r.ss_duration = e.ss_duration;
    r.ds_duration = e.ds_duration;
    double worst = -std::numeric_limits<double>::infinity();
    r.feasible = e.defined && std::isfinite(e.criterion);
    r.limiting_constraint.clear();
    if (group_values) group_values->clear();
    for (const ConstraintGroup& g : ev.layout().groups) {
      const double v = ev.group_value(g, e.g);
      if (group_values) group_values->push_back(v);
      if (!(v <= kFeasibilityTolerance)) r.feasible = false;
      if (v > worst) worst = v, r.limiting_constraint = g.name;
    }
    if (r.feasible) r.limiting_constraint.clear();
  }

  static constexpr double kFeasibilityTolerance = kConstraintTolerance;

  OptimizeResult from_start(const Parameters& p0) {
    OptimizeResult r;
    r.algorithm = request.solver.algorithm;
    Parameters p = p0;
    const std::vector<double>& smoothing = request.solver.friction_smoothing;
    // stage 1: levels 0–4 (the half step exists), by the projection (31) of the start
    {
      const GaitEvaluator ev(request.robot, request.limits, search_settings(smoothing.front(), request.solver.ss_intervals, request.solver.ds_intervals));
      Evaluation e = ev.make_evaluation();
      ev.evaluate(p, e);
      // the paper's Fig. 3: level by level, each stage keeping the levels before it
      for (int level = 0; level <= ev.layout().max_defining_level; ++level) {
        ev.evaluate(p, e);
        bool holds = true;
        for (const ConstraintGroup& g : ev.layout().groups)
          if (g.level <= level && ev.group_value(g, e.g) > 0) holds = false;
        if (holds) continue;
        StageResult s = run_stage(ev, p, Problem::Mode::kReachLevels, 1e-3, level);
        r.iterations += s.evaluations;
        p = s.p;
        if (s.cancelled || s.timed_out) return finish(p, r, s);
      }
    }
    // stage 2: the full problem, over the friction-smoothing continuation; then, while the
    // dense exact verification finds a violation between the search nodes, the same problem on a
    // grid twice as fine, from where the coarser one ended (semi-infinite constraints).
    StageResult last;
    const int ss0 = request.solver.ss_intervals, ds0 = request.solver.ds_intervals;
    for (const double eps : smoothing) {
      const GaitEvaluator ev(request.robot, request.limits, search_settings(eps, ss0, ds0));
      last = run_stage(ev, p, Problem::Mode::kFull, kSearchMargin, 5);
      r.iterations += last.evaluations;
      p = last.p;
      if (last.cancelled || last.timed_out) return finish(p, r, last);
    }
    // Semi-infinite constraints: what the dense, exact verification finds between the search
    // nodes becomes a margin of that group on the search grid, and the search is resumed there.
    {
      const GaitEvaluator ev(request.robot, request.limits, search_settings(smoothing.back(), ss0, ds0));
      std::vector<double> group_values, group_margins(ev.layout().groups.size(), 0.0);
      for (int round = 0;; ++round) {
        verify(p, r, &group_values);
        if (r.feasible || round == kMarginRounds) break;
        for (size_t g = 0; g < group_values.size(); ++g)
          if (group_values[g] > kFeasibilityTolerance) group_margins[g] += group_values[g] + 2 * kFeasibilityTolerance;
        const StageResult s = run_stage(ev, p, Problem::Mode::kFull, kSearchMargin, 5, kRefinementTrust, &group_margins);
        r.iterations += s.evaluations;
        if (s.cancelled || s.timed_out) return finish(s.p, r, s);
        p = s.p;
        last = s;
      }
    }
    // Fallback: the same problem on a grid twice as fine.
    if (!r.feasible) {
      const GaitEvaluator ev(request.robot, request.limits,
                             search_settings(smoothing.back(), std::min(2 * ss0, request.solver.verify_ss_intervals),
                                             std::min(2 * ds0, request.solver.verify_ds_intervals)));
      const StageResult s = run_stage(ev, p, Problem::Mode::kFull, kSearchMargin, 5, kRefinementTrust);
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
      EvaluationSettings fine = verification_settings(request);
      fine.friction_smoothing = eps;
      const GaitEvaluator ev(request.robot, request.limits, fine);
      const StageResult polish = run_stage(ev, p, Problem::Mode::kFull, kSearchMargin, 5, kRefinementTrust);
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

  static constexpr int kMarginRounds = 3;
  // Smoothing of the last polish: small enough that the exact law's verification agrees within
  // tolerance, large enough that SLSQP still sees a differentiable problem.
  static constexpr double kPolishSmoothing = 0.005;
  static constexpr int kMaxRestarts = 4;
  static constexpr int kMaxWorkingSetRounds = 4;
  static constexpr double kWorkingSetThreshold = 0.3;  // scaled rows below −0.3 wait outside
  static constexpr double kInitialSlope = 0.05;
  static constexpr double kRefinementTrust = 1.0;  // scaled units: refinement only corrects
  static constexpr double kSearchMargin = 0.0;  // inequality rows ≤ −margin while searching

  OptimizeResult finish(const Parameters& p, OptimizeResult& r, const StageResult& s) {
    verify(p, r);
    r.evaluations = evaluations;
    r.elapsed_s = elapsed();
    if (s.cancelled) r.status = "cancelled";
    else if (s.timed_out) r.status = "time_limit";
    else if (!r.defined) r.status = "undefined";
    else if (!r.feasible) r.status = "infeasible";
    else if (s.code == nlopt::MAXEVAL_REACHED) r.status = "feasible_not_converged";
    else r.status = "optimal";
    return r;
  }
};

bool better(const OptimizeResult& a, const OptimizeResult& b) {
  if (a.feasible != b.feasible) return a.feasible;
  if (a.defined != b.defined) return a.defined;
  return a.criterion < b.criterion;
}

}  // namespace

void validate_request(const OptimizeRequest& q) {
  if (!std::isfinite(q.speed) || q.speed <= 0.0 || q.speed > 3.0)
    throw std::invalid_argument("speed: must be in (0, 3] m/s");
  const Robot& r = q.robot;
  if (!(r.gravity > 0) || !(r.femur.length > 0) || !(r.tibia.length > 0) || !(r.torso.length > 0))
    throw std::invalid_argument("robot: gravity and link lengths must be positive");
  if (!(r.total_mass() > 0)) throw std::invalid_argument("robot: total mass must be positive");
  if (q.limits.torque_template.empty()) throw std::invalid_argument("limits.torque_template: empty");
  if (q.solver.algorithm != "slsqp" && q.solver.algorithm != "auglag")
    throw std::invalid_argument("solver.algorithm: must be \"slsqp\" or \"auglag\"");
  if (q.solver.friction_smoothing.empty()) throw std::invalid_argument("solver.friction_smoothing: empty");
  if (q.solver.ss_intervals % 2 != 0 || q.solver.ss_intervals < 8)
    throw std::invalid_argument("solver.ss_intervals: must be even and at least 8");
}

EvaluationSettings verification_settings(const OptimizeRequest& request) {
  EvaluationSettings s;
  s.speed = request.speed;
  s.ss_intervals = request.solver.verify_ss_intervals;
  s.ds_intervals = request.solver.verify_ds_intervals;
  s.friction_smoothing = 0.0;
  s.coulomb_friction = request.coulomb_friction;
  return s;
}

OptimizeResult optimize(const OptimizeRequest& request, const ProgressCallback& progress, const CancelToken* cancel) {
  validate_request(request);
  Driver driver{request, progress, cancel};
  const GaitEvaluator guess_ev(request.robot, request.limits, driver.search_settings(request.solver.friction_smoothing.front(), request.solver.ss_intervals, request.solver.ds_intervals));
  const Parameters base = request.warm_start ? *request.warm_start : initial_guess(guess_ev, request.speed);
  OptimizeResult best = driver.from_start(base);
  std::mt19937_64 rng(request.solver.seed);
  const Parameters default_guess = request.warm_start ? initial_guess(guess_ev, request.speed) : base;
  for (int k = 1; k <= request.solver.multistart && !driver.stop_requested(); ++k) {
    driver.start_index = k;
    OptimizeResult r = driver.from_start(perturbed_guess(guess_ev, default_guess, 1.0, rng));
    if (better(r, best)) best = r;
  }
  best.evaluations = driver.evaluations;
  best.elapsed_s = driver.elapsed();
  if (cancel && cancel->is_cancelled()) best.status = "cancelled";
  return best;
}

std::vector<OptimizeResult> sweep(const OptimizeRequest& base, const std::vector<double>& speeds,
                                  const ProgressCallback& progress, const CancelToken* cancel) {
  std::vector<double> order(speeds);
  std::sort(order.begin(), order.end());
  std::vector<OptimizeResult> out(order.size());
  if (order.empty()) return out;
  // Start where walking is easiest (a moderate Froude speed, v/√(gL) ≈ 0.12) and warm-start outward
  // in both directions, each point from its neighbour's optimum.
  const double easiest = 0.12 * std::sqrt(base.robot.gravity * base.robot.leg_length());
  size_t first = 0;
  for (size_t i = 1; i < order.size(); ++i)
    if (std::abs(order[i] - easiest) < std::abs(order[first] - easiest)) first = i;
  std::vector<SweepPoint> points(order.size());
  for (size_t i = 0; i < order.size(); ++i) points[i].speed = order[i];
  auto solve = [&](size_t i, const std::optional<Parameters>& neighbour) {
    ProgressCallback point_progress;
    if (progress)
      point_progress = [&, i](const Progress& p) {
        Progress q = p;
        q.sweep_point = static_cast<int>(i);
        q.sweep_points = points;
        progress(q);
      };
    OptimizeRequest r = base;
    r.speed = order[i];
    r.warm_start = neighbour;
    OptimizeResult res = optimize(r, point_progress, cancel);
    if (!res.feasible && neighbour && !(cancel && cancel->is_cancelled())) {
      r.warm_start.reset();  // the neighbour's gait did not carry over: start afresh
      OptimizeResult fresh = optimize(r, point_progress, cancel);
      if (better(fresh, res)) res = fresh;
    }
    points[i] = {order[i], true, res.criterion, res.feasible};
    out[i] = res;
    return res.feasible ? std::optional<Parameters>(res.parameters) : neighbour;
  };
  const std::optional<Parameters> middle = solve(first, base.warm_start);
  std::optional<Parameters> previous = middle;
  for (size_t i = first + 1; i < order.size() && !(cancel && cancel->is_cancelled()); ++i) previous = solve(i, previous);
  previous = middle;
  for (size_t i = first; i-- > 0 && !(cancel && cancel->is_cancelled());) previous = solve(i, previous);
  if (cancel && cancel->is_cancelled()) {
    for (OptimizeResult& r : out)
      if (r.status.empty()) r.status = "cancelled";
  }
  return out;
}

}  // namespace gaitsynth
