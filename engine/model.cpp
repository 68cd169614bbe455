#include "engine/model.hpp"

namespace gaitsynth {

ModelConstants::ModelConstants(const Robot& robot) {
  mass = robot.total_mass();
  gravity = robot.gravity;
  rotor = robot.rotor_inertia;
  femur = robot.femur.length;
  tibia = robot.tibia.length;
  torso = robot.torso.length;

  // Lever arms of each link's centre of mass along the chain angles (rows: links in chain order).
  Eigen::Matrix<double, 5, 5> r = Eigen::Matrix<double, 5, 5>::Zero();
  const double lt = robot.tibia.length, lf = robot.femur.length;
  r.row(0) << lt - robot.tibia.com, 0, 0, 0, 0;              // stance tibia, CoM measured from knee
  r.row(1) << lt, lf - robot.femur.com, 0, 0, 0;             // stance femur, CoM measured from hip
  r.row(2) << lt, lf, robot.torso.com, 0, 0;                 // torso
  r.row(3) << lt, lf, 0, robot.femur.com, 0;                 // swing femur
  r.row(4) << lt, lf, 0, lf, robot.tibia.com;                // swing tibia
  Eigen::Matrix<double, 5, 1> link_mass;
  link_mass << robot.tibia.mass, robot.femur.mass, robot.torso.mass, robot.femur.mass, robot.tibia.mass;
  c = r.transpose() * link_mass.asDiagonal() * r;
  b = r.transpose() * link_mass;
  inertia << robot.tibia.inertia, robot.femur.inertia, robot.torso.inertia, robot.femur.inertia,
      robot.tibia.inertia;
  rho << lt, lf, 0, lf, lt;

  B << 1, -1, 0, 0, 0,   // stance knee  = θ1 − θ2
      0, 1, -1, 0, 0,    // stance hip   = θ2 − θ3 (+2π)
      0, 0, -1, 1, 0,    // swing hip    = θ4 − θ3 + π
      0, 0, 0, -1, 1;    // swing knee   = θ5 − θ4
  P = (B * B.transpose()).inverse() * B;
  rotor_matrix = rotor * B.transpose() * B;
  coulomb << robot.coulomb.knee, robot.coulomb.hip, robot.coulomb.hip, robot.coulomb.knee;
  viscous << robot.viscous.knee, robot.viscous.hip, robot.viscous.hip, robot.viscous.knee;

  const double pi = std::numbers::pi;
  T << 1, 0, 0, 0, 0,   // θ1 = α
      1, 1, 0, 0, 0,    // θ2 = α + δ1 + π
      1, 1, 1, 0, 0,    // θ3 = α + δ1 + δ2 (mod 2π)
      1, 1, 0, 1, 0,    // θ4 = α + δ1 + δ3
      1, 1, 0, 1, -1;   // θ5 = α + δ1 + δ3 − δ4 − π
  offset << 0, pi, 0, 0, -pi;
  T_inverse = T.inverse();
}

Eigen::Matrix<double, 5, 1> chain_from_paper(const ModelConstants& m, const Eigen::Matrix<double, 5, 1>& q) {
  return m.T * q + m.offset;
}

ReducedModel reduced_model(const ModelConstants& m, const Eigen::Matrix<double, 5, 1>& q,
                           const Eigen::Matrix<double, 5, 1>& q_dot) {
  const Vec5<double> th = chain_from_paper(m, q);
  const Vec5<double> thd = m.T * q_dot;
  ReducedModel r;
  r.A = m.T.transpose() * mass_matrix(m, th) * m.T;
  Vec5<double> zero = Vec5<double>::Zero();
  const Vec5<double> gravity_only = bias_forces(m, th, zero);
  r.H = m.T.transpose() * (bias_forces(m, th, thd) - gravity_only);
  r.Q = m.T.transpose() * gravity_only;
  r.D_gamma = -m.T.transpose() * m.B.transpose();
  const Mat25<double> J2 = chain_jacobian(m.rho, th);
  r.D2 = m.T.transpose() * J2.transpose();
  r.C_e2 = chain_bias(m.rho, th, thd);
  return r;
}

}  // namespace gaitsynth
