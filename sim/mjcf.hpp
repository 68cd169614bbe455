// The robot document as a planar MuJoCo model (MJCF), and the map between MuJoCo's coordinates and
// the engine's pinned chain. See docs/simulation.md for the model and the coordinate map.
//
// The MJCF (MuJoCo 2.2.2): world x forward, z up (the y), every hinge about −y so that a
// positive angle is counterclockwise in the (x, y) plane of docs/method.md §2. The torso is the root body with
// slide x, slide z and a pitch hinge at the hip; each femur hangs from the hip by its hip hinge, each
// tibia from its knee by its knee hinge. qpos is therefore
//   [x_hip, y_hip, φ_torso − π/2, a_hip, a_knee, b_hip, b_knee]
// with the joint angles (hip = φ_femur − φ_torso + π, knee = φ_tibia − φ_femur) exactly.
// Rotor inertia is `armature` (½ I_r ω², the engine's rotor energy), Coulomb friction
// `frictionloss`, viscous friction `damping`, the joint stops limited ranges, point feet small
// spheres (the ground plane is lowered by their radius so that the foot point touches y = 0).
#pragma once

#include <array>
#include <memory>
#include <string>

#include <Eigen/Dense>

#include "engine/model.hpp"
#include "engine/robot.hpp"

struct mjModel_;
struct mjData_;

namespace gaitsynth::sim {

// qpos / qvel slots of the MJCF model.
enum Coordinate { kRootX = 0, kRootY, kRootPitch, kHipA, kKneeA, kHipB, kKneeB, kCoordinates };
// Actuator order: a_hip, a_knee, b_hip, b_knee (the joint order, engine/trajectory.hpp).

using Vec7 = Eigen::Matrix<double, 7, 1>;
using Vec5d = Eigen::Matrix<double, 5, 1>;

// Differences between the simulated robot (the plant) and the robot the gait was planned for.
struct PlantVariation {
  // Mass of each link times this, inertia too (same shape, uniform density), link order of docs/api.md §2:
  // torso, a_femur, b_femur, a_tibia, b_tibia.
  std::array<double, 5> mass_scale{1, 1, 1, 1, 1};
  double torso_mass_add = 0;         // kg, a point mass at the torso's centre of mass
  double friction_coefficient = -1;  // ground μ; < 0: the limits' friction_coefficient
  double slope = 0;                  // rad, ground slope, positive uphill (gravity tilted)
};

struct MjcfOptions {
  double timestep = 0.001;     // s
  double foot_radius = 0.002;  // m: a point foot that barely rolls
  // Contact time constant: the stiffest ground the 1 ms step resolves with a margin (MuJoCo needs
  // at least 2 timesteps; 2.5 ms at 1 ms already lets the stance foot slip), so that the stance
  // foot sinks least (docs/simulation.md §1); and the solver settings MuJoCo advises against creep.
  double contact_timeconst = 0.003;
  double impratio = 10;
};

// The MJCF text. Throws std::invalid_argument naming the field for values MuJoCo cannot take.
std::string robot_mjcf(const Robot& robot, const Limits& limits, const MjcfOptions& options = {},
                       const PlantVariation& variation = {});

// MuJoCo objects with their destructors.
struct ModelDeleter { void operator()(mjModel_* m) const; };
struct DataDeleter { void operator()(mjData_* d) const; };
using ModelPtr = std::unique_ptr<mjModel_, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData_, DataDeleter>;

// Compile MJCF text with MuJoCo's own mj_loadXML (through an in-memory file system). Throws
// std::runtime_error with MuJoCo's message when it does not compile.
ModelPtr load_mjcf(const std::string& xml);
DataPtr make_data(const mjModel_* model);

// Pinned-chain state (engine/model.hpp: θ, θ̇, leg 1 standing with its foot at `foot1`) to MuJoCo's
// qpos/qvel; leg 1 is leg a when `leg1_is_a`.
void planar_from_chain(const ModelConstants& m, const Vec5d& th, const Vec5d& thd, bool leg1_is_a,
                       const Eigen::Vector2d& foot1, Vec7& qpos, Vec7& qvel);
// The inverse for the angles and rates (the chain does not keep the base position); θ1 in (−π, π].
void chain_from_planar(const Vec7& qpos, const Vec7& qvel, bool leg1_is_a, Vec5d& th, Vec5d& thd);
// ∂qvel/∂θ̇ at θ (7×5) and the velocity-product term J̇ θ̇ (7): the pinned-foot reduction.
Eigen::Matrix<double, 7, 5> planar_jacobian(const ModelConstants& m, const Vec5d& th, bool leg1_is_a);
Vec7 planar_jacobian_dot_times_rate(const ModelConstants& m, const Vec5d& th, const Vec5d& thd);

}  // namespace gaitsynth::sim
