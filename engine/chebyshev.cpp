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
  double b1 = 0, b2 = 0;
  for (Eigen::Index j = c.size() - 1; j >= 1; --j) {
    const double b0 = 2 * x * b1 - b2 + c[j];
    b2 = b1;
    b1 = b0;
  }
  return x * b1 - b2 + c[0];
}

Eigen::VectorXd chebyshev_integral(const Eigen::VectorXd& c) {
  Eigen::VectorXd out(c.size() + 1);
  chebyshev_integral(c, out);
  return out;
}

void chebyshev_integral(const Eigen::VectorXd& c, Eigen::VectorXd& out) {
  const Eigen::Index n = c.size();
  out.setZero();
  // ∫T0 = T1, ∫T1 = T2/4, ∫Tj = (T_{j+1}/(j+1) - T_{j-1}/(j-1))/2
  for (Eigen::Index j = 0; j < n; ++j) {
    if (j == 0) {
      out[1] += c[0];
    } else if (j == 1) {
      out[2] += c[1] / 4.0;
    } else {
      out[j + 1] += c[j] / (2.0 * (j + 1));
      out[j - 1] -= c[j] / (2.0 * (j - 1));
    }
  }
  out[0] -= chebyshev_series(out, 1.0);  // vanish at x = +1
}

}  // namespace gaitsynth
