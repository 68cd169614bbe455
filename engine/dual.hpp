// A forward-mode dual number: a value and its derivatives along N fixed directions (the N
// parameters of a gait), for the templated kernels of model.hpp, support_phases.hpp and
// chebyshev.hpp.
//
// Why not Eigen's AutoDiffScalar: its operators return expression templates over the derivative
// vector, and in kernels as large as the gait evaluation GCC leaves the assignment loops of those
// expressions out of line — one call per operation and a copy of the vector per temporary; half of
// the gradient evaluation's time went there (docs/method.md §4). Here every operator is a plain
// loop over N doubles that the compiler inlines and vectorizes. The derivative formulas are
// AutoDiffScalar's, operation for operation, so that values and gradients are unchanged; sin_cos
// gives the sine and cosine of one angle from one evaluation of each.
#pragma once

#include <cmath>
#include <type_traits>

#include <Eigen/Core>

namespace gaitsynth {

template <int N>
class Dual {
 public:
  using Derivatives = Eigen::Matrix<double, N, 1>;

  Dual() = default;  // uninitialized, as double (Eigen's matrices of duals are filled before use)
  Dual(double value) : v_(value) {  // NOLINT: a constant converts implicitly
    for (int i = 0; i < N; ++i) d_[i] = 0.0;
  }
  Dual(double value, const Derivatives& derivatives) : v_(value) {
    for (int i = 0; i < N; ++i) d_[i] = derivatives[i];
  }

  double value() const { return v_; }
  double& value() { return v_; }
  // the derivatives as an Eigen vector (a view: the storage is a plain array, trivially copied)
  Eigen::Map<const Derivatives> derivatives() const { return Eigen::Map<const Derivatives>(d_); }
  Eigen::Map<Derivatives> derivatives() { return Eigen::Map<Derivatives>(d_); }
  double derivative(int i) const { return d_[i]; }

  // value v and derivatives f(i), i = 0..N−1: the one loop every operator below is made of
  template <class F>
  static Dual make(double v, F&& f) {
    Dual r;
    r.v_ = v;
    for (int i = 0; i < N; ++i) r.d_[i] = f(i);
    return r;
  }

  Dual operator-() const {
    return make(-v_, [&](int i) { return -d_[i]; });
  }

  friend Dual operator+(const Dual& a, const Dual& b) {
    return make(a.v_ + b.v_, [&](int i) { return a.d_[i] + b.d_[i]; });
  }
  friend Dual operator-(const Dual& a, const Dual& b) {
    return make(a.v_ - b.v_, [&](int i) { return a.d_[i] - b.d_[i]; });
  }
  friend Dual operator*(const Dual& a, const Dual& b) {
    return make(a.v_ * b.v_, [&](int i) { return a.d_[i] * b.v_ + b.d_[i] * a.v_; });
  }
  friend Dual operator/(const Dual& a, const Dual& b) {
    const double inv2 = 1.0 / (b.v_ * b.v_);
    return make(a.v_ / b.v_, [&](int i) { return (a.d_[i] * b.v_ - b.d_[i] * a.v_) * inv2; });
  }

  friend Dual operator+(const Dual& a, double b) { return make(a.v_ + b, [&](int i) { return a.d_[i]; }); }
  friend Dual operator+(double a, const Dual& b) { return make(a + b.v_, [&](int i) { return b.d_[i]; }); }
  friend Dual operator-(const Dual& a, double b) { return make(a.v_ - b, [&](int i) { return a.d_[i]; }); }
  friend Dual operator-(double a, const Dual& b) { return make(a - b.v_, [&](int i) { return -b.d_[i]; }); }
  friend Dual operator*(const Dual& a, double b) { return make(a.v_ * b, [&](int i) { return a.d_[i] * b; }); }
  friend Dual operator*(double a, const Dual& b) { return make(b.v_ * a, [&](int i) { return b.d_[i] * a; }); }
  friend Dual operator/(const Dual& a, double b) {
    const double inv = 1.0 / b;
    return make(a.v_ / b, [&](int i) { return a.d_[i] * inv; });
  }
  friend Dual operator/(double a, const Dual& b) {
    const double scale = -a / (b.v_ * b.v_);
    return make(a / b.v_, [&](int i) { return b.d_[i] * scale; });
  }

  Dual& operator+=(const Dual& b) {
    v_ += b.v_;
    for (int i = 0; i < N; ++i) d_[i] += b.d_[i];
    return *this;
  }
  Dual& operator-=(const Dual& b) {
    v_ -= b.v_;
    for (int i = 0; i < N; ++i) d_[i] -= b.d_[i];
    return *this;
  }
  Dual& operator*=(const Dual& b) { return *this = *this * b; }
  Dual& operator/=(const Dual& b) { return *this = *this / b; }
  Dual& operator+=(double b) {
    v_ += b;
    return *this;
  }
  Dual& operator-=(double b) {
    v_ -= b;
    return *this;
  }
  Dual& operator*=(double b) {
    v_ *= b;
    for (int i = 0; i < N; ++i) d_[i] *= b;
    return *this;
  }
  Dual& operator/=(double b) { return *this = *this / b; }

  // *this += a * b in one pass over the derivatives (the same roundings as the two operations)
  Dual& add_product(double a, const Dual& b) {
    v_ += a * b.v_;
    for (int i = 0; i < N; ++i) d_[i] += b.d_[i] * a;
    return *this;
  }
  Dual& add_product(const Dual& a, const Dual& b) {
    v_ += a.v_ * b.v_;
    for (int i = 0; i < N; ++i) d_[i] += a.d_[i] * b.v_ + b.d_[i] * a.v_;
    return *this;
  }

  // f(x) with f(v) = fv and f'(v) = slope
  Dual chain(double fv, double slope) const {
    return make(fv, [&](int i) { return d_[i] * slope; });
  }

 private:
  double v_;
  double d_[N];
};

template <int N>
Dual<N> sin(const Dual<N>& x) {
  return x.chain(std::sin(x.value()), std::cos(x.value()));
}
template <int N>
Dual<N> cos(const Dual<N>& x) {
  return x.chain(std::cos(x.value()), -std::sin(x.value()));
}
template <int N>
Dual<N> sqrt(const Dual<N>& x) {
  const double r = std::sqrt(x.value());
  return x.chain(r, 0.5 / r);
}
template <int N>
Dual<N> acos(const Dual<N>& x) {
  return x.chain(std::acos(x.value()), -1.0 / std::sqrt(1.0 - x.value() * x.value()));
}

// s += a * b for doubles and duals alike.
template <class A>
inline double& add_product(double& s, const A& a, double b) {
  return s += a * b;
}
template <int N, class A, class B>
Dual<N>& add_product(Dual<N>& s, const A& a, const B& b) {
  if constexpr (std::is_same_v<A, double>) return s.add_product(a, b);
  else if constexpr (std::is_same_v<B, double>) return s.add_product(b, a);
  else return s.add_product(a, b);
}

// Sine and cosine of one angle: for a dual, one sine and one cosine of the value serve both.
inline void sin_cos(double a, double& s, double& c) {
  s = std::sin(a);
  c = std::cos(a);
}
template <int N>
void sin_cos(const Dual<N> a, Dual<N>& s, Dual<N>& c) {  // a by value: s or c may be a
  const double sv = std::sin(a.value()), cv = std::cos(a.value());
  s.value() = sv;
  c.value() = cv;
  for (int i = 0; i < N; ++i) {
    s.derivatives()[i] = a.derivative(i) * cv;
    c.derivatives()[i] = a.derivative(i) * -sv;
  }
}

}  // namespace gaitsynth

namespace Eigen {

// Eigen's matrices of duals, and products of double matrices with them (m.T * q).
template <int N>
struct NumTraits<gaitsynth::Dual<N>> : NumTraits<double> {
  using Real = gaitsynth::Dual<N>;
  using NonInteger = gaitsynth::Dual<N>;
  using Nested = gaitsynth::Dual<N>;
  using Literal = double;
  enum { IsComplex = 0, IsInteger = 0, IsSigned = 1, RequireInitialization = 1, ReadCost = N + 1,
         AddCost = N + 1, MulCost = 3 * N + 1 };
};

template <int N, typename BinaryOp>
struct ScalarBinaryOpTraits<gaitsynth::Dual<N>, double, BinaryOp> {
  using ReturnType = gaitsynth::Dual<N>;
};
template <int N, typename BinaryOp>
struct ScalarBinaryOpTraits<double, gaitsynth::Dual<N>, BinaryOp> {
  using ReturnType = gaitsynth::Dual<N>;
};

}  // namespace Eigen
