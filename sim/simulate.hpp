// Closed-loop simulation of a gait in MuJoCo (docs/simulation.md): the plant is the MJCF of the
// robot (sim/mjcf.hpp) with the variations asked for; the controller tracks the gait's virtual
// constraints (engine/virtual_constraints.hpp) with feed-forward motor torques plus joint PD.
//
// - Single support: references and feed-forward keyed on the *measured* α (the stance tibia's
//   angle), so the unactuated α follows its own dynamics and the joints follow the gait's
//   geometry (the hybrid zero dynamics of HZD controllers).
// - Double support: fully actuated, so α is clocked: at touch-down a cubic α_ref(t) is planned from
//   the measured α, α̇ to the gait's α and α̇ at lift-off in the planned duration, and the joints track
//   the gait's configuration at α_ref(t) (the rear leg by the closure with the measured feet). This
//   is the speed regulation: the next single support starts at the planned α̇ whatever the error
//   was (a one-step Poincaré correction), measured in `poincare`.
// - Legs swap when the swing foot touches the ground (MuJoCo's contact list, after half the single
//   support), never on the clock; lift-off ends double support after its planned duration.
// - Motor torque saturates at the template Γmax(|ω|) (torque–velocity polyline).
#pragma once

#include <array>
#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "engine/io/documents.hpp"
#include "engine/virtual_constraints.hpp"
#include "sim/mjcf.hpp"
#include "sim/simulation_settings.hpp"

namespace gaitsynth::sim {

// The α̇ of the gait's single-support zero dynamics that carries the angular momentum of the state
// (θ, θ̇; leg 1 standing) about the stance foot. Joint torques do not change that momentum
// σ = 1ᵀ M(θ) θ̇ (docs/method.md §5); on the gait's surface θ̇ = θ* α̇, θ* the chain rates per unit α̇
// that give every joint its reference slope dy/dα, so σ = f(α) α̇ with f = 1ᵀ M θ*. A state whose
// joint rates are off the references has the measured α̇ ≠ σ / f, and once the joints are back on
// the references the single support runs at σ / f: this, not the measured α̇, is the variable of
// the step-to-step (Poincaré) map.
double zero_dynamics_alpha_dot(const ModelConstants& m, const VirtualConstraints& vc, const Vec5d& th,
                               const Vec5d& thd);

// The duration of a double support that starts at the touch-down state (α0, α̇0) and ends at the
// plan's lift-off state along a cubic α(t), chosen so that the cubic's α̈ at both ends is closest
// (least squares) to the plan's. The moment balance about the front foot (26) ties α̈ to the
// share of the weight the rear foot carries: in the planned duration, a touch-down a few mrad
// early and a few per cent slow asks for another α̈ profile (first higher, then lower) and so
// moves hundreds of newtons between the feet until the rear foot unloads before its lift-off
// (docs/simulation.md §5). On the plan it is the plan's duration.
double double_support_duration(const VirtualConstraints& vc, double alpha0, double alpha_dot0);

struct SimulationSample {
  double t = 0;
  Support support = Support::kLegA;
  Eigen::Vector2d hip, knee_a, knee_b, foot_a, foot_b, torso_top, com;
  std::array<double, 5> angles{};        // link order of docs/api.md §2
  std::array<double, 4> joint_angles{};  // joint order of the documents: a_hip, a_knee, b_hip, b_knee
  std::array<double, 4> reference_joint_angles{};
  std::array<double, 4> joint_rates{};
  std::array<double, 5> q{};  // paper coordinates, leg 1 = SS stance / DS front leg
  std::array<double, 4> motor_torques{};
  Eigen::Vector2d reaction_a = Eigen::Vector2d::Zero(), reaction_b = Eigen::Vector2d::Zero();
  double alpha = 0, alpha_dot = 0;
  int half_step = 0;
};

struct SimulationReport {
  bool walked = false;  // completed the half steps asked without falling
  bool fell = false;
  std::string fall_reason;  // "hip_too_low", "torso_lean", "knee_touched_ground", "torso_touched_ground",
                            // "foot_slip", "stalled", "numerical"
  std::string fall_detail;  // one line for people
  double fall_time = 0;
  int half_steps_requested = 0, half_steps_completed = 0;
  double simulated_time = 0;
  double average_speed = 0, planned_speed = 0;
  double step_length = 0, planned_step_length = 0;
  std::vector<double> poincare;  // α̇ at each single-support start, rad/s
  // At each single-support start, the α̇ the single support will follow: that of the gait's zero
  // dynamics carrying the measured angular momentum about the stance foot (see
  // zero_dynamics_alpha_dot). Equal to `poincare` only when the joint rates are on the gait.
  std::vector<double> poincare_zero_dynamics;
  double planned_alpha_dot = 0;
  bool poincare_settled = false;
  double tracking_rms = 0, tracking_peak = 0;  // rad, joints
  double peak_torque = 0;                       // N m
  double saturated_share = 0;                   // of control steps with a joint at the template
  double friction_ratio = 0;                    // largest |Rx|/Ry of a supporting foot
  double min_normal_force = 0;                  // smallest Ry of a supporting foot, N
  double criterion = 0, planned_criterion = 0;  // (1/distance) ∫ ΓᵀΓ dt
  bool cancelled = false;                       // the progress callback stopped it
  long steps = 0;                               // physics steps taken
  std::vector<SimulationSample> samples;
};

// Called every simulated 0.1 s with the time reached; return false to stop (cancelled).
using SimulationProgress = std::function<bool(double t, int half_steps_completed)>;

SimulationReport simulate(const io::StoredGait& gait, const SimulationSettings& settings,
                          const SimulationProgress& progress = {});

}  // namespace gaitsynth::sim
