// The paper's gait family (§3): a half step = single support (SS) on leg 1 then double support (DS),
// fixed by 18 parameters (§3.3), and its evaluation: durations, criterion (24) and the constraint
// vector g(p) ≤ 0 of (16)–(22), with exact gradients by automatic differentiation.
//
// How the paper's gaps (docs/method.md §11) are resolved:
// - p[11] is α̇_fss (the paper prints α_fss). SS integration also yields α̇ at the end of SS, so the
//   two are tied by the equality constraint `ss_end_velocity` (= 0 at every solution). DS starts from
//   the parameter, which keeps DS computable when SS is not (the constraint levels below).
// - α_iss and α_fss are not parameters: SS starts in the DS end configuration and ends in the DS
//   start configuration relabelled (the legs swap roles at touch-down), which makes the gait cyclic
//   and continuous in configuration by construction; velocities are continuous by construction at
//   DS → SS (α̇_fds = α̇_iss, δ*_fds = δ*_iss) and at SS → DS through the equality above.
// - Swing-foot clearance: y(α) ≥ y_max (1 − x²/d²), x measured from the stance foot.
// - θ (the trunk parameters) is the torso's absolute angle, `angles.torso` (docs/method.md §2) (π/2 upright).
// - Levels: 0 configurations exist (reach of the three configurations, α decreasing over each
//   phase, T_ds ≥ 1 ms); 1 reach along DS; 2 joint stops everywhere; 3 α̇ < 0 along DS (17); 4 f > 0 (19) and
//   α̇ < 0 along SS (18); 5 the rest: motor template and joint rates (20), normal forces and
//   friction cones (21), swing clearance, speed (22) and the SS end velocity equality.
// Semi-infinite constraints are one row per quadrature node (Chebyshev–Lobatto), smooth in p.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "engine/chebyshev.hpp"
#include "engine/model.hpp"
#include "engine/parameters.hpp"
#include "engine/robot.hpp"
#include "engine/tolerances.hpp"

namespace gaitsynth {

// How the load moves between the feet at touch-down and lift-off (docs/method.md §14): the paper's
// gait (the normal forces and torques jump), or smooth (the landing foot's normal force rises from
// zero, the lifting foot's falls to zero, motor torques continuous).
enum class Transitions { kPaper, kSmooth };

struct EvaluationSettings {
  double speed = 0.3;             // v of (22), m/s
  int ss_intervals = 32;          // Chebyshev intervals over SS (nodes = intervals + 1)
  int ds_intervals = 12;          // over DS
  // Coulomb friction sign(ω) replaced by ω/√(ω²+ε²) when ε > 0 (the paper's suggested smoothing,
  // §6); ε = 0 is the exact law (docs/method.md §2).
  double friction_smoothing = 0;  // rad/s
  bool coulomb_friction = true;   // false drops Γs entirely (Fig. 8's second curve)
  Transitions transitions = Transitions::kPaper;
};

enum class ConstraintKind { kInequality, kEquality };

// A named block of consecutive rows of g.
struct ConstraintGroup {
  std::string name;
  int level = 5;
  // Violated, the half step cannot be computed (reach, α order, monotonicity, f > 0): the values
  // of the other rows are then only finite stand-ins. Joint stops are level 2 by importance but
  // do not make the step incomputable.
  bool required_for_evaluation = false;
  ConstraintKind kind = ConstraintKind::kInequality;
  int first_row = 0;
  int rows = 0;
  double computable_slack = 0;  // see GAITSYNTH_CONSTRAINT_GROUPS
  // rows = constant_rows + per_ss_node·(SS nodes) + per_ds_node·(DS nodes), node-major, SS first
  int constant_rows = 0, per_ss_node = 0, per_ds_node = 0;
};

struct ConstraintLayout {
  std::vector<ConstraintGroup> groups;
  int rows = 0;
  int max_defining_level = 4;  // levels 0..4 must hold for the step to exist
};

// One evaluation. Buffers are sized once (make_evaluation) and reused: evaluating allocates nothing.
struct Evaluation {
  double criterion = 0;  // C_Γ of (24), N² m s
  double ss_duration = 0, ds_duration = 0;
  bool defined = false;  // every required_for_evaluation row ≤ 0: the half step can be computed
  // Every required row within its group's computable slack: the values and gradients are the
  // true, smooth functions (no safeguard reached), though a level 0–4 limit may be exceeded.
  bool computable = false;
  Eigen::VectorXd g;     // constraint rows (inequalities ≤ 0, equalities = 0), per the layout
  // Filled by evaluate_with_gradient only.
  Eigen::Matrix<double, 1, kParameterCount> criterion_gradient;
  Eigen::Matrix<double, Eigen::Dynamic, kParameterCount, Eigen::RowMajor> jacobian;
  // Filled by evaluate_with_gauss_newton only. C_Γ (24) is a sum of squares Σ r², r = √c·τ_m with c
  // the node's quadrature weight times dt/dx over the step length: `residuals` are the r (node by
  // node, SS then DS, four joints each) and `gauss_newton` is 2 JᵀJ, J = ∂r/∂p — the curvature of
  // the criterion without the second derivatives of the torques (docs/method.md §12).
  Eigen::VectorXd residuals;
  ParameterMatrix gauss_newton;
  // Per-node scratch of the evaluator that made this object (opaque; shared by copies).
  std::shared_ptr<struct EvaluationScratch> scratch;
};

// Every constraint group once, in the order of its rows in g: enumerator, document name, level (the
// importance order of docs/method.md §9), whether it must hold for the half step to
// be computable, kind, its rows = constant + per_ss·(SS nodes) + per_ds·(DS nodes), and for the
// groups that must hold, how far (scaled) a row may exceed 0 with the step still computed by its own
// equations, no safeguard reached (the limits carry margins of their own: f ≥ 5 % of M L², α̇ ≤
// −min_alpha_rate, reach below (1 − margin) L…). The Group enum and the layout are both generated
// from this list, so their orders cannot disagree.
// Joint stops are level 2 by importance but do not make the step incomputable.
#define GAITSYNTH_CONSTRAINT_GROUPS(X)                                                         \
  X(kReachConfigurations, "reach.configurations", 0, true, kInequality, 3, 0, 0, 1e-3)               \
  X(kAlphaOrder, "alpha_order", 0, true, kInequality, 2, 0, 0, 5e-3)                                 \
  X(kDsDuration, "double_support_duration", 0, true, kInequality, 1, 0, 0, 5e-3)                     \
  X(kReachDoubleSupport, "reach.double_support", 1, true, kInequality, 0, 0, 1, 1e-3)                \
  X(kStopsSsDelta1, "joint_stop.single_support.delta1", 2, false, kInequality, 0, 2, 0, 0)        \
  X(kStopsSsDelta2, "joint_stop.single_support.delta2", 2, false, kInequality, 0, 2, 0, 0)        \
  X(kStopsSsSwingHip, "joint_stop.single_support.delta2_minus_delta3", 2, false, kInequality, 0, 2, 0, 0) \
  X(kStopsSsDelta4, "joint_stop.single_support.delta4", 2, false, kInequality, 0, 2, 0, 0)        \
  X(kStopsDsDelta1, "joint_stop.double_support.delta1", 2, false, kInequality, 0, 0, 2, 0)        \
  X(kStopsDsDelta2, "joint_stop.double_support.delta2", 2, false, kInequality, 0, 0, 2, 0)        \
  X(kStopsDsSwingHip, "joint_stop.double_support.delta2_minus_delta3", 2, false, kInequality, 0, 0, 2, 0) \
  X(kStopsDsDelta4, "joint_stop.double_support.delta4", 2, false, kInequality, 0, 0, 2, 0)        \
  X(kMonotonicDs, "monotonic.double_support", 3, true, kInequality, 0, 0, 1, 1e-2)                   \
  X(kFPositiveSs, "f_positive.single_support", 4, true, kInequality, 0, 1, 0, 3e-2)                  \
  X(kMonotonicSs, "monotonic.single_support", 4, true, kInequality, 0, 1, 0, 5e-7)                   \
  X(kTorqueLeg1Knee, "torque_template.leg1_knee", 5, false, kInequality, 0, 2, 2, 0)              \
  X(kTorqueLeg1Hip, "torque_template.leg1_hip", 5, false, kInequality, 0, 2, 2, 0)                \
  X(kTorqueLeg2Hip, "torque_template.leg2_hip", 5, false, kInequality, 0, 2, 2, 0)                \
  X(kTorqueLeg2Knee, "torque_template.leg2_knee", 5, false, kInequality, 0, 2, 2, 0)              \
  X(kRateLeg1Knee, "joint_rate.leg1_knee", 5, false, kInequality, 0, 2, 2, 0)                     \
  X(kRateLeg1Hip, "joint_rate.leg1_hip", 5, false, kInequality, 0, 2, 2, 0)                       \
  X(kRateLeg2Hip, "joint_rate.leg2_hip", 5, false, kInequality, 0, 2, 2, 0)                       \
  X(kRateLeg2Knee, "joint_rate.leg2_knee", 5, false, kInequality, 0, 2, 2, 0)                     \
  X(kNormalForceSs, "normal_force.single_support", 5, false, kInequality, 0, 1, 0, 0)             \
  X(kNormalForceDs, "normal_force.double_support", 5, false, kInequality, 0, 0, 2, 0)             \
  X(kFrictionConeSs, "friction_cone.single_support", 5, false, kInequality, 0, 2, 0, 0)           \
  X(kFrictionConeDs, "friction_cone.double_support", 5, false, kInequality, 0, 0, 4, 0)           \
  X(kSwingClearance, "swing_clearance", 5, false, kInequality, -2, 1, 0, 0)                       \
  X(kSpeed, "speed", 5, false, kEquality, 1, 0, 0, 0)                                             \
  X(kSsEndVelocity, "ss_end_velocity", 5, false, kEquality, 1, 0, 0, 0)

class GaitEvaluator {
 public:
  GaitEvaluator(const Robot& robot, const Limits& limits, const EvaluationSettings& settings);
  GaitEvaluator(const GaitEvaluator&) = delete;
  GaitEvaluator& operator=(const GaitEvaluator&) = delete;

  const ConstraintLayout& layout() const { return layout_; }
  const Robot& robot() const { return robot_; }
  const Limits& limits() const { return limits_; }
  const EvaluationSettings& settings() const { return settings_; }
  const ModelConstants& model() const { return model_; }

  Evaluation make_evaluation() const;
  void evaluate(const Parameters& p, Evaluation& out) const;
  void evaluate_with_gradient(const Parameters& p, Evaluation& out) const;
  // evaluate_with_gradient, and the Gauss–Newton curvature of the criterion (Evaluation::gauss_newton).
  void evaluate_with_gauss_newton(const Parameters& p, Evaluation& out) const;

  // Largest row of each group (the paper's "max over the interval"), for reports.
  double group_value(const ConstraintGroup& group, const Eigen::VectorXd& g) const;
  // The feasibility rule: the half step is computable, its criterion finite and every group within
  // kConstraintTolerance.
  bool feasible(const Evaluation& e) const;

  const ChebyshevRule& ss_rule() const { return *ss_rule_; }
  const ChebyshevRule& ds_rule() const { return *ds_rule_; }

  // The constraint groups, in layout order: one enumerator per row of GAITSYNTH_CONSTRAINT_GROUPS.
  enum Group {
#define GAITSYNTH_GROUP_ENUM(id, ...) id,
    GAITSYNTH_CONSTRAINT_GROUPS(GAITSYNTH_GROUP_ENUM)
#undef GAITSYNTH_GROUP_ENUM
    kGroupCount
  };
  int first_row(Group g) const { return layout_.groups[g].first_row; }

  template <class S> struct Work;  // the templated evaluation (gait.cpp)

 private:
  void evaluate_dual(const Parameters& p, Evaluation& out, bool gauss_newton) const;

  Robot robot_;
  Limits limits_;
  EvaluationSettings settings_;
  ModelConstants model_;
  std::shared_ptr<const ChebyshevRule> ss_rule_, ds_rule_;  // shared by every evaluator of that grid
  ConstraintLayout layout_;
};

}  // namespace gaitsynth
