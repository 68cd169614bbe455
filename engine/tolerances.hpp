// The engine's tolerances, each named once with what it means. Constraint rows are scaled (torques
// by the template's peak, forces by the weight, angles in rad, lengths by the leg), so one number
// means the same physical size for every robot of RABBIT's proportions.
#pragma once

namespace gaitsynth {

// A constraint row counts as satisfied when value ≤ this (|value| for equalities), in the rows'
// scaled units: 1.4 mN m of torque, 3 mN of force, 10 µrad, 10 µm/m. This is what `feasible` means
// in every document.
inline constexpr double kConstraintTolerance = 1e-5;

// While searching, a point counts as satisfying its search problem (every row within its margin) at
// this much: tighter than kConstraintTolerance so that what the search accepts also verifies.
inline constexpr double kSearchTolerance = 1e-7;

// Row tolerances handed to NLopt (SLSQP stops only when the rows hold to these).
inline constexpr double kSolverInequalityTolerance = 1e-8;
inline constexpr double kSolverEqualityTolerance = 1e-9;

// Relative step and criterion changes at which a stage of the search is converged.
inline constexpr double kStageStepTolerance = 1e-7;
inline constexpr double kStageCriterionTolerance = 1e-10;

// The projection (31) onto the computable region aims this far inside it (scaled rows), so that
// the projected point is computable despite rounding.
inline constexpr double kProjectionMargin = 1e-6;

// Reaching levels 0–4 (stage 1) aims this far inside each level's rows.
inline constexpr double kReachLevelMargin = 1e-3;

}  // namespace gaitsynth
