#include "engine/semi_infinite.hpp"

#include <algorithm>

namespace gaitsynth {

namespace {

// Scaled change of a row per scaled parameter below which p cannot move it.
constexpr double kImmovableSlope = 1e-6;

// A clearance row this close to a phase end is zero by construction: the foot and the bound both
// meet the ground there.
bool next_to_phase_end(const ChebyshevRule& rule, int node) {
  const double s = 0.5 * (1.0 - rule.x()[node]);
  return s < 0.05 || s > 0.95;
}

// Where the rows of a per-node group sit: node-major, SS nodes first (`per_ss` rows each, the
// first `skip` and last `skip` nodes left out), then DS nodes (`per_ds` rows each).
struct NodeRows {
  const ConstraintGroup& group;
  int ss_nodes, ds_nodes;
  int skip() const { return group.constant_rows < 0 && group.per_ss_node > 0 ? -group.constant_rows / (2 * group.per_ss_node) : 0; }
  int ss_row(int node, int sub) const { return group.first_row + (node - skip()) * group.per_ss_node + sub; }
  int ds_row(int node, int sub) const {
    return group.first_row + (ss_nodes - 2 * skip()) * group.per_ss_node + node * group.per_ds_node + sub;
  }
  bool has_ss_node(int node) const { return node >= skip() && node < ss_nodes - skip(); }
};

// One phase of one group: for each interval [x_{k+1}, x_k] of the search rule, the largest dense
// value of row `sub` at the dense nodes inside it, when above `threshold`, is added to the rows of
// both its ends.
template <class SearchRow, class DenseRow, class Exempt>
void phase_margins(const ChebyshevRule& search_rule, const ChebyshevRule& dense_rule, int rows_per_node,
                   const Eigen::VectorXd& dense_values, double threshold,
                   double pad, SearchRow&& search_row, DenseRow&& dense_row, Exempt&& exempt, std::vector<double>& margins) {
  const Eigen::VectorXd& xs = search_rule.x();  // decreasing: node 0 is x = +1
  const Eigen::VectorXd& xd = dense_rule.x();
  const int n = static_cast<int>(xs.size());
  for (int sub = 0; sub < rows_per_node; ++sub) {
    int j = 0;
    for (int k = 0; k + 1 < xs.size(); ++k) {
      double worst = -1e300;
      for (; j < xd.size() && xd[j] >= xs[k + 1]; ++j) {
        const int r = dense_row(j, sub);
        if (r >= 0) worst = std::max(worst, dense_values[r]);
      }
      if (j > 0 && xd[j - 1] == xs[k + 1]) --j;  // a shared end node belongs to both intervals
      if (worst <= threshold) continue;
      // both ends of the interval: the peak may move to either side once the one end is held down;
      // an end that has no row or is exempt hands its share to the nearest row inward
      int previous = -1;
      for (int end : {k, k + 1}) {
        const int inward = end < n / 2 ? 1 : -1;
        auto usable = [&](int e) { return search_row(e, sub) >= 0 && !exempt(e); };
        while (end >= 0 && end < n && !usable(end)) end += inward;
        if (end < 0 || end >= n) continue;
        const int r = search_row(end, sub);
        if (r != previous) margins[r] += worst + pad;
        previous = r;
      }
    }
  }
}

}  // namespace

void add_verification_margins(const GaitEvaluator& search, const GaitEvaluator& dense, const Eigen::VectorXd& dense_values, double tolerance,
                              std::vector<double>& row_margins) {
  const std::vector<ConstraintGroup>& groups = search.layout().groups;
  const int nss = search.ss_rule().nodes(), nds = search.ds_rule().nodes();
  const int dss = dense.ss_rule().nodes(), dds = dense.ds_rule().nodes();
  add_equality_offsets(search, dense, dense_values, row_margins);
  for (size_t gi = 0; gi < groups.size(); ++gi) {
    const ConstraintGroup& g = groups[gi];
    const ConstraintGroup& d = dense.layout().groups[gi];
    if (g.kind == ConstraintKind::kEquality) continue;
    // a defining group must hold exactly for the step to count as defined (docs/method.md §9)
    const double threshold = g.required_for_evaluation ? 0.0 : tolerance, pad = 2 * tolerance;
    if (g.per_ss_node == 0 && g.per_ds_node == 0) {
      for (int r = 0; r < g.rows; ++r)
        if (dense_values[d.first_row + r] > threshold) row_margins[g.first_row + r] += dense_values[d.first_row + r] + pad;
      continue;
    }
    const NodeRows sr{g, nss, nds}, dr{d, dss, dds};
    const bool clearance = static_cast<int>(gi) == GaitEvaluator::kSwingClearance;
    if (g.per_ss_node > 0) {
      phase_margins(
          search.ss_rule(), dense.ss_rule(), g.per_ss_node, dense_values, threshold, pad,
          [&](int k, int sub) { return sr.has_ss_node(k) ? sr.ss_row(k, sub) : -1; },
          [&](int j, int sub) { return dr.has_ss_node(j) ? dr.ss_row(j, sub) : -1; },
          [&](int k) { return clearance && next_to_phase_end(search.ss_rule(), k); },
          row_margins);
    }
    if (g.per_ds_node > 0)
      phase_margins(
          search.ds_rule(), dense.ds_rule(), g.per_ds_node, dense_values, threshold, pad,
          [&](int k, int sub) { return sr.ds_row(k, sub); }, [&](int j, int sub) { return dr.ds_row(j, sub); },
          [](int) { return false; }, row_margins);
  }
}

std::vector<NlpProblem::LinearRow> linearized_dense_rows(const GaitEvaluator& dense_evaluator, const Evaluation& dense,
                                                         double band, double pad) {
  std::vector<NlpProblem::LinearRow> rows;
  const std::vector<ConstraintGroup>& groups = dense_evaluator.layout().groups;
  for (size_t gi = 0; gi < groups.size(); ++gi) {
    const ConstraintGroup& g = groups[gi];
    if (g.kind == ConstraintKind::kEquality) continue;
    const bool clearance = static_cast<int>(gi) == GaitEvaluator::kSwingClearance;
    for (int row = g.first_row; row < g.first_row + g.rows; ++row) {
      if (clearance && next_to_phase_end(dense_evaluator.ss_rule(), row - g.first_row + 1)) continue;
      if (!(dense.g[row] > -band)) continue;
      // a row that p cannot move (zero by construction, its gradient rounding) would only make
      // the linear rows inconsistent
      const double slope = dense.jacobian.row(row).cwiseProduct(parameter_scales().transpose()).norm();
      if (slope < kImmovableSlope) continue;
      rows.push_back({dense.jacobian.row(row), dense.g[row] + pad});
    }
  }
  return rows;
}

NlpProblem::DenseCorrection dense_correction(const GaitEvaluator& search, const Evaluation& search_at_p,
                                             const GaitEvaluator& dense, const Evaluation& dense_at_p, bool gradients) {
  using Row = Eigen::Matrix<double, 1, kParameterCount>;
  NlpProblem::DenseCorrection c;
  if (gradients) c.criterion_gradient = dense_at_p.criterion_gradient - search_at_p.criterion_gradient;
  for (size_t gi = 0; gi < search.layout().groups.size(); ++gi) {
    const ConstraintGroup& g = search.layout().groups[gi];
    if (g.kind != ConstraintKind::kEquality) continue;
    const int dense_first = dense.layout().groups[gi].first_row;
    for (int k = 0; k < g.rows; ++k) {
      const int r = g.first_row + k, d = dense_first + k;
      c.rows.push_back(r);
      c.values.push_back(dense_at_p.g[d] - search_at_p.g[r]);
      c.gradients.push_back(gradients ? Row(dense_at_p.jacobian.row(d) - search_at_p.jacobian.row(r)) : Row::Zero());
    }
  }
  return c;
}

void add_equality_offsets(const GaitEvaluator& search, const GaitEvaluator& dense, const Eigen::VectorXd& dense_values,
                          std::vector<double>& offsets) {
  for (size_t gi = 0; gi < search.layout().groups.size(); ++gi) {
    const ConstraintGroup& g = search.layout().groups[gi];
    if (g.kind == ConstraintKind::kEquality && g.rows == 1)
      offsets[g.first_row] += dense_values[dense.layout().groups[gi].first_row];
  }
}

}  // namespace gaitsynth
