// Chebyshev–Lobatto quadrature on [-1, 1]: nodes, Clenshaw–Curtis weights and the spectral
// cumulative-integration matrix. Φ(α) of eq. (12) is an integral from α_iss to every node; with
// these matrices it is one matrix-vector product, spectrally accurate for smooth integrands.
#pragma once

#include <memory>

#include <Eigen/Dense>

namespace gaitsynth {

class ChebyshevRule {
 public:
  explicit ChebyshevRule(int intervals);  // N intervals, N + 1 nodes; node 0 is x = +1
  // The rule of N intervals, built once and shared: building the matrices of the verification grid
  // (128 intervals) takes milliseconds, as long as a warm-started optimization. The most recently
  // asked rules are kept (kSharedRules of them), the others while an evaluator holds them.
  static std::shared_ptr<const ChebyshevRule> shared(int intervals);
  static constexpr int kSharedRules = 16;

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

// Templated twins (double or dual coefficients and abscissa), on raw arrays so that nothing
// is allocated: Clenshaw's recurrence, and the antiderivative vanishing at +1 (out has n + 1).
template <class S, class X>
S chebyshev_series(const S* c, int n, const X& x) {
  S b1 = S(0), b2 = S(0);
  for (int j = n - 1; j >= 1; --j) {
    const S b0 = 2.0 * x * b1 - b2 + c[j];
    b2 = b1;
    b1 = b0;
  }
  return x * b1 - b2 + c[0];
}

template <class S>
void chebyshev_integral(const S* c, int n, S* out) {
  for (int j = 0; j <= n; ++j) out[j] = S(0);
  for (int j = 0; j < n; ++j) {
    if (j == 0) {
      out[1] += c[0];
    } else if (j == 1) {
      out[2] += c[1] / 4.0;
    } else {
      out[j + 1] += c[j] / (2.0 * (j + 1));
      out[j - 1] -= c[j] / (2.0 * (j - 1));
    }
  }
  out[0] -= chebyshev_series(out, n + 1, 1.0);
}

}  // namespace gaitsynth
