#include "engine/chebyshev.hpp"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace gaitsynth {

ChebyshevRule::ChebyshevRule(int intervals) : n_(intervals) {
  if (n_ < 2) throw std::invalid_argument("ChebyshevRule: need at least 2 intervals");
  const int m = n_ + 1;
  x_.resize(m);
  for (int k = 0; k < m; ++k) x_[k] = std::cos(std::numbers::pi * k / n_);

  // values -> coefficients (discrete cosine transform of the Lobatto values)
  v2c_.resize(m, m);
  for (int j = 0; j < m; ++j) {
    for (int k = 0; k < m; ++k) {
      double v = 2.0 / n_ * std::cos(std::numbers::pi * j * k / n_);
      if (k == 0 || k == n_) v *= 0.5;
      if (j == 0 || j == n_) v *= 0.5;
      v2c_(j, k) = v;
    }
  }

  // cumulative integral from +1 evaluated at the nodes, column by column
  q_.resize(m, m);
  for (int col = 0; col < m; ++col) {
    const Eigen::VectorXd integral = chebyshev_integral(v2c_.col(col));
    for (int k = 0; k < m; ++k) q_(k, col) = chebyshev_series(integral, x_[k]);
  }
  w_ = -q_.row(n_).transpose();  // ∫_{+1}^{-1} f = -∫_{-1}^{1} f
}

std::shared_ptr<const ChebyshevRule> ChebyshevRule::shared(int intervals) {
  static std::mutex mutex;
  static std::vector<std::shared_ptr<const ChebyshevRule>> recent;  // most recent last
  {
    const std::lock_guard<std::mutex> lock(mutex);
    const auto it = std::find_if(recent.begin(), recent.end(), [&](const auto& r) { return r->intervals() == intervals; });
    if (it != recent.end()) {
      std::shared_ptr<const ChebyshevRule> rule = *it;
      recent.erase(it);
      recent.push_back(rule);
      return rule;
    }
  }
  // built outside the lock: two threads asking for a new grid at once may both build it
  auto rule = std::make_shared<const ChebyshevRule>(intervals);
  const std::lock_guard<std::mutex> lock(mutex);
  recent.push_back(rule);
  if (static_cast<int>(recent.size()) > kSharedRules) recent.erase(recent.begin());
  return rule;
}

double chebyshev_series(const Eigen::VectorXd& c, double x) {
  return chebyshev_series(c.data(), static_cast<int>(c.size()), x);
}

Eigen::VectorXd chebyshev_integral(const Eigen::VectorXd& c) {
  Eigen::VectorXd out(c.size() + 1);
  chebyshev_integral(c.data(), static_cast<int>(c.size()), out.data());
  return out;
}

}  // namespace gaitsynth
