// Sweeps over speed: chains of warm-started optimizations (engine/optimizer.hpp).
#include <algorithm>
#include <cmath>
#include <limits>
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

// How far along the secant through a chain's two last points the next warm start is taken
// (0: the last point itself), at the slow speeds only (expected_cost above 1), where the optimum
// moves fast with the speed. Measured down to 0.1 m/s from 0.2–0.35 m/s: 0.1 m/s took 834–955
// evaluations from the last point, 723–850 along the whole secant, 654–704 along half of it. At
// the other speeds of 0.1–0.8 m/s half the secant saved 2 % of the evaluations and, with the
// Coulomb law's nearby optima, took 0.5 m/s to another one 0.1 % higher.
constexpr double kSecantDamping = 0.5;

// Where walking is easiest (a moderate Froude speed, v/√(gL) ≈ 0.12): a chain starts at its speed
// nearest to it, so that its first, cold-started point is its most reliable one.
size_t easiest_index(const std::vector<double>& order, size_t begin, size_t end, const Robot& robot) {
  const double easiest = 0.12 * std::sqrt(robot.gravity * robot.leg_length());
  size_t first = begin;
  for (size_t i = begin + 1; i < end; ++i)
    if (std::abs(order[i] - easiest) < std::abs(order[first] - easiest)) first = i;
  return first;
}

// What a speed is expected to cost, in typical points: slow gaits cost far more (their optimum
// lies against f > 0 and α̇ < 0 through mid-stance, and they take the dense polish, docs/method.md
// §12). Measured in a 0.1–0.8 m/s sweep when this was fitted: 0.59 s at 0.1 m/s, 0.03–0.15 s at
// every other speed; 5.6 s at 0.05 m/s (now 0.31 s, 0.01–0.08 s and 6.3 s). (v_ref / v)⁴ below
// v_ref = 0.068 √(gL) (0.19 m/s for RABBIT) gives 13 at 0.1 and 208 at 0.05; the split it makes of
// the paper's range on two threads (after 0.2 m/s) gives chains of 0.40 and 0.37 s.
double expected_cost(double speed, const Robot& robot) {
  const double reference = 0.068 * std::sqrt(robot.gravity * robot.leg_length());
  return speed >= reference ? 1.0 : std::pow(reference / speed, 4);
}

// Contiguous chains [begin, end) of the sorted speeds, at most `k`, whose largest expected cost is
// the least (the chains run at once: the sweep takes as long as its costliest chain). A chain holds
// a speed of typical cost when the sweep has one, so that no costly speed is started cold: its
// warm start comes from its chain's easier end, as in a single chain (measured: the 0.1–0.8 m/s
// sweep split after 0.2 m/s gives the one chain's points to the digit; split in the middle, 0.45–0.55
// m/s ended up to 0.5 % apart).
std::vector<Chain> balanced_chains(const std::vector<double>& order, size_t k, const Robot& robot) {
  const size_t n = order.size();
  std::vector<double> prefix(n + 1, 0.0);
  std::vector<int> typical_prefix(n + 1, 0);
  for (size_t i = 0; i < n; ++i) {
    const double c = expected_cost(order[i], robot);
    prefix[i + 1] = prefix[i] + c;
    typical_prefix[i + 1] = typical_prefix[i] + (c == 1.0 ? 1 : 0);
  }
  const bool any_typical = typical_prefix[n] > 0;
  const auto admissible = [&](size_t b, size_t e) { return !any_typical || typical_prefix[e] > typical_prefix[b]; };
  // best[j][e]: the least largest cost of splitting [0, e) into j chains; cut[j][e] the last cut
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<std::vector<double>> best(k + 1, std::vector<double>(n + 1, inf));
  std::vector<std::vector<size_t>> cut(k + 1, std::vector<size_t>(n + 1, 0));
  best[0][0] = 0;
  for (size_t j = 1; j <= k; ++j)
    for (size_t e = 1; e <= n; ++e)
      for (size_t b = j - 1; b < e; ++b) {
        if (best[j - 1][b] == inf || !admissible(b, e)) continue;
        const double worst = std::max(best[j - 1][b], prefix[e] - prefix[b]);
        if (worst < best[j][e]) best[j][e] = worst, cut[j][e] = b;
      }
  size_t chains = 1;  // the fewest chains that reach the least largest cost
  for (size_t j = 1; j <= k; ++j)
    if (best[j][n] < best[chains][n]) chains = j;
  std::vector<Chain> out(chains);
  for (size_t j = chains, e = n; j > 0; --j) {
    out[j - 1].begin = cut[j][e];
    out[j - 1].end = e;
    out[j - 1].first = easiest_index(order, out[j - 1].begin, e, robot);
    e = cut[j][e];
  }
  return out;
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

  // `start`: the warm start predicted along the chain, `neighbour`: the last point solved (feasible)
  auto solve = [&](size_t i, const std::optional<Parameters>& start, const std::optional<Parameters>& neighbour) {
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
    r.warm_start = start;
    OptimizeResult res = optimize(r, point_progress, cancel);
    if (!res.feasible && start != neighbour && neighbour && !cancelled()) {
      r.warm_start = neighbour;  // the prediction did not carry over: the neighbour's gait itself
      OptimizeResult plain = optimize(r, point_progress, cancel);
      if (better(plain, res)) res = plain;
    }
    if (!res.feasible && r.warm_start && !cancelled()) {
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
    return res.feasible ? std::optional<Parameters>(res.parameters) : std::nullopt;
  };
  // A speed solved feasible in a chain, for the secant through the two last ones.
  struct Solved {
    double speed;
    Parameters p;
  };
  // One direction of a chain from its first point (if that ended feasible): each speed
  // warm-started from the last feasible point, at the slow speeds from the secant through the two
  // last (docs/method.md §12 item 8); from the caller's warm start while the chain has none.
  auto run_outward = [&](const Chain& c, std::optional<Solved> last, bool upward) {
    std::optional<Solved> before;
    const auto next = [&](size_t i) -> std::optional<size_t> {
      if (upward) return i + 1 < c.end ? std::optional<size_t>(i + 1) : std::nullopt;
      return i > c.begin ? std::optional<size_t>(i - 1) : std::nullopt;
    };
    for (std::optional<size_t> i = next(c.first); i && !cancelled(); i = next(*i)) {
      const std::optional<Parameters> neighbour = last ? std::optional<Parameters>(last->p) : base.warm_start;
      std::optional<Parameters> start = neighbour;
      if (before && expected_cost(order[*i], base.robot) > 1.0)
        start = Parameters(last->p + kSecantDamping * ((order[*i] - last->speed) / (last->speed - before->speed)) *
                                         (last->p - before->p));
      const std::optional<Parameters> solved = solve(*i, start, neighbour);
      if (!solved) continue;
      before = last;
      last = Solved{order[*i], *solved};
    }
  };
  auto run_chain = [&](const Chain& c) {
    const std::optional<Parameters> first = solve(c.first, base.warm_start, base.warm_start);
    const std::optional<Solved> start = first ? std::optional<Solved>(Solved{order[c.first], *first}) : std::nullopt;
    run_outward(c, start, true);
    if (!cancelled()) run_outward(c, start, false);
  };

  // Contiguous chains of nearly equal expected cost, at most one per thread.
  const size_t k = static_cast<size_t>(std::clamp<long>(threads, 1, static_cast<long>(n)));
  const std::vector<Chain> chains = balanced_chains(order, k, base.robot);
  if (chains.size() == 1) {
    run_chain(chains[0]);
  } else {
    std::vector<std::thread> workers;
    for (size_t c = 1; c < chains.size(); ++c) workers.emplace_back(run_chain, chains[c]);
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
