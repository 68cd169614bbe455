// The gait as a controller reads it: the joint references as functions of the phase variable α
// (the stance tibia's absolute angle, foot → knee, counterclockwise from +x), per phase, in the
// joint angles of docs/method.md §2. docs/virtual-constraints.md gives the schema `gaitsynth.virtual_constraints/1`
// and how to rebuild every reference from it.
//
// Leg 1 is the SS stance leg, and in DS the front leg (the legs swap roles at touch-down). The
// joint outputs are affine in the paper's δ (engine/model.hpp):
//   knee1 = −δ1 − π, hip1 = −δ2 − π, hip2 = δ3 − δ2 − π, knee2 = −δ4 − π,
// so the SS quartics (7) and the DS cubics stay polynomials of the same degree.
#pragma once

#include <array>
#include <vector>

#include "engine/gait.hpp"

namespace gaitsynth {

// Output order: leg-1 knee, leg-1 hip, leg-2 hip, leg-2 knee (the engine's joint order).
enum VirtualJoint { kVcKnee1 = 0, kVcHip1, kVcHip2, kVcKnee2 };

// y(s) = Σ c_k s^k with s = (α − α_start)/(α_end − α_start) ∈ [0, 1].
struct PhasePolynomial {
  std::vector<double> s_coefficients;
  std::vector<double> alpha_coefficients() const;  // y = Σ a_k (α − α_start)^k
  std::vector<double> bezier() const;              // Bernstein coefficients in s
  double alpha_start = 0, alpha_end = 0;
  // value, dy/dα and d²y/dα² at α (extrapolated outside the range)
  void eval(double alpha, double& y, double& dy, double& ddy) const;
};

// One row of a table along a phase: α, α̇ and the planned motor torques (sign of docs/method.md §2, engine joint order).
struct PhaseTableRow {
  double t = 0;  // time since the phase started, s
  double alpha = 0, alpha_dot = 0;
  std::array<double, 4> motor_torque{};
  std::array<double, 2> reaction1{}, reaction2{};  // ground on foot 1 and foot 2, [Rx, Ry], N
};

struct VirtualConstraints {
  double step_length = 0;
  double femur_length = 0, tibia_length = 0;  // for the DS closure
  double ss_duration = 0, ds_duration = 0;
  double speed = 0;
  // SS: the four joints of both legs as quartics in α.
  double ss_alpha_start = 0, ss_alpha_end = 0;
  std::array<PhasePolynomial, 4> ss;
  double ss_alpha_dot_start = 0, ss_alpha_dot_end = 0;
  // DS: the front leg's knee and hip as cubics in α; the rear leg closes the chain (its foot at
  // x = −step_length from the front foot, knee on the +x side of the hip–foot line).
  double ds_alpha_start = 0, ds_alpha_end = 0;
  std::array<PhasePolynomial, 2> ds;
  // α in DS is a cubic in time: α = Σ c_k τ^k, τ = t / ds_duration.
  std::vector<double> ds_alpha_of_time;
  double ds_alpha_dot_start = 0, ds_alpha_dot_end = 0;
  std::vector<PhaseTableRow> ss_table, ds_table;
};

// The references of gait p (evaluated as `evaluator` evaluates), tables sampled every `table_dt`.
VirtualConstraints virtual_constraints(const GaitEvaluator& evaluator, const Parameters& p, double table_dt = 0.002);

// The rear leg's hip and knee (joint angle of docs/method.md §2s) in DS, by the closure, given the front leg's α, knee, hip.
void ds_rear_leg(const ModelConstants& m, double step_length, double alpha, double knee1, double hip1,
                 double& hip2, double& knee2);

}  // namespace gaitsynth
