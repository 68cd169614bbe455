// The constant description of a five-link planar biped with point feet, and the limits a gait
// must respect. Nothing here changes during an evaluation (Pinocchio's Model / Data split):
// scratch data lives in the evaluators built from these.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace gaitsynth {

// One rigid link. `com` is measured from the link's proximal joint (hip for torso and femur,
// knee for tibia) along the link; `inertia` is about the centre of mass.
struct LinkParameters {
  double length = 0;   // m
  double mass = 0;     // kg
  double com = 0;      // m
  double inertia = 0;  // kg m^2
};

struct JointFriction {
  double hip = 0;   // Coulomb: N m; viscous: N m s/rad
  double knee = 0;
};

struct Robot {
  std::string name;
  double gravity = 0;  // m/s^2
  LinkParameters torso, femur, tibia;
  double rotor_inertia = 0;  // kg m^2, reflected to the joint
  JointFriction coulomb;     // Γs of eq. (2)
  JointFriction viscous;     // Fv of eq. (2)

  double total_mass() const { return torso.mass + 2 * femur.mass + 2 * tibia.mass; }
  double leg_length() const { return femur.length + tibia.length; }
};

// RABBIT as the defaults table of docs/method.md §3 gives it.
Robot rabbit();

// Joint stops in the paper's convention (§3.4): δ1, δ4 knees, δ2 and δ2−δ3 hips, in radians.
struct JointStops {
  double hip_min = 0, hip_max = 0;
  double knee_min = 0, knee_max = 0;
};

// Everything a gait must respect besides the dynamics (docs/method.md §3).
struct Limits {
  // Motor template Γmax(|ω|) as a polyline [[ω, Γmax], ...] with ω increasing from 0 (rad/s, N m).
  std::vector<std::array<double, 2>> torque_template;
  double max_joint_rate = 0;        // rad/s
  double friction_coefficient = 0;  // μ
  double min_normal_force = 0;      // N, on every supporting foot
  double swing_clearance = 0;       // y_max, m
  JointStops joint_stops;
  // Every leg keeps its hip-to-foot distance below (1 - leg_reach_margin)·(femur + tibia), so the
  // leg never becomes straight, where the closed-chain Jacobians of DS are singular (16).
  double leg_reach_margin = 0;
  // Monotonicity margins: α̇ must stay below -min_alpha_rate (rad/s) in both phases, (17)-(18).
  double min_alpha_rate = 0;

  // Γmax at joint rate |ω| (linear interpolation; beyond the last point the last value).
  double max_torque(double abs_rate) const;
};

Limits default_limits();

// Γmax of a template polyline [[ω, Γmax], ...] at joint rate |ω| = abs_rate (whose value is
// rate_value): linear inside each segment, the end values outside. Templated on the scalar so that
// the dual evaluation differentiates it inside a segment.
template <class S>
S template_torque(const std::vector<std::array<double, 2>>& t, const S& abs_rate, double rate_value) {
  if (t.empty()) return S(0.0);
  if (rate_value <= t.front()[0]) return S(t.front()[1]);
  for (size_t i = 1; i < t.size(); ++i) {
    if (rate_value <= t[i][0]) {
      const double slope = (t[i][1] - t[i - 1][1]) / (t[i][0] - t[i - 1][0]);
      return S(t[i - 1][1] + slope * (abs_rate - t[i - 1][0]));
    }
  }
  return S(t.back()[1]);
}

}  // namespace gaitsynth
