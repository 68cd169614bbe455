// Finding the optimal gait (§4.4): minimize C_Γ (24) over the 18 parameters under g(p) ≤ 0,
// constraints treated by importance — first reach the region where the half step exists (levels
// 0–4, by the projection (31)), then solve the full problem there — with NLopt and exact gradients.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "engine/gait.hpp"
#include "engine/robot.hpp"

namespace gaitsynth {

// NLopt's SLSQP on the whole problem, or NLopt's AUGLAG around SLSQP. Named in documents by io.
enum class Algorithm { kSlsqp, kAuglag };

// How an optimization ended (how a solve ended is not an error). Named in documents by io.
enum class OptimizeStatus {
  kOptimal,               // feasible, and the solver's convergence test fired
  kFeasibleNotConverged,  // feasible, the evaluation budget ran out first
  kInfeasible,            // the half step exists, some limit does not hold
  kUndefined,             // the half step could not be made computable
  kCancelled,
  kTimeLimit,
};

struct SolverOptions {
  Algorithm algorithm = Algorithm::kSlsqp;
  int max_iterations = 400;      // per stage
  double time_limit_s = 60;      // whole job, wall clock
  int multistart = 0;            // extra random starting points besides the default guess
  std::uint64_t seed = 1;        // for the random starts; same seed, same result
  // Coulomb smoothing ε (rad/s) during the search, §6 of the paper; the reported gait uses the
  // exact law. The search runs a continuation over these values, largest first.
  std::vector<double> friction_smoothing = {0.05};
  int ss_intervals = 24;         // Chebyshev intervals during the search
  int ds_intervals = 12;
  int verify_ss_intervals = 128;  // the final, exact-friction verification grid
  int verify_ds_intervals = 96;
};

// One speed of a sweep as the sweep stands.
struct SweepPoint {
  double speed = 0;
  bool done = false;
  double criterion = 0;
  bool feasible = false;
};

struct Progress {
  int level = 0;           // 4 while reaching the defined region, 5 on the full problem
  int iteration = 0;       // evaluations of the current stage
  double criterion = 0;    // of the current point (NaN when undefined)
  double max_violation = 0;  // largest constraint row, ≤ 0 when feasible
  long evaluations = 0;    // all evaluations so far
  double elapsed_s = 0;
  int start = 0;           // which starting point (0 = default or warm start)
  // Sweeps only: the speed under way (index in increasing speed order, −1 outside a sweep) and
  // every speed of the sweep with the ones already solved.
  int sweep_point = -1;
  std::vector<SweepPoint> sweep_points;
};

using ProgressCallback = std::function<void(const Progress&)>;

// Set from any thread; the optimizer stops at its next evaluation and returns the best point.
struct CancelToken {
  std::atomic<bool> cancelled{false};
  void cancel() { cancelled.store(true); }
  bool is_cancelled() const { return cancelled.load(); }
};

struct OptimizeRequest {
  double speed = 0.3;
  Robot robot;
  Limits limits;
  bool coulomb_friction = true;
  Transitions transitions = Transitions::kPaper;  // docs/method.md §14
  SolverOptions solver;
  std::optional<Parameters> warm_start;  // starting point instead of the default guess
};

// The default robot (RABBIT) with its default limits, at `speed`: the request every default starts from.
inline OptimizeRequest rabbit_request(double speed) {
  OptimizeRequest r;
  r.speed = speed;
  r.robot = rabbit();
  r.limits = default_limits();
  return r;
}

struct OptimizeResult {
  Parameters parameters = Parameters::Zero();
  bool feasible = false;      // every constraint holds under the exact friction law, dense grid
  bool defined = false;       // levels 0–4 hold
  double criterion = 0;       // exact friction, dense grid
  double ss_duration = 0, ds_duration = 0;
  OptimizeStatus status = OptimizeStatus::kUndefined;
  Algorithm algorithm = Algorithm::kSlsqp;
  int iterations = 0;
  long evaluations = 0;
  double elapsed_s = 0;
  std::string limiting_constraint;  // the most violated group when infeasible
};

// Validates the request (throws std::invalid_argument with the field named) and optimizes.
OptimizeResult optimize(const OptimizeRequest& request, const ProgressCallback& progress = {},
                        const CancelToken* cancel = nullptr);

// Settings of the exact-friction verification evaluator that reports a result.
EvaluationSettings verification_settings(const OptimizeRequest& request);

// One optimization per speed (engine/sweep.cpp), results in increasing speed order, each
// warm-started from its neighbour's optimum. `threads` > 1 splits the speeds into chains that run
// at once, each warm-starting outward from its own first speed; the points are the same.
std::vector<OptimizeResult> sweep(const OptimizeRequest& base, const std::vector<double>& speeds,
                                  const ProgressCallback& progress = {}, const CancelToken* cancel = nullptr,
                                  int threads = 1);

// The speeds FROM, FROM + STEP, … ≤ TO, made by index (not by accumulation) and rounded to 12
// significant digits, so that 0.1:0.8:0.05 gives 0.15, not 0.15000000000000002.
std::vector<double> speed_grid(double from, double to, double step);

// The better of two results: feasible first, then defined, then the lower criterion.
bool better(const OptimizeResult& a, const OptimizeResult& b);

// Request validation alone (what `optimize` throws): speed range, robot able to reach the ground…
void validate_request(const OptimizeRequest& request);

}  // namespace gaitsynth
