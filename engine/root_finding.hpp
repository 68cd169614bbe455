// One root finder for the engine: a sign change of a scalar function inside a bracket.
#pragma once

#include <cmath>

namespace gaitsynth {

// A root of f in the bracket [a, b] (f(a), f(b) of opposite signs, either order), by the Illinois
// variant of regula falsi: superlinear on smooth functions, never leaves the bracket, and still
// converges (like bisection) on a function that is only sign-correct. Stops when |f| ≤ f_tol, when
// the bracket is narrower than x_tol, or after max_iterations; returns the last point tried (the
// bracket's midpoint when it is too narrow). Bracket not valid: returns a.
template <class F>
double find_root(F&& f, double a, double fa, double b, double fb, double x_tol, double f_tol = 0.0,
                 int max_iterations = 100) {
  if (fa == 0) return a;
  if (fb == 0) return b;
  if ((fa > 0) == (fb > 0)) return a;
  int side = 0;
  double x = a;
  for (int it = 0; it < max_iterations; ++it) {
    if (std::abs(b - a) <= x_tol) return 0.5 * (a + b);
    x = (a * fb - b * fa) / (fb - fa);
    // rounding can put the secant point on an end: bisect then
    if (!(x > std::min(a, b) && x < std::max(a, b))) x = 0.5 * (a + b);
    const double fx = f(x);
    if (std::abs(fx) <= f_tol) return x;
    if ((fx > 0) == (fb > 0)) {
      b = x, fb = fx;
      if (side == 1) fa *= 0.5;
      side = 1;
    } else {
      a = x, fa = fx;
      if (side == -1) fb *= 0.5;
      side = -1;
    }
  }
  return x;
}

}  // namespace gaitsynth
