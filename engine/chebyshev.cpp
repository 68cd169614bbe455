#include "engine/chebyshev.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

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

double chebyshev_series(const Eigen::VectorXd& c, double x) {
  return chebyshev_series(c.data(), static_cast<int>(c.size()), x);
}

Eigen::VectorXd chebyshev_integral(const Eigen::VectorXd& c) {
  Eigen::VectorXd out(c.size() + 1);
  chebyshev_integral(c.data(), static_cast<int>(c.size()), out.data());
  return out;
}

}  // namespace gaitsynth
