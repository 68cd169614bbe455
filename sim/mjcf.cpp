#include "sim/mjcf.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include <mujoco/mujoco.h>

namespace gaitsynth::sim {

namespace {

constexpr double kPi = std::numbers::pi;

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

void require(bool ok, const std::string& field, const std::string& what) {
  if (!ok) throw std::invalid_argument(field + ": " + what);
}

// Inertial element of a link whose centre of mass lies `com` along its direction from the body frame.
// Only the inertia about y enters a planar model; the three are equal so that MuJoCo's
// triangle-inequality check holds.
std::string inertial(double com_z, double mass, double inertia) {
  const double i = std::max(inertia, 1e-9);
  return "<inertial pos=\"0 0 " + num(com_z) + "\" mass=\"" + num(mass) + "\" diaginertia=\"" + num(i) + " " +
         num(i) + " " + num(i) + "\"/>";
}

}  // namespace

std::string robot_mjcf(const Robot& robot, const Limits& limits, const MjcfOptions& o, const PlantVariation& v) {
  for (int i = 0; i < 5; ++i)
    require(std::isfinite(v.mass_scale[i]) && v.mass_scale[i] > 0 && v.mass_scale[i] <= 100, "mass_scale",
            "must be in (0, 100]");
  require(std::isfinite(v.torso_mass_add) && v.torso_mass_add >= 0 && v.torso_mass_add <= 1000, "torso_mass_add",
          "must be in [0, 1000] kg");
  require(std::isfinite(v.slope) && std::abs(v.slope) <= 0.5, "slope", "must be in [-0.5, 0.5] rad");
  require(std::isfinite(v.friction_coefficient) && v.friction_coefficient <= 10, "friction",
          "must be at most 10");
  require(o.timestep > 0 && o.timestep <= 0.001, "timestep", "must be in (0, 0.001] s");
  double peak = 0;
  for (const auto& point : limits.torque_template) peak = std::max(peak, point[1]);
  require(peak > 0, "limits.torque_template", "needs a positive torque");
  const double mu = v.friction_coefficient >= 0 ? v.friction_coefficient : limits.friction_coefficient;
  require(mu > 0, "friction", "must be positive");

  // Joint stops: δ1, δ4 = −knee − π and δ2, δ2 − δ3 = −hip − π (engine/model.hpp), so a stop
  // [lo, hi] in δ is [−hi − π, −lo − π] in the joint angle.
  const JointStops& s = limits.joint_stops;
  const std::string hip_range = num(-s.hip_max - kPi) + " " + num(-s.hip_min - kPi);
  const std::string knee_range = num(-s.knee_max - kPi) + " " + num(-s.knee_min - kPi);
  const double g = robot.gravity;
  const double r = o.foot_radius;

  std::ostringstream x;
  x << "<mujoco model=\"" << (robot.name.empty() ? "biped" : robot.name) << "\">\n"
    << "  <compiler angle=\"radian\" inertiafromgeom=\"false\"/>\n"
    // Euler integrates damping implicitly; the Newton solver with elliptic cones and a raised
    // impratio keeps the stance foot from creeping (soft contacts otherwise slide).
    << "  <option timestep=\"" << num(o.timestep) << "\" gravity=\"" << num(-g * std::sin(v.slope)) << " 0 "
    << num(-g * std::cos(v.slope)) << "\" integrator=\"Euler\" cone=\"elliptic\" impratio=\"" << num(o.impratio)
    << "\" solver=\"Newton\" tolerance=\"1e-10\" iterations=\"50\" collision=\"predefined\"/>\n"
    // Two contacts of 3 rows, 4 joint frictions and 4 joint stops at most: small buffers, so that
    // making the data does not clear MuJoCo's default 10 MB stack at every simulation.
    << "  <size njmax=\"64\" nconmax=\"8\" nstack=\"20000\"/>\n"
    << "  <default>\n"
    << "    <geom contype=\"0\" conaffinity=\"0\" rgba=\"0.3 0.4 0.7 1\"/>\n"
    << "    <joint type=\"hinge\" axis=\"0 -1 0\"/>\n"
    << "  </default>\n"
    << "  <worldbody>\n"
    // Feet have contype 1 and the ground conaffinity 1 only: feet touch the ground, not each other
    // (the contacts themselves are the predefined pairs below).
    << "    <geom name=\"ground\" type=\"plane\" size=\"0 0 1\" pos=\"0 0 " << num(-r)
    << "\" contype=\"0\" conaffinity=\"1\" friction=\"" << num(mu) << " 0 0\" solref=\""
    << num(o.contact_timeconst) << " 1\" rgba=\"0.8 0.8 0.8 1\"/>\n"
    << "    <body name=\"torso\" pos=\"0 0 0\">\n"
    << "      <joint name=\"root_x\" type=\"slide\" axis=\"1 0 0\"/>\n"
    << "      <joint name=\"root_y\" type=\"slide\" axis=\"0 0 1\"/>\n"
    << "      <joint name=\"root_pitch\"/>\n";
  const double torso_mass = robot.torso.mass * v.mass_scale[0];
  // An added point mass at the CoM changes the mass only.
  x << "      " << inertial(robot.torso.com, torso_mass + v.torso_mass_add, robot.torso.inertia * v.mass_scale[0])
    << "\n"
    << "      <geom name=\"torso\" type=\"capsule\" fromto=\"0 0 0 0 0 " << num(robot.torso.length)
    << "\" size=\"0.02\"/>\n";
  const char* legs[2] = {"a", "b"};
  for (int leg = 0; leg < 2; ++leg) {
    const std::string l = legs[leg];
    const double femur_scale = v.mass_scale[1 + leg], tibia_scale = v.mass_scale[3 + leg];
    x << "      <body name=\"" << l << "_femur\" pos=\"0 0 0\">\n"
      << "        <joint name=\"" << l << "_hip\" limited=\"true\" range=\"" << hip_range << "\" armature=\""
      << num(robot.rotor_inertia) << "\" damping=\"" << num(robot.viscous.hip) << "\" frictionloss=\""
      << num(robot.coulomb.hip) << "\"/>\n"
      << "        " << inertial(-robot.femur.com, robot.femur.mass * femur_scale, robot.femur.inertia * femur_scale)
      << "\n"
      << "        <geom name=\"" << l << "_femur\" type=\"capsule\" fromto=\"0 0 0 0 0 " << num(-robot.femur.length)
      << "\" size=\"0.015\"/>\n"
      << "        <body name=\"" << l << "_tibia\" pos=\"0 0 " << num(-robot.femur.length) << "\">\n"
      << "          <joint name=\"" << l << "_knee\" limited=\"true\" range=\"" << knee_range << "\" armature=\""
      << num(robot.rotor_inertia) << "\" damping=\"" << num(robot.viscous.knee) << "\" frictionloss=\""
      << num(robot.coulomb.knee) << "\"/>\n"
      << "          " << inertial(-robot.tibia.com, robot.tibia.mass * tibia_scale, robot.tibia.inertia * tibia_scale)
      << "\n"
      << "          <geom name=\"" << l << "_tibia\" type=\"capsule\" fromto=\"0 0 0 0 0 "
      << num(-robot.tibia.length + r) << "\" size=\"0.012\"/>\n"
      << "          <geom name=\"" << l << "_foot\" type=\"sphere\" pos=\"0 0 " << num(-robot.tibia.length)
      << "\" size=\"" << num(r) << "\" contype=\"1\" conaffinity=\"0\" condim=\"3\" friction=\"" << num(mu)
      << " 0 0\" solref=\"" << num(o.contact_timeconst) << " 1\"/>\n"
      << "        </body>\n"
      << "      </body>\n";
  }
  x << "    </body>\n"
    << "  </worldbody>\n"
    // The only contacts are the feet on the ground: predefined pairs, so that MuJoCo runs no
    // broad phase over the links at every step (collision="predefined" above).
    << "  <contact>\n";
  for (const char* foot : {"a_foot", "b_foot"})
    x << "    <pair geom1=\"ground\" geom2=\"" << foot << "\" condim=\"3\" friction=\"" << num(mu) << " " << num(mu)
      << " 0.005 0.0001 0.0001\" solref=\"" << num(o.contact_timeconst) << " 1\"/>\n";
  x << "  </contact>\n"
    << "  <actuator>\n";
  for (const char* j : {"a_hip", "a_knee", "b_hip", "b_knee"})
    x << "    <motor name=\"" << j << "\" joint=\"" << j << "\" gear=\"1\" ctrllimited=\"true\" ctrlrange=\""
      << num(-peak) << " " << num(peak) << "\"/>\n";
  x << "  </actuator>\n"
    << "</mujoco>\n";
  return x.str();
}

void ModelDeleter::operator()(mjModel_* m) const { mj_deleteModel(m); }
void DataDeleter::operator()(mjData_* d) const { mj_deleteData(d); }

ModelPtr load_mjcf(const std::string& xml) {
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* name = "robot.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())) != 0)
    throw std::runtime_error("MuJoCo: cannot create the in-memory model file");
  const int index = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());
  char error[1000] = "";
  mjModel* m = mj_loadXML(name, vfs.get(), error, sizeof error);
  mj_deleteVFS(vfs.get());
  if (!m) throw std::runtime_error(std::string("MuJoCo cannot load the model: ") + error);
  return ModelPtr(m);
}

DataPtr make_data(const mjModel_* model) {
  mjData* d = mj_makeData(model);
  if (!d) throw std::runtime_error("MuJoCo: cannot allocate mjData");
  return DataPtr(d);
}

// Chain angles (engine/model.hpp) and the joint angles:
//   knee1 = θ1 − θ2, hip1 = θ2 − θ3, hip2 = θ4 − θ3 + π, knee2 = θ5 − θ4 (mod 2π), φ_torso = θ3.
Eigen::Matrix<double, 7, 5> planar_jacobian(const ModelConstants& m, const Vec5d& th, bool leg1_is_a) {
  Eigen::Matrix<double, 7, 5> J = Eigen::Matrix<double, 7, 5>::Zero();
  // hip = foot1 + l_t u(θ1) + l_f u(θ2)
  J(kRootX, 0) = -m.tibia * std::sin(th[0]);
  J(kRootX, 1) = -m.femur * std::sin(th[1]);
  J(kRootY, 0) = m.tibia * std::cos(th[0]);
  J(kRootY, 1) = m.femur * std::cos(th[1]);
  J(kRootPitch, 2) = 1;
  const int hip1 = leg1_is_a ? kHipA : kHipB, knee1 = leg1_is_a ? kKneeA : kKneeB;
  const int hip2 = leg1_is_a ? kHipB : kHipA, knee2 = leg1_is_a ? kKneeB : kKneeA;
  J(knee1, 0) = 1;
  J(knee1, 1) = -1;
  J(hip1, 1) = 1;
  J(hip1, 2) = -1;
  J(hip2, 3) = 1;
  J(hip2, 2) = -1;
  J(knee2, 4) = 1;
  J(knee2, 3) = -1;
  return J;
}

Vec7 planar_jacobian_dot_times_rate(const ModelConstants& m, const Vec5d& th, const Vec5d& thd) {
  Vec7 a = Vec7::Zero();
  a[kRootX] = -m.tibia * thd[0] * thd[0] * std::cos(th[0]) - m.femur * thd[1] * thd[1] * std::cos(th[1]);
  a[kRootY] = -m.tibia * thd[0] * thd[0] * std::sin(th[0]) - m.femur * thd[1] * thd[1] * std::sin(th[1]);
  return a;
}

void planar_from_chain(const ModelConstants& m, const Vec5d& th, const Vec5d& thd, bool leg1_is_a,
                       const Eigen::Vector2d& foot1, Vec7& qpos, Vec7& qvel) {
  const Vec4<double> j = joint_angles<double>(th);
  const int hip1 = leg1_is_a ? kHipA : kHipB, knee1 = leg1_is_a ? kKneeA : kKneeB;
  const int hip2 = leg1_is_a ? kHipB : kHipA, knee2 = leg1_is_a ? kKneeB : kKneeA;
  const Eigen::Vector2d hip = foot1 + m.tibia * unit(th[0]) + m.femur * unit(th[1]);
  qpos[kRootX] = hip[0];
  qpos[kRootY] = hip[1];
  qpos[kRootPitch] = wrap_angle(th[2] - kPi / 2);
  qpos[knee1] = j[kStanceKnee];
  qpos[hip1] = j[kStanceHip];
  qpos[hip2] = j[kSwingHip];
  qpos[knee2] = j[kSwingKnee];
  qvel = planar_jacobian(m, th, leg1_is_a) * thd;
}

void chain_from_planar(const Vec7& qpos, const Vec7& qvel, bool leg1_is_a, Vec5d& th, Vec5d& thd) {
  const int hip1 = leg1_is_a ? kHipA : kHipB, knee1 = leg1_is_a ? kKneeA : kKneeB;
  const int hip2 = leg1_is_a ? kHipB : kHipA, knee2 = leg1_is_a ? kKneeB : kKneeA;
  th[2] = qpos[kRootPitch] + kPi / 2;
  th[1] = th[2] + qpos[hip1];
  th[0] = wrap_angle(th[1] + qpos[knee1]);
  th[1] = th[0] - qpos[knee1];
  th[3] = th[2] + qpos[hip2] - kPi;
  th[4] = th[3] + qpos[knee2];
  thd[2] = qvel[kRootPitch];
  thd[1] = thd[2] + qvel[hip1];
  thd[0] = thd[1] + qvel[knee1];
  thd[3] = thd[2] + qvel[hip2];
  thd[4] = thd[3] + qvel[knee2];
}

}  // namespace gaitsynth::sim
