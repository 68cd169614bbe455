// The 18 parameters of the gait family (docs/method.md §8), described once: the name
// used in documents, the unit, the typical size (the optimizer's scaling, random starts and the
// tests' finite-difference steps) and the box the optimizer searches in. Indexed by ParameterIndex.
#pragma once

#include <array>
#include <numbers>

#include <Eigen/Dense>

namespace gaitsynth {

constexpr int kParameterCount = 18;
using Parameters = Eigen::Matrix<double, kParameterCount, 1>;
using ParameterMatrix = Eigen::Matrix<double, kParameterCount, kParameterCount>;

enum ParameterIndex {
  kDoubleSupportDuration = 0,  // T_ds, s
  kAlphaIds, kDelta1Ids, kTorsoIds,  // DS start configuration, rad
  kAlphaFds, kDelta1Fds, kTorsoFds,  // DS end configuration, rad
  kStepLength,                       // d, m
  kAlphaDotIss, kDelta1SlopeIss, kDelta2SlopeIss,  // SS start velocity: rad/s, dδ/dα
  kAlphaDotFss, kDelta1SlopeFss, kDelta2SlopeFss,  // SS end velocity
  kDelta1Int, kTorsoInt, kSwingFootXInt, kSwingFootYInt,  // SS intermediate configuration
};

struct ParameterInfo {
  ParameterIndex index;
  const char* name;  // in the JSON documents
  const char* unit;
  double scale;      // typical size of a change of this parameter near an optimum
  // Search box: lower + lower_per_leg · L ≤ p ≤ upper + upper_per_leg · L, L the leg length.
  double lower, lower_per_leg, upper, upper_per_leg;
};

// In the order of ParameterIndex (checked at compile time below).
namespace parameter_table {
inline constexpr double pi = std::numbers::pi, two_pi = 2 * std::numbers::pi;
inline constexpr std::array<ParameterInfo, kParameterCount> rows = {{
    {kDoubleSupportDuration, "T_ds", "s", 0.05, 0.005, 0, 1.0, 0},
    {kAlphaIds, "alpha_ids", "rad", 0.1, 0, 0, pi, 0},
    {kDelta1Ids, "delta1_ids", "rad", 0.1, -two_pi, 0, 0, 0},
    {kTorsoIds, "theta_ids", "rad", 0.1, 0, 0, pi, 0},
    {kAlphaFds, "alpha_fds", "rad", 0.1, 0, 0, pi, 0},
    {kDelta1Fds, "delta1_fds", "rad", 0.1, -two_pi, 0, 0, 0},
    {kTorsoFds, "theta_fds", "rad", 0.1, 0, 0, pi, 0},
    {kStepLength, "d", "m", 0.1, 0, 0.02, 0, 2},
    {kAlphaDotIss, "alpha_dot_iss", "rad/s", 0.5, -20, 0, -1e-3, 0},
    {kDelta1SlopeIss, "delta1_slope_iss", "", 0.5, -20, 0, 20, 0},
    {kDelta2SlopeIss, "delta2_slope_iss", "", 0.5, -20, 0, 20, 0},
    {kAlphaDotFss, "alpha_dot_fss", "rad/s", 0.5, -20, 0, -1e-3, 0},
    {kDelta1SlopeFss, "delta1_slope_fss", "", 0.5, -20, 0, 20, 0},
    {kDelta2SlopeFss, "delta2_slope_fss", "", 0.5, -20, 0, 20, 0},
    {kDelta1Int, "delta1_int", "rad", 0.1, -two_pi, 0, 0, 0},
    {kTorsoInt, "theta_int", "rad", 0.1, 0, 0, pi, 0},
    {kSwingFootXInt, "x_p_int", "m", 0.1, 0, -1, 0, 1},
    {kSwingFootYInt, "y_p_int", "m", 0.05, 0, 0, 0, 1},
}};
}  // namespace parameter_table
inline constexpr const std::array<ParameterInfo, kParameterCount>& kParameterTable = parameter_table::rows;

constexpr bool parameter_table_in_index_order() {
  for (int i = 0; i < kParameterCount; ++i)
    if (kParameterTable[i].index != i) return false;
  return true;
}
static_assert(parameter_table_in_index_order(), "kParameterTable rows must follow ParameterIndex");

// Names used in the JSON documents, in the order of the paper's list.
inline constexpr std::array<const char*, kParameterCount> kParameterNames = [] {
  std::array<const char*, kParameterCount> names{};
  for (int i = 0; i < kParameterCount; ++i) names[i] = kParameterTable[i].name;
  return names;
}();

// The scale column as a vector.
inline Parameters parameter_scales() {
  Parameters s;
  for (int i = 0; i < kParameterCount; ++i) s[i] = kParameterTable[i].scale;
  return s;
}

// The search box for a robot of leg length `leg` (m).
inline void parameter_bounds(double leg, Parameters& lo, Parameters& hi) {
  for (int i = 0; i < kParameterCount; ++i) {
    lo[i] = kParameterTable[i].lower + kParameterTable[i].lower_per_leg * leg;
    hi[i] = kParameterTable[i].upper + kParameterTable[i].upper_per_leg * leg;
  }
}

}  // namespace gaitsynth
