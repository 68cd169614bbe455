// BM_Simulate: 20 half steps of the 0.3 m/s optimum in MuJoCo at 1 kHz, closed loop (sim/simulate.hpp).
// The gait is optimized once, outside the timed loop; each iteration builds the model and simulates.
#include <benchmark/benchmark.h>

#include "engine/optimizer.hpp"
#include "sim/simulate.hpp"

namespace {

const gaitsynth::io::StoredGait& gait() {
  static const gaitsynth::io::StoredGait g = [] {
    gaitsynth::OptimizeRequest request;
    request.speed = 0.3;
    request.robot = gaitsynth::rabbit();
    request.limits = gaitsynth::default_limits();
    return gaitsynth::io::StoredGait{request, gaitsynth::optimize(request)};
  }();
  return g;
}

void BM_Simulate(benchmark::State& state) {
  gaitsynth::sim::SimulationSettings settings;
  settings.half_steps = 20;
  double simulated = 0;
  for (auto _ : state) {
    const gaitsynth::sim::SimulationReport r = gaitsynth::sim::simulate(gait(), settings);
    simulated = r.simulated_time;
    benchmark::DoNotOptimize(r.half_steps_completed);
  }
  state.counters["simulated_s"] = simulated;
  // real-time factor: simulated seconds per CPU second
  state.counters["x_real_time"] = benchmark::Counter(simulated * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Simulate)->Unit(benchmark::kMillisecond);

}  // namespace
