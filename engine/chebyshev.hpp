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
// The same into `out`, which must already have c.size() + 1 entries (no allocation).
void chebyshev_integral(const Eigen::VectorXd& c, Eigen::VectorXd& out);

// ∫_{-1}^{1} a(x) sign(ω(x)) dx for a smooth a given at the nodes of `rule` and a rate ω whose sign
// is known at the nodes and that can be evaluated anywhere: the integral of the interpolant of a
// is split at the zero crossings of ω (bisection between nodes whose signs differ), so that a
// Coulomb friction term integrates with the accuracy of a smooth one. Buffers are preallocated.
class SignSplitQuadrature {
 public:
  explicit SignSplitQuadrature(const ChebyshevRule& rule);

  template <class Rate>
  double integrate(const Eigen::VectorXd& a, const signed char* sign, Rate&& rate) {
    coefficients_.noalias() = rule_->to_coefficients() * a;
    chebyshev_integral(coefficients_, antiderivative_);
    const Eigen::VectorXd& x = rule_->x();
    const int n = rule_->nodes();
    auto A = [&](double t) { return chebyshev_series(antiderivative_, t); };
    int k0 = 0;
    while (k0 < n - 1 && sign[k0] == 0) ++k0;
    double s = sign[k0] >= 0 ? 1.0 : -1.0, start = 1.0, total = 0;
    for (int k = k0; k + 1 < n; ++k) {
      if (sign[k + 1] == 0 || (sign[k + 1] > 0) == (s > 0)) continue;
      double hi = x[k], lo = x[k + 1];  // rate has sign s at hi, −s at lo
      for (int it = 0; it < 52; ++it) {
        const double mid = 0.5 * (hi + lo);
        ((rate(mid) > 0) == (s > 0) ? hi : lo) = mid;
      }
      const double root = 0.5 * (hi + lo);
      total += s * (A(start) - A(root));
      start = root;
      s = -s;
    }
    return total + s * (A(start) - A(-1.0));
  }

 private:
  const ChebyshevRule* rule_;
  Eigen::VectorXd coefficients_, antiderivative_;
};

}  // namespace gaitsynth
