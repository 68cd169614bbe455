#include "engine/optimizer.hpp"

#include <cmath>
#include <random>
#include <stdexcept>

#include "engine/initial_guess.hpp"
#include "engine/stage_pipeline.hpp"

namespace gaitsynth {

bool better(const OptimizeResult& a, const OptimizeResult& b) {
  if (a.feasible != b.feasible) return a.feasible;
  if (a.defined != b.defined) return a.defined;
  return a.criterion < b.criterion;
}

void validate_request(const OptimizeRequest& q) {
  if (!std::isfinite(q.speed) || q.speed <= 0.0 || q.speed > 3.0)
    throw std::invalid_argument("speed: must be in (0, 3] m/s");
  const Robot& r = q.robot;
  if (!(r.gravity > 0) || !(r.femur.length > 0) || !(r.tibia.length > 0) || !(r.torso.length > 0))
    throw std::invalid_argument("robot: gravity and link lengths must be positive");
  if (!(r.total_mass() > 0)) throw std::invalid_argument("robot: total mass must be positive");
  if (q.limits.torque_template.empty()) throw std::invalid_argument("limits.torque_template: empty");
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
  s.transitions = request.transitions;
  return s;
}

OptimizeResult optimize(const OptimizeRequest& request, const ProgressCallback& progress, const CancelToken* cancel) {
  validate_request(request);
  StagePipeline pipeline(request, progress, cancel);
  const SolverOptions& solver = request.solver;
  const GaitEvaluator guess_ev(request.robot, request.limits,
                               pipeline.search_settings(solver.friction_smoothing.front(), solver.ss_intervals,
                                                        solver.ds_intervals));
  const Parameters base = request.warm_start ? *request.warm_start : initial_guess(guess_ev, request.speed);
  OptimizeResult best = pipeline.from_start(base, 0);
  std::mt19937_64 rng(solver.seed);
  const Parameters default_guess = request.warm_start ? initial_guess(guess_ev, request.speed) : base;
  for (int k = 1; k <= solver.multistart && !pipeline.stop_requested(); ++k) {
    OptimizeResult r = pipeline.from_start(perturbed_guess(guess_ev, default_guess, 1.0, rng), k);
    if (better(r, best)) best = r;
  }
  best.evaluations = pipeline.evaluations();
  best.elapsed_s = pipeline.elapsed();
  if (cancel && cancel->is_cancelled()) best.status = OptimizeStatus::kCancelled;
  return best;
}

}  // namespace gaitsynth
