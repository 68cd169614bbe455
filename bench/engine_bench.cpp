// Engine benchmarks (issues 2 and 3). Fixtures are built once; every batch starts from the same
// state, so the figures are reproducible. Run: ./build/gaitsynth_bench --benchmark_filter=BM_
#include <map>

#include <benchmark/benchmark.h>

#include "engine/gait.hpp"
#include "engine/initial_guess.hpp"
#include "engine/model.hpp"
#include "engine/optimizer.hpp"

namespace {

using namespace gaitsynth;

struct Fixture {
  Robot robot = rabbit();
  Limits limits = default_limits();
  EvaluationSettings settings = [] {
    EvaluationSettings s;
    s.speed = 0.3;
    s.friction_smoothing = 0.05;
    s.ss_intervals = SolverOptions{}.ss_intervals;
    s.ds_intervals = SolverOptions{}.ds_intervals;
    return s;
  }();
  GaitEvaluator evaluator{robot, limits, settings};
  Parameters guess = initial_guess(evaluator, 0.3);
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

const OptimizeResult& optimum_at(double speed) {
  static std::map<double, OptimizeResult> cache;
  auto it = cache.find(speed);
  if (it == cache.end()) it = cache.emplace(speed, optimize(rabbit_request(speed))).first;
  return it->second;
}

void BM_Dynamics(benchmark::State& state) {
  const ModelConstants m(rabbit());
  Vec5<double> th, thd;
  th << 1.4, 1.9, 1.5, -1.6, -2.0;
  thd << -0.5, -0.3, 0.1, 1.2, 0.8;
  for (auto _ : state) {
    Mat5<double> M = mass_matrix(m, th);
    Vec5<double> h = bias_forces(m, th, thd);
    benchmark::DoNotOptimize(M);
    benchmark::DoNotOptimize(h);
    th[0] += 1e-12;  // keep the compiler from hoisting the work
  }
}
BENCHMARK(BM_Dynamics);

void BM_EvaluateGait(benchmark::State& state) {
  Fixture& f = fixture();
  Evaluation e = f.evaluator.make_evaluation();
  for (auto _ : state) {
    f.evaluator.evaluate(f.guess, e);
    benchmark::DoNotOptimize(e.criterion);
  }
  state.counters["rows"] = f.evaluator.layout().rows;
}
BENCHMARK(BM_EvaluateGait)->Unit(benchmark::kMicrosecond);

void BM_EvaluateGaitGradient(benchmark::State& state) {
  Fixture& f = fixture();
  Evaluation e = f.evaluator.make_evaluation();
  for (auto _ : state) {
    f.evaluator.evaluate_with_gradient(f.guess, e);
    benchmark::DoNotOptimize(e.criterion_gradient);
  }
}
BENCHMARK(BM_EvaluateGaitGradient)->Unit(benchmark::kMicrosecond);

void BM_Optimize(benchmark::State& state) {
  const OptimizeRequest r = rabbit_request(0.3);
  bool feasible = true;
  long evaluations = 0;
  for (auto _ : state) {
    const OptimizeResult result = optimize(r);
    feasible = feasible && result.feasible;
    evaluations = result.evaluations;
  }
  state.counters["feasible"] = feasible;
  state.counters["evaluations"] = static_cast<double>(evaluations);
}
BENCHMARK(BM_Optimize)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_OptimizeWarm(benchmark::State& state) {
  OptimizeRequest r = rabbit_request(0.3);
  r.warm_start = optimum_at(0.25).parameters;
  bool feasible = true;
  long evaluations = 0;
  for (auto _ : state) {
    const OptimizeResult result = optimize(r);
    feasible = feasible && result.feasible;
    evaluations = result.evaluations;
  }
  state.counters["feasible"] = feasible;
  state.counters["evaluations"] = static_cast<double>(evaluations);
}
BENCHMARK(BM_OptimizeWarm)->Unit(benchmark::kMillisecond)->Iterations(5);

void BM_Sweep(benchmark::State& state) {
  const std::vector<double> speeds = speed_grid(0.1, 0.8, 0.05);
  int feasible = 0, optimal = 0;
  for (auto _ : state) {
    feasible = optimal = 0;
    for (const OptimizeResult& r : sweep(rabbit_request(0.3), speeds)) {
      feasible += r.feasible;
      optimal += r.status == OptimizeStatus::kOptimal;
    }
  }
  state.counters["feasible_points"] = feasible;
  state.counters["optimal_points"] = optimal;
}
BENCHMARK(BM_Sweep)->Unit(benchmark::kMillisecond)->Iterations(1);

// The sweep of BM_Sweep in one chain and in two chains on two threads, wall time (the goal: two
// threads at most 0.6 of one). The server's sweep job on one and two workers: bench/sweep_job.sh.
void BM_SweepThreads(benchmark::State& state) {
  const std::vector<double> speeds = speed_grid(0.1, 0.8, 0.05);  // the paper's range, as BM_Sweep
  int feasible = 0;
  for (auto _ : state) {
    feasible = 0;
    for (const OptimizeResult& r : sweep(rabbit_request(0.3), speeds, {}, nullptr, static_cast<int>(state.range(0))))
      feasible += r.feasible;
  }
  state.counters["feasible_points"] = feasible;
}
BENCHMARK(BM_SweepThreads)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

}  // namespace
