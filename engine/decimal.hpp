// Decimal rounding of doubles, for numbers a user reads back: grids made by index (a sweep's speeds,
// a study's axis values) and charted histories. One place, so every grid rounds the same way.
#pragma once

#include <cstdio>
#include <cstdlib>

namespace gaitsynth {

// `v` rounded to `digits` significant decimal digits (1 to 17): 0.15000000000000002 → 0.15 at 12.
inline double rounded_to_digits(double v, int digits) {
  char text[40];
  std::snprintf(text, sizeof text, "%.*g", digits, v);
  return std::strtod(text, nullptr);
}

}  // namespace gaitsynth
