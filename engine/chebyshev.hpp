// Chebyshev–Lobatto quadrature on [-1, 1]: nodes, Clenshaw–Curtis weights and the spectral
// cumulative-integration matrix. Φ(α) of eq. (12) is an integral from α_iss to every node; with
// these matrices it is one matrix-vector product, spectrally accurate for smooth integrands.
#pragma once

#include <Eigen/Dense>

namespace gaitsynth {

class ChebyshevRule {
 public:
  explicit ChebyshevRule(int intervals);  // N intervals, N + 1 nodes; node 0 is x = +1

  int intervals() const { return n_; }
  int nodes() const { return n_ + 1; }
  const Eigen::VectorXd& x() const { return x_; }
  // ∫_{-1}^{1} f ≈ weights · f(x)
  const Eigen::VectorXd& weights() const { return w_; }
  // (cumulative · f(x))_k ≈ ∫_{+1}^{x_k} f
  const Eigen::MatrixXd& cumulative() const { return q_; }
  // Chebyshev coefficients c of the interpolant, f(x) = Σ c_j T_j(x)
  const Eigen::MatrixXd& to_coefficients() const { return v2c_; }

 private:
  int n_;
  Eigen::VectorXd x_, w_;
  Eigen::MatrixXd q_, v2c_;
};

// Σ c_j T_j(x) by Clenshaw's recurrence.
double chebyshev_series(const Eigen::VectorXd& c, double x);
// Coefficients of the antiderivative that vanishes at x = +1 (one more coefficient than c).
Eigen::VectorXd chebyshev_integral(const Eigen::VectorXd& c);

}  // namespace gaitsynth
