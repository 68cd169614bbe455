// The semi-infinite constraints (16)–(22) hold on the whole of each phase, the search sees them
// at its Chebyshev nodes only. What the dense verification finds between two search nodes becomes a
// margin of the two search rows around it instead of a margin of the whole group, so
// that a peak between two nodes tightens the problem there and nowhere else (docs/method.md §12).
#pragma once

#include <vector>

#include "engine/gait.hpp"
#include "engine/nlp_problem.hpp"

namespace gaitsynth {

// Adds to `row_margins` (one per row of `search`'s layout, rows ≤ −margin) what the dense, exact
// evaluation `dense_values` shows the search grid misses: for every interval between neighbouring search nodes, the dense rows'
// largest value in it, when above `tolerance` (above 0 for the groups that define the step), is
// added, plus 2·tolerance, to the rows of both its ends. Constant rows map one to one. One-row equalities get the signed dense value as a
// correction of their offset (row + offset = 0): the SS duration's quadrature of a slow gait.
// Clearance rows next to the phase ends take none (the foot and the bound meet the ground there):
// the nearest row inward takes theirs.
void add_verification_margins(const GaitEvaluator& search, const GaitEvaluator& dense, const Eigen::VectorXd& dense_values, double tolerance,
                              std::vector<double>& row_margins);

// The exchange step: every inequality row of the dense, exact evaluation `dense` (with its Jacobian)
// above −band, as a row linear in the parameters for the search problem — the dense constraint
// itself, to first order, instead of a margin on a node near it — held `pad` inside its limit so
// that the linearization's own error (a few 1e-5 after one step) does not cost another round.
// Clearance rows next to the phase ends are left out (zero by construction, their gradients
// rounding).
std::vector<NlpProblem::LinearRow> linearized_dense_rows(const GaitEvaluator& dense_evaluator, const Evaluation& dense,
                                                         double band, double pad);

// The exchange's first-order correction (NlpProblem::DenseCorrection): the dense evaluation's
// equality rows at p less the search grid's, and with `gradients` also the criterion's gradient and
// the equalities' Jacobian rows (zero otherwise), both evaluated with their gradients at the same p.
// The equality groups have no per-node rows: they map one to one.
NlpProblem::DenseCorrection dense_correction(const GaitEvaluator& search, const Evaluation& search_at_p,
                                             const GaitEvaluator& dense, const Evaluation& dense_at_p, bool gradients);

// Adds to the one-row equalities' offsets (row + offset = 0) the signed dense value: what the
// search grid's quadrature misses (the SS duration of a slow gait). Other rows are left as they are.
void add_equality_offsets(const GaitEvaluator& search, const GaitEvaluator& dense, const Eigen::VectorXd& dense_values,
                          std::vector<double>& offsets);

}  // namespace gaitsynth
