// The convergence history of a job: criterion and largest violation against the evaluations,
// thinned to a bounded number of points so that it can be stored with the job's summary (and a
// reopened job still shows how it converged).
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/optimizer.hpp"

namespace gaitsynth::server {

class ConvergenceHistory {
 public:
  static constexpr std::size_t kMaxPoints = 200;

  // One progress report. Evaluations restart at each optimization of a sweep or a restart; the
  // history counts them on, so its x axis keeps growing.
  void add(const Progress& p);

  // [[evaluations, criterion | null, max_violation | null, level], ...], at most kMaxPoints + 1
  // (the latest report is always the last point).
  nlohmann::json to_json() const;

  std::size_t size() const { return points_.size(); }

 private:
  struct Point {
    long evaluations;
    double criterion, max_violation;
    int level;
  };
  std::vector<Point> points_;
  Point latest_{};
  bool has_latest_ = false;
  long offset_ = 0, last_evaluations_ = -1;
  long stride_ = 1, seen_ = 0;  // keep one report in `stride_`
};

}  // namespace gaitsynth::server
