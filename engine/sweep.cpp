// Sweeps over speed: chains of warm-started optimizations (engine/optimizer.hpp).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "engine/decimal.hpp"
#include "engine/optimizer.hpp"

namespace gaitsynth {

namespace {

// A chain: the sorted speeds [begin, end), solved from `first` outward in both directions.
struct Chain {
  size_t begin = 0, end = 0, first = 0;
};

// Where walking is easiest (a moderate Froude speed, v/√(gL) ≈ 0.12): a chain starts at its speed
// nearest to it, so that its first, cold-started point is its most reliable one.
size_t easiest_index(const std::vector<double>& order, size_t begin, size_t end, const Robot& robot) {
  const double easiest = 0.12 * std::sqrt(robot.gravity * robot.leg_length());
  size_t first = begin;
  for (size_t i = begin + 1; i < end; ++i)
    if (std::abs(order[i] - easiest) < std::abs(order[first] - easiest)) first = i;
  return first;
}

}  // namespace

std::vector<double> speed_grid(double from, double to, double step) {
  std::vector<double> out;
  if (!(step > 0) || !(to >= from)) return out;
  const double slack = 1e-9 * std::max(1.0, std::abs(to));
  for (long i = 0;; ++i) {
    const double v = from + static_cast<double>(i) * step;
    if (v > to + slack) break;
    out.push_back(rounded_to_digits(v, 12));
  }
  return out;
}

std::vector<OptimizeResult> sweep(const OptimizeRequest& base, const std::vector<double>& speeds,
                                  const ProgressCallback& progress, const CancelToken* cancel, int threads) {
  std::vector<double> order(speeds);
  std::sort(order.begin(), order.end());
  const size_t n = order.size();
  std::vector<OptimizeResult> out(n);
  if (n == 0) return out;
  for (double v : order) {  // bad input throws here, before any thread starts
    OptimizeRequest r = base;
    r.speed = v;
    validate_request(r);
  }
  const auto cancelled = [&] { return cancel && cancel->is_cancelled(); };

  // Progress from several chains: one lock around the shared points and the caller's callback.
  std::mutex lock;
  std::vector<SweepPoint> points(n);
  std::vector<char> solved(n, 0);
  for (size_t i = 0; i < n; ++i) points[i].speed = order[i];

  auto solve = [&](size_t i, const std::optional<Parameters>& neighbour) {
    ProgressCallback point_progress;
    if (progress)
      point_progress = [&, i](const Progress& p) {
        const std::lock_guard<std::mutex> guard(lock);
        Progress q = p;
        q.sweep_point = static_cast<int>(i);
        q.sweep_points = points;
        progress(q);
      };
    OptimizeRequest r = base;
    r.speed = order[i];
    r.warm_start = neighbour;
    OptimizeResult res = optimize(r, point_progress, cancel);
    if (!res.feasible && neighbour && !cancelled()) {
      r.warm_start.reset();  // the neighbour's gait did not carry over: start afresh
      OptimizeResult fresh = optimize(r, point_progress, cancel);
      if (better(fresh, res)) res = fresh;
    }
    {
      const std::lock_guard<std::mutex> guard(lock);
      points[i] = {order[i], true, res.criterion, res.feasible};
      solved[i] = 1;
      out[i] = res;
    }
    return res.feasible ? std::optional<Parameters>(res.parameters) : neighbour;
  };
  auto run_chain = [&](const Chain& c) {
    const std::optional<Parameters> middle = solve(c.first, base.warm_start);
    std::optional<Parameters> previous = middle;
    for (size_t i = c.first + 1; i < c.end && !cancelled(); ++i) previous = solve(i, previous);
    previous = middle;
    for (size_t i = c.first; i-- > c.begin && !cancelled();) previous = solve(i, previous);
  };

  // Contiguous chains of nearly equal length, one per thread.
  const size_t k = static_cast<size_t>(std::clamp<long>(threads, 1, static_cast<long>(n)));
  std::vector<Chain> chains(k);
  for (size_t c = 0; c < k; ++c) {
    chains[c].begin = c * n / k;
    chains[c].end = (c + 1) * n / k;
    chains[c].first = easiest_index(order, chains[c].begin, chains[c].end, base.robot);
  }
  if (k == 1) {
    run_chain(chains[0]);
  } else {
    std::vector<std::thread> workers;
    for (size_t c = 1; c < k; ++c) workers.emplace_back(run_chain, chains[c]);
    run_chain(chains[0]);
    for (std::thread& w : workers) w.join();
  }
  for (size_t i = 0; i < n; ++i)
    if (!solved[i]) {
      out[i].status = OptimizeStatus::kCancelled;
      out[i].algorithm = base.solver.algorithm;
    }
  return out;
}

}  // namespace gaitsynth
