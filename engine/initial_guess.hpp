// A starting gait for any speed, built from the robot's geometry alone (no table of tuned guesses).
#pragma once

#include <random>

#include "engine/gait.hpp"

namespace gaitsynth {

// A symmetric gait: upright torso, both legs slightly bent in DS, the swing foot lifted to twice the
// clearance height at mid-stance; α̇_iss chosen so that the speed equality (22) holds and α̇_fss set
// to the integrated end velocity, so both equalities hold (when the SS integration is defined).
Parameters initial_guess(const GaitEvaluator& evaluator, double speed);

// Make the two equalities hold by adjusting α̇_fss (exact: SS does not depend on it) and, when
// `fix_speed`, α̇_iss by a secant search. Returns false if the SS integration is undefined.
bool make_consistent(const GaitEvaluator& evaluator, Parameters& p, bool fix_speed);

// A random perturbation of `p` with the given relative size (multistart), then made consistent.
Parameters perturbed_guess(const GaitEvaluator& evaluator, const Parameters& p, double size, std::mt19937_64& rng);

}  // namespace gaitsynth
