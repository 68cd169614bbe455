// The dual numbers of engine/dual.hpp: every operator's derivatives against the exact rule (sum,
// product, quotient, with doubles on either side), every elementary function and a composite
// through Eigen's products against central differences, and sin_cos against sin and cos.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/dual.hpp"
#include "engine/model.hpp"

namespace gaitsynth::test {
namespace {

using D = Dual<3>;
using Grad = D::Derivatives;

// x with derivatives gx (a variable seeded along chosen directions)
D dual(double x, const Grad& gx) { return D(x, gx); }

void expect_dual(const D& got, double value, const Grad& derivatives, double tol = 1e-15) {
  EXPECT_NEAR(got.value(), value, tol * (1 + std::abs(value)));
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(got.derivatives()[i], derivatives[i], tol * (1 + derivatives.cwiseAbs().maxCoeff())) << "direction " << i;
}

TEST(Dual, OperatorsFollowTheExactRules) {
  const Grad ga(1.0, -2.0, 0.5), gb(0.25, 3.0, -1.5);
  const double a = 1.7, b = -0.6, c = 2.5;
  const D x = dual(a, ga), y = dual(b, gb);
  expect_dual(x + y, a + b, ga + gb);
  expect_dual(x - y, a - b, ga - gb);
  expect_dual(-x, -a, -ga);
  expect_dual(x * y, a * b, ga * b + gb * a);
  expect_dual(x / y, a / b, (ga * b - gb * a) / (b * b));
  expect_dual(x + c, a + c, ga);
  expect_dual(c + x, a + c, ga);
  expect_dual(x - c, a - c, ga);
  expect_dual(c - x, c - a, -ga);
  expect_dual(x * c, a * c, ga * c);
  expect_dual(c * x, a * c, ga * c);
  expect_dual(x / c, a / c, ga / c);
  expect_dual(c / x, c / a, -c * ga / (a * a));
  D z = x;
  z += y;
  z -= 2.0 * y;
  z *= y;
  z /= c;
  expect_dual(z, (a - b) * b / c, ((ga - gb) * b + gb * (a - b)) / c);
  // a constant has no derivatives, and the seed's Eigen view writes through
  expect_dual(D(c), c, Grad::Zero());
  D seeded(0.0);
  seeded.derivatives() = Grad::Unit(1);
  expect_dual(seeded, 0.0, Grad::Unit(1));
}

TEST(Dual, ElementaryFunctionsAndSinCos) {
  const Grad g(0.3, -1.0, 2.0);
  const double a = 0.4;
  const D x = dual(a, g);
  expect_dual(sin(x), std::sin(a), std::cos(a) * g);
  expect_dual(cos(x), std::cos(a), -std::sin(a) * g);
  expect_dual(sqrt(x), std::sqrt(a), 0.5 / std::sqrt(a) * g);
  expect_dual(acos(x), std::acos(a), -1.0 / std::sqrt(1 - a * a) * g);
  expect_dual(x.chain(std::exp(a), std::exp(a)), std::exp(a), std::exp(a) * g);
  // sin_cos gives exactly what sin and cos give, for doubles and duals
  D s, c;
  sin_cos(x, s, c);
  EXPECT_EQ(s.value(), sin(x).value());
  EXPECT_EQ(c.value(), cos(x).value());
  EXPECT_EQ(s.derivatives(), sin(x).derivatives());
  EXPECT_EQ(c.derivatives(), cos(x).derivatives());
  double sd, cd;
  sin_cos(a, sd, cd);
  EXPECT_EQ(sd, std::sin(a));
  EXPECT_EQ(cd, std::cos(a));
}

// A composite through every operation the kernels use, Eigen products of double matrices with
// dual vectors included, against central differences in each of the three directions.
template <class S>
S composite(const Eigen::Matrix<S, 3, 1>& p) {
  using std::acos;
  using std::cos;
  using std::sin;
  using std::sqrt;
  Eigen::Matrix<double, 2, 3> a;
  a << 1.0, -0.5, 2.0, 0.25, 3.0, -1.0;
  const Eigen::Matrix<S, 2, 1> v = a * p;
  Eigen::Matrix<S, 2, 1> u;
  sin_cos(S(v[0] * p[2]), u[0], u[1]);
  const S r = sqrt(S(v.squaredNorm() + 1.0));
  return u.dot(v) / r + acos(S(0.3 * sin(p[0]))) - 2.0 / (cos(p[1]) + 3.0);
}

TEST(Dual, CompositeMatchesCentralDifferences) {
  const Eigen::Vector3d p0(0.3, -0.7, 0.45);
  Eigen::Matrix<D, 3, 1> pd;
  for (int i = 0; i < 3; ++i) pd[i] = D(p0[i], Grad::Unit(i));
  const D f = composite(pd);
  EXPECT_NEAR(f.value(), composite<double>(p0), 1e-14);  // Eigen sums doubles in another order
  for (int i = 0; i < 3; ++i) {
    const double h = 1e-6;
    const double fd = (composite<double>(p0 + h * Eigen::Vector3d::Unit(i)) - composite<double>(p0 - h * Eigen::Vector3d::Unit(i))) / (2 * h);
    EXPECT_NEAR(f.derivatives()[i], fd, 1e-8 * (1 + std::abs(fd))) << "direction " << i;
    EXPECT_GT(std::abs(f.derivatives()[i]), 1e-3) << "direction " << i << " has no derivative to compare";
  }
}

// The shared trigonometry of a configuration is that of the angles and their differences.
TEST(Dual, ChainTrigIsTheAnglesAndTheirDifferences) {
  Eigen::Matrix<double, 5, 1> th;
  th << 1.4, 2.9, 1.6, 4.2, 4.6;
  const ChainTrig<double> t = chain_trig(th);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(t.sin[i], std::sin(th[i]));
    EXPECT_EQ(t.cos[i], std::cos(th[i]));
    for (int j = 0; j < 5; ++j) {
      EXPECT_NEAR(t.sin_diff(i, j), std::sin(th[i] - th[j]), 1e-15);
      EXPECT_NEAR(t.cos_diff(i, j), std::cos(th[i] - th[j]), 1e-15);
    }
  }
}

}  // namespace
}  // namespace gaitsynth::test
