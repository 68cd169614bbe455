#include "engine/robot.hpp"

#include <numbers>

namespace gaitsynth {

namespace {
constexpr double deg = std::numbers::pi / 180.0;
}

Robot rabbit() {
  Robot r;
  r.name = "rabbit";
  r.gravity = 9.81;
  r.torso = {0.625, 12.0, 0.24, 1.33};
  r.femur = {0.4, 6.8, 0.11, 0.47};
  r.tibia = {0.4, 3.2, 0.24, 0.20};
  r.rotor_inertia = 0.83;
  r.coulomb = {3.0, 3.0};
  r.viscous = {2.0, 2.0};
  return r;
}

Limits default_limits() {
  Limits l;
  l.torque_template = {{0.0, 140.0}, {12.0, 140.0}};
  l.max_joint_rate = 12.0;
  l.friction_coefficient = 0.7;
  l.min_normal_force = 20.0;
  l.swing_clearance = 0.05;
  l.joint_stops = {-260 * deg, -110 * deg, -230 * deg, -127 * deg};
  l.leg_reach_margin = 0.002;
  l.min_alpha_rate = 0.02;
  return l;
}

double Limits::max_torque(double abs_rate) const { return template_torque(torque_template, abs_rate, abs_rate); }

}  // namespace gaitsynth
