#include "server/convergence.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "engine/decimal.hpp"

namespace gaitsynth::server {

void ConvergenceHistory::add(const Progress& p) {
  if (p.evaluations < last_evaluations_) offset_ += last_evaluations_;
  if (p.evaluations == last_evaluations_) return;
  last_evaluations_ = p.evaluations;
  latest_ = {offset_ + p.evaluations, p.criterion, p.max_violation, p.level};
  has_latest_ = true;
  if (seen_++ % stride_ != 0) return;
  points_.push_back(latest_);
  if (points_.size() >= kMaxPoints) {
    // full: keep every other point and from now on one report in twice as many
    std::size_t kept = 0;
    for (std::size_t i = 0; i < points_.size(); i += 2) points_[kept++] = points_[i];
    points_.resize(kept);
    stride_ *= 2;
  }
}

nlohmann::json ConvergenceHistory::to_json() const {
  // six significant digits: what a chart needs, a third of the text of a full double
  const auto number = [](double v) {
    if (!std::isfinite(v)) return nlohmann::json(nullptr);
    return nlohmann::json(rounded_to_digits(v, 6));
  };
  nlohmann::json out = nlohmann::json::array();
  for (const Point& q : points_) out.push_back({q.evaluations, number(q.criterion), number(q.max_violation), q.level});
  if (has_latest_ && (points_.empty() || points_.back().evaluations != latest_.evaluations))
    out.push_back({latest_.evaluations, number(latest_.criterion), number(latest_.max_violation), latest_.level});
  return out;
}

}  // namespace gaitsynth::server
