// The paper's gait family (§3): a half step = single support (SS) on leg 1 then double support (DS),
// fixed by 18 parameters (§3.3), and its evaluation: durations, criterion (24) and the constraint
// vector g(p) ≤ 0 of (16)–(22), with exact gradients by automatic differentiation.
//
// How the paper's gaps (SPEC §1) are resolved:
// - p[11] is α̇_fss (the paper prints α_fss). SS integration also yields α̇ at the end of SS, so the
//   two are tied by the equality constraint `ss_end_velocity` (= 0 at every solution). DS starts from
//   the parameter, which keeps DS computable when SS is not (the constraint levels below).
// - α_iss and α_fss are not parameters: SS starts in the DS end configuration and ends in the DS
//   start configuration relabelled (the legs swap roles at touch-down), which makes the gait cyclic
//   and continuous in configuration by construction; velocities are continuous by construction at
//   DS → SS (α̇_fds = α̇_iss, δ*_fds = δ*_iss) and at SS → DS through the equality above.
// - Swing-foot clearance: y(α) ≥ y_max (1 − x²/d²), x measured from the stance foot.
// - θ (the trunk parameters) is the torso's absolute angle, SPEC `angles.torso` (π/2 upright).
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
#include "engine/robot.hpp"

namespace gaitsynth {

constexpr int kParameterCount = 18;

// A constraint row counts as satisfied when value ≤ this (|value| for equalities), in the rows'
// scaled units: 1.4 mN m of torque, 3 mN of force, 10 µrad, 10 µm/m.
inline constexpr double kConstraintTolerance = 1e-5;
using Parameters = Eigen::Matrix<double, kParameterCount, 1>;

enum ParameterIndex {
  kDoubleSupportDuration = 0,  // T_ds, s
  kAlphaIds, kDelta1Ids, kTorsoIds,  // DS start configuration, rad
  kAlphaFds, kDelta1Fds, kTorsoFds,  // DS end configuration, rad
  kStepLength,                       // d, m
  kAlphaDotIss, kDelta1SlopeIss, kDelta2SlopeIss,  // SS start velocity: rad/s, dδ/dα
  kAlphaDotFss, kDelta1SlopeFss, kDelta2SlopeFss,  // SS end velocity
  kDelta1Int, kTorsoInt, kSwingFootXInt, kSwingFootYInt,  // SS intermediate configuration
};

// Names used in the JSON documents, in the order of §3.3.
extern const std::array<const char*, kParameterCount> kParameterNames;

struct EvaluationSettings {
  double speed = 0.3;             // v of (22), m/s
  int ss_intervals = 32;          // Chebyshev intervals over SS (nodes = intervals + 1)
  int ds_intervals = 12;          // over DS
  // Coulomb friction sign(ω) replaced by ω/√(ω²+ε²) when ε > 0 (the paper's suggested smoothing,
  // §6); ε = 0 is the exact law of the SPEC.
  double friction_smoothing = 0;  // rad/s
  bool coulomb_friction = true;   // false drops Γs entirely (Fig. 8's second curve)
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
  Eigen::VectorXd g;     // constraint rows (inequalities ≤ 0, equalities = 0), per the layout
  // Filled by evaluate_with_gradient only.
  Eigen::Matrix<double, 1, kParameterCount> criterion_gradient;
  Eigen::Matrix<double, Eigen::Dynamic, kParameterCount, Eigen::RowMajor> jacobian;
  // Per-node scratch of the evaluator that made this object (opaque; shared by copies).
  std::shared_ptr<struct EvaluationScratch> scratch;
};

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

  // Largest row of each group (the paper's "max over the interval"), for reports.
  double group_value(const ConstraintGroup& group, const Eigen::VectorXd& g) const;

  const ChebyshevRule& ss_rule() const { return ss_rule_; }
  const ChebyshevRule& ds_rule() const { return ds_rule_; }

  // Row indices of the groups, in layout order (see gait.cpp for the list).
  enum Group {
    kReachConfigurations, kAlphaOrder, kDsDuration, kReachDoubleSupport,
    kStopsSsDelta1, kStopsSsDelta2, kStopsSsSwingHip, kStopsSsDelta4,
    kStopsDsDelta1, kStopsDsDelta2, kStopsDsSwingHip, kStopsDsDelta4,
    kMonotonicDs, kFPositiveSs, kMonotonicSs,
    kTorqueLeg1Knee, kTorqueLeg1Hip, kTorqueLeg2Hip, kTorqueLeg2Knee,
    kRateLeg1Knee, kRateLeg1Hip, kRateLeg2Hip, kRateLeg2Knee,
    kNormalForceSs, kNormalForceDs, kFrictionConeSs, kFrictionConeDs, kSwingClearance,
    kSpeed, kSsEndVelocity, kGroupCount
  };
  int first_row(Group g) const { return layout_.groups[g].first_row; }

  template <class S> struct Work;  // the templated evaluation (gait.cpp)

 private:
  Robot robot_;
  Limits limits_;
  EvaluationSettings settings_;
  ModelConstants model_;
  ChebyshevRule ss_rule_, ds_rule_;
  ConstraintLayout layout_;
};

}  // namespace gaitsynth
