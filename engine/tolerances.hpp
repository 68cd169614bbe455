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
// the projected point is computable despite rounding and inside the full problem's own margin on
// those rows (kDefiningRowMargin below): with both at 1e-6, random starts at 0.3–0.7 m/s took 35265
// evaluations in all, with 1e-5 here 30615 (34459 before either margin).
inline constexpr double kProjectionMargin = 1e-5;

// The full problem holds the rows that define the step (levels 0–4) this far inside their limits.
// SLSQP meets an active row from outside, and beyond a defining row no step exists: at 0.1 m/s,
// where the optimum lies against f > 0 in SS, the search crept towards it for hundreds of
// evaluations through points it could not count as feasible (warm-started from 0.15 m/s: 860–1570
// evaluations depending on the path there; with this margin 830–960, the criterion 2e-8 higher).
inline constexpr double kDefiningRowMargin = 1e-6;

// Reaching levels 0–4 (stage 1) aims this far inside each level's rows.
inline constexpr double kReachLevelMargin = 1e-3;

}  // namespace gaitsynth
