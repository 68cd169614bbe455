// The reduced model (1) of engine/model.hpp against an independent derivation: the links' energy
// written here from the geometry of docs/method.md §2 (link angles from the paper's q by the joint definitions of
// docs/method.md §2, centres of mass from the link table), differentiated numerically. Plus the structural
// facts: A(δ) symmetric positive definite and blind to α, the relabelling an involution giving the
// mirrored state, and the coordinate maps round-tripping.
#include <gtest/gtest.h>

#include <cstdio>
#include <functional>
#include <random>

#include "engine/model.hpp"
#include "tests/engine/test_support.hpp"

namespace gaitsynth::test {
namespace {

using Vec5d = Eigen::Matrix<double, 5, 1>;

// ---- the oracle: the biped pinned at the foot of leg 1, from docs/method.md §2 alone ------------------------
// Paper coordinates (model.hpp's header): δ1 = −knee1 − π, δ2 = −hip1 − π, δ2 − δ3 = −hip2 − π,
// δ4 = −knee2 − π, α the stance tibia's direction foot→knee; docs/method.md §2: hip = φ_femur − φ_torso + π,
// knee = φ_tibia − φ_femur with φ_femur hip→knee, φ_tibia knee→foot.
struct Oracle {
  Robot robot;

  struct Links {
    double phi[5];   // link directions of docs/method.md §2: torso, femur1, femur2, tibia1, tibia2 (1 = stance)
    double rate[5];
  };

  Links links(const Vec5d& q, const Vec5d& qd) const {
    const double knee1 = -q[1] - kPi, hip1 = -q[2] - kPi, hip2 = -(q[2] - q[3]) - kPi, knee2 = -q[4] - kPi;
    Links L;
    const double tibia1 = q[0] + kPi;      // knee → foot is the reverse of foot → knee
    const double femur1 = tibia1 - knee1;  // knee = φ_tibia − φ_femur
    const double torso = femur1 - hip1 + kPi;
    const double femur2 = torso + hip2 - kPi;
    const double tibia2 = femur2 + knee2;
    const double phi[5] = {torso, femur1, femur2, tibia1, tibia2};
    // rates: the same relations differentiated
    const double kd1 = -qd[1], hd1 = -qd[2], hd2 = -(qd[2] - qd[3]), kd2 = -qd[4];
    const double rt1 = qd[0], rf1 = rt1 - kd1, rto = rf1 - hd1, rf2 = rto + hd2, rt2 = rf2 + kd2;
    const double rate[5] = {rto, rf1, rf2, rt1, rt2};
    for (int i = 0; i < 5; ++i) L.phi[i] = phi[i], L.rate[i] = rate[i];
    return L;
  }

  // Joint rates ω (the documents' order within the engine's joint order: knee1, hip1, hip2, knee2).
  Eigen::Vector4d joint_rates(const Vec5d& qd) const {
    return Eigen::Vector4d(-qd[1], -qd[2], -(qd[2] - qd[3]), -qd[4]);
  }

  struct Points {
    Eigen::Vector2d com[5], com_v[5], foot2, foot2_v;
  };

  Points points(const Vec5d& q, const Vec5d& qd) const {
    const Links L = links(q, qd);
    const double lt = robot.tibia.length, lf = robot.femur.length;
    const double* p = L.phi;
    const double* w = L.rate;
    Points P;
    const Eigen::Vector2d knee1 = -lt * u(p[3]);
    const Eigen::Vector2d knee1_v = -lt * w[3] * u_perp(p[3]);
    const Eigen::Vector2d hip = knee1 - lf * u(p[1]);
    const Eigen::Vector2d hip_v = knee1_v - lf * w[1] * u_perp(p[1]);
    P.com[3] = knee1 + robot.tibia.com * u(p[3]);
    P.com_v[3] = knee1_v + robot.tibia.com * w[3] * u_perp(p[3]);
    P.com[1] = hip + robot.femur.com * u(p[1]);
    P.com_v[1] = hip_v + robot.femur.com * w[1] * u_perp(p[1]);
    P.com[0] = hip + robot.torso.com * u(p[0]);
    P.com_v[0] = hip_v + robot.torso.com * w[0] * u_perp(p[0]);
    P.com[2] = hip + robot.femur.com * u(p[2]);
    P.com_v[2] = hip_v + robot.femur.com * w[2] * u_perp(p[2]);
    const Eigen::Vector2d knee2 = hip + lf * u(p[2]);
    const Eigen::Vector2d knee2_v = hip_v + lf * w[2] * u_perp(p[2]);
    P.com[4] = knee2 + robot.tibia.com * u(p[4]);
    P.com_v[4] = knee2_v + robot.tibia.com * w[4] * u_perp(p[4]);
    P.foot2 = knee2 + lt * u(p[4]);
    P.foot2_v = knee2_v + lt * w[4] * u_perp(p[4]);
    return P;
  }

  const LinkParameters& link(int i) const {
    const LinkParameters* l[5] = {&robot.torso, &robot.femur, &robot.femur, &robot.tibia, &robot.tibia};
    return *l[i];
  }

  // ½ Σ m |v_com|² + ½ Σ I φ̇² + ½ I_r Σ ω²
  double kinetic(const Vec5d& q, const Vec5d& qd) const {
    const Points P = points(q, qd);
    const Links L = links(q, qd);
    double T = 0;
    for (int i = 0; i < 5; ++i)
      T += 0.5 * link(i).mass * P.com_v[i].squaredNorm() + 0.5 * link(i).inertia * L.rate[i] * L.rate[i];
    T += 0.5 * robot.rotor_inertia * joint_rates(qd).squaredNorm();
    return T;
  }

  double potential(const Vec5d& q) const {
    const Points P = points(q, Vec5d::Zero());
    double V = 0;
    for (int i = 0; i < 5; ++i) V += link(i).mass * robot.gravity * P.com[i].y();
    return V;
  }

  double lagrangian(const Vec5d& q, const Vec5d& qd) const { return kinetic(q, qd) - potential(q); }

  // ∂T/∂q̇: T is quadratic in q̇, so the central difference with unit step is exact.
  Vec5d momentum(const Vec5d& q, const Vec5d& qd) const {
    Vec5d p;
    for (int i = 0; i < 5; ++i) {
      const Vec5d e = Vec5d::Unit(i);
      p[i] = 0.5 * (kinetic(q, qd + e) - kinetic(q, qd - e));
    }
    return p;
  }

  // Hessian of T with respect to q̇, by polarization (exact for a quadratic form).
  Eigen::Matrix<double, 5, 5> mass_matrix(const Vec5d& q) const {
    Eigen::Matrix<double, 5, 5> A;
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j < 5; ++j) {
        const Vec5d ei = Vec5d::Unit(i), ej = Vec5d::Unit(j);
        A(i, j) = kinetic(q, ei + ej) - kinetic(q, ei) - kinetic(q, ej);
      }
    return A;
  }
};

// 4th-order central difference of a vector function of one variable.
template <class F>
auto derivative(const F& f, double h) {
  return ((f(-2 * h) - 8 * f(-h) + 8 * f(h) - f(2 * h)) / (12 * h)).eval();
}

Vec5d random_q(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> alpha(-kPi + 0.1, kPi - 0.1), joint(-2 * kPi + 0.2, -0.2);
  Vec5d q;
  q[0] = alpha(rng);
  q[1] = joint(rng);
  q[2] = joint(rng);
  q[3] = q[2] - joint(rng);  // δ2 − δ3 inside the window too
  q[4] = joint(rng);
  return q;
}

Vec5d random_vector(std::mt19937_64& rng, double size) {
  std::normal_distribution<double> n(0.0, size);
  Vec5d v;
  for (int i = 0; i < 5; ++i) v[i] = n(rng);
  return v;
}

// ---- 1. A(δ) ---------------------------------------------------------------------------------------

TEST(ReducedModel, MassMatrixIsSymmetricPositiveDefiniteAndIndependentOfAlpha) {
  const ModelConstants m(rabbit());
  std::mt19937_64 rng(11);
  double worst_asymmetry = 0, worst_alpha_change = 0, smallest_eigenvalue = 1e300, least_delta_change = 1e300;
  for (int trial = 0; trial < 200; ++trial) {
    const Vec5d q = random_q(rng), qd = random_vector(rng, 2.0);
    const Eigen::Matrix<double, 5, 5> A = reduced_model(m, q, qd).A;
    const double scale = A.cwiseAbs().maxCoeff();
    worst_asymmetry = std::max(worst_asymmetry, (A - A.transpose()).cwiseAbs().maxCoeff() / scale);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 5, 5>> eig(A);
    smallest_eigenvalue = std::min(smallest_eigenvalue, eig.eigenvalues().minCoeff());
    const Eigen::LLT<Eigen::Matrix<double, 5, 5>> llt(A);
    EXPECT_TRUE(llt.info() == Eigen::Success);

    // α changed (and q̇ changed): the same A
    Vec5d q2 = q;
    q2[0] += std::uniform_real_distribution<double>(-3, 3)(rng);
    const Eigen::Matrix<double, 5, 5> A2 = reduced_model(m, q2, random_vector(rng, 2.0)).A;
    worst_alpha_change = std::max(worst_alpha_change, (A2 - A).cwiseAbs().maxCoeff() / scale);

    // not vacuous: a change of δ does change A
    Vec5d q3 = q;
    q3[4] += 0.5;
    least_delta_change =
        std::min(least_delta_change, (reduced_model(m, q3, qd).A - A).cwiseAbs().maxCoeff() / scale);
  }
  EXPECT_LT(worst_asymmetry, 1e-15);
  EXPECT_LT(worst_alpha_change, 1e-13);
  // the rotor and link inertias bound the spectrum away from 0 (kg m²)
  EXPECT_GT(smallest_eigenvalue, 0.1);
  EXPECT_GT(least_delta_change, 1e-3);
}

// ---- 2. the reduced model against the oracle -------------------------------------------------------

struct ModelErrors {
  double mass_matrix = 0, lagrange = 0, foot_velocity = 0, foot_acceleration = 0, torque_map = 0;
};

// Largest relative errors of the engine's reduced model against `oracle` over random states.
ModelErrors model_errors(const ModelConstants& m, const Oracle& oracle, int trials, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  ModelErrors err;
  for (int trial = 0; trial < trials; ++trial) {
    const Vec5d q0 = random_q(rng), qd0 = random_vector(rng, 1.5), qdd0 = random_vector(rng, 6.0);
    const ReducedModel r = reduced_model(m, q0, qd0);

    // A = Hessian of T in q̇
    const Eigen::Matrix<double, 5, 5> A_oracle = oracle.mass_matrix(q0);
    err.mass_matrix = std::max(err.mass_matrix, (r.A - A_oracle).cwiseAbs().maxCoeff() / A_oracle.cwiseAbs().maxCoeff());

    // d/dt ∂L/∂q̇ − ∂L/∂q along q(t) = q0 + q̇0 t + ½ q̈0 t²
    auto path_momentum = [&](double t) {
      return oracle.momentum(q0 + qd0 * t + 0.5 * qdd0 * t * t, qd0 + qdd0 * t);
    };
    const Vec5d dp_dt = derivative(path_momentum, 1e-3);
    Vec5d dL_dq;
    for (int i = 0; i < 5; ++i) {
      auto along = [&](double h) {
        return Eigen::Matrix<double, 1, 1>(oracle.lagrangian(q0 + h * Vec5d::Unit(i), qd0));
      };
      dL_dq[i] = derivative(along, 1e-4)[0];
    }
    const Vec5d lhs = dp_dt - dL_dq;
    const Vec5d rhs = r.A * qdd0 + r.H + r.Q;
    const double scale = std::max({(r.A * qdd0).cwiseAbs().maxCoeff(), r.H.cwiseAbs().maxCoeff(),
                                   r.Q.cwiseAbs().maxCoeff()});
    err.lagrange = std::max(err.lagrange, (lhs - rhs).cwiseAbs().maxCoeff() / scale);

    // foot 2: velocity D2ᵀ q̇ and acceleration D2ᵀ q̈ + C_e2, by finite differences of its position
    auto foot = [&](double t) { return oracle.points(q0 + qd0 * t + 0.5 * qdd0 * t * t, Vec5d::Zero()).foot2; };
    const Eigen::Vector2d v_fd = derivative(foot, 1e-4);
    const double h = 1e-4;
    const Eigen::Vector2d a_fd = (-foot(2 * h) + 16 * foot(h) - 30 * foot(0) + 16 * foot(-h) - foot(-2 * h)) / (12 * h * h);
    const double v_scale = std::max(v_fd.norm(), 1e-3);
    err.foot_velocity = std::max(err.foot_velocity, (r.D2.transpose() * qd0 - v_fd).norm() / v_scale);
    const Eigen::Vector2d a = r.D2.transpose() * qdd0 + r.C_e2;
    err.foot_acceleration = std::max(err.foot_acceleration, (a - a_fd).norm() / std::max(a_fd.norm(), 1e-3));

    // D_Γ Γ with Γ = −τ is the generalized force of the joint torques: ∂(τ·ω)/∂q̇
    const Eigen::Vector4d tau = Eigen::Vector4d::Random() * 50;
    Vec5d generalized;
    for (int i = 0; i < 5; ++i) generalized[i] = tau.dot(oracle.joint_rates(Vec5d::Unit(i)));
    err.torque_map = std::max(err.torque_map, (r.D_gamma * (-tau) - generalized).cwiseAbs().maxCoeff() / 50.0);
    err.torque_map = std::max(err.torque_map, r.D_gamma.row(0).cwiseAbs().maxCoeff());  // first row 0
  }
  return err;
}

TEST(ReducedModel, MatchesAnIndependentLagrangianDerivation) {
  const Robot robot = rabbit();
  const ModelConstants m(robot);
  const ModelErrors e = model_errors(m, Oracle{robot}, 40, 7);
  EXPECT_LT(e.mass_matrix, 1e-12);
  EXPECT_LT(e.lagrange, 1e-8);
  EXPECT_LT(e.foot_velocity, 1e-9);
  EXPECT_LT(e.foot_acceleration, 1e-6);
  EXPECT_LT(e.torque_map, 1e-13);
}

TEST(ReducedModel, OracleComparisonDetectsAWrongModel) {
  // The same comparison with a slightly different robot in the oracle must fail clearly: the
  // residuals above are not small by construction.
  const Robot robot = rabbit();
  const ModelConstants m(robot);
  Robot heavier_torso = robot;
  heavier_torso.torso.inertia *= 1.01;
  Robot no_rotor = robot;
  no_rotor.rotor_inertia = 0;
  Robot shifted_com = robot;
  shifted_com.tibia.com += 0.001;
  for (const Robot& wrong : {heavier_torso, no_rotor, shifted_com}) {
    const ModelErrors e = model_errors(m, Oracle{wrong}, 5, 7);
    EXPECT_GT(e.mass_matrix, 1e-5);
    EXPECT_GT(e.lagrange, 1e-5);
  }
  Robot longer_tibia = robot;
  longer_tibia.tibia.length += 0.001;
  EXPECT_GT(model_errors(m, Oracle{longer_tibia}, 5, 7).foot_velocity, 1e-5);
}

TEST(ReducedModel, GravityAndVelocityTermsSplitAsEquationOneSays) {
  // H(q, 0) = 0, H quadratic in q̇; Q independent of q̇
  const ModelConstants m(rabbit());
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec5d q = random_q(rng), qd = random_vector(rng, 1.0);
    const ReducedModel r0 = reduced_model(m, q, Vec5d::Zero()), r1 = reduced_model(m, q, qd),
                       r2 = reduced_model(m, q, 2 * qd);
    EXPECT_LT(r0.H.cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((r2.H - 4 * r1.H).cwiseAbs().maxCoeff(), 1e-10 * (1 + r1.H.cwiseAbs().maxCoeff()));
    EXPECT_LT((r1.Q - r0.Q).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_GT(r1.H.cwiseAbs().maxCoeff(), 1e-3);
  }
}

// ---- 8. relabelling and coordinate maps ------------------------------------------------------------

Vec5d random_chain(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> a(-kPi, kPi);
  Vec5d th;
  for (int i = 0; i < 5; ++i) th[i] = a(rng);
  return th;
}

TEST(Relabelling, IsItsOwnInverse) {
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    const Vec5d th = random_chain(rng), thd = random_vector(rng, 2.0);
    const Vec5d twice = relabel_angles<double>(relabel_angles<double>(th));
    for (int i = 0; i < 5; ++i) EXPECT_NEAR(angle_difference(twice[i], th[i]), 0.0, 1e-14);  // modulo 2π
    EXPECT_EQ(relabel_rates<double>(relabel_rates<double>(thd)), thd);
    // not the identity
    EXPECT_GT((relabel_rates<double>(thd) - thd).cwiseAbs().maxCoeff(), 1e-6);
  }
}

TEST(Relabelling, GivesTheMirroredState) {
  // Seen from foot 2 with the legs' roles swapped, every point is where it was and moves as it
  // did relative to foot 2; the joint angles and rates are those of the other legs.
  const ModelConstants m(rabbit());
  std::mt19937_64 rng(6);
  Eigen::Matrix<double, 5, 1> r_hip, r_top;
  r_hip << m.tibia, m.femur, 0, 0, 0;
  for (int trial = 0; trial < 50; ++trial) {
    const Vec5d th = random_chain(rng), thd = random_vector(rng, 2.0);
    const Vec5d th2 = relabel_angles<double>(th), thd2 = relabel_rates<double>(thd);
    const Points<double> a = points(m, th), b = points(m, th2);
    const Eigen::Vector2d foot2 = a.swing_foot;
    EXPECT_LT((b.hip + foot2 - a.hip).norm(), 1e-14);
    EXPECT_LT((b.torso_top + foot2 - a.torso_top).norm(), 1e-14);
    EXPECT_LT((b.com + foot2 - a.com).norm(), 1e-14);
    EXPECT_LT((b.stance_knee + foot2 - a.swing_knee).norm(), 1e-14);
    EXPECT_LT((b.swing_knee + foot2 - a.stance_knee).norm(), 1e-14);
    EXPECT_LT((b.swing_foot + foot2).norm(), 1e-14);  // the old foot 1 at the old origin
    // velocities relative to foot 2
    const Eigen::Vector2d v_foot2 = chain_jacobian<double>(m.rho, th) * thd;
    const Eigen::Vector2d v_hip = chain_jacobian<double>(r_hip, th) * thd;
    EXPECT_LT((chain_jacobian<double>(r_hip, th2) * thd2 - (v_hip - v_foot2)).norm(), 1e-13);
    EXPECT_LT((chain_jacobian<double>(m.rho, th2) * thd2 + v_foot2).norm(), 1e-13);
    // joint angles swap legs: [knee1, hip1, hip2, knee2] → [knee2, hip2, hip1, knee1]
    const Eigen::Vector4d j = joint_angles<double>(th), j2 = joint_angles<double>(th2);
    EXPECT_NEAR(angle_difference(j2[0], j[3]), 0, 1e-14);
    EXPECT_NEAR(angle_difference(j2[1], j[2]), 0, 1e-14);
    EXPECT_NEAR(angle_difference(j2[2], j[1]), 0, 1e-14);
    EXPECT_NEAR(angle_difference(j2[3], j[0]), 0, 1e-14);
    const Eigen::Vector4d w = m.B * thd, w2 = m.B * thd2;
    EXPECT_LT((w2 - Eigen::Vector4d(w[3], w[2], w[1], w[0])).cwiseAbs().maxCoeff(), 1e-14);
    // same potential energy (the frame moved up by foot 2)
    EXPECT_NEAR(potential_energy<double>(m, th2) + m.mass * m.gravity * foot2.y(), potential_energy<double>(m, th),
                1e-11);
  }
}

TEST(CoordinateMaps, RoundTripAndAgreeWithTheSpecJointAngles) {
  const Robot robot = rabbit();
  const ModelConstants m(robot);
  const Oracle oracle{robot};
  std::mt19937_64 rng(8);
  for (int trial = 0; trial < 200; ++trial) {
    const Vec5d q = random_q(rng);
    const Vec5d th = chain_from_paper(m, q);
    const Vec5d back = paper_from_chain<double>(th);
    EXPECT_LT((back - q).cwiseAbs().maxCoeff(), 1e-12) << q.transpose();
    const Vec5d th2 = chain_from_paper(m, back);
    for (int i = 0; i < 5; ++i) EXPECT_NEAR(angle_difference(th2[i], th[i]), 0, 1e-12);
    // joint_angles (docs/method.md §2: hip = φ_femur − φ_torso + π, knee = φ_tibia − φ_femur) from the oracle's
    // link directions
    const Oracle::Links L = oracle.links(q, Vec5d::Zero());
    const Eigen::Vector4d j = joint_angles<double>(th);
    EXPECT_NEAR(angle_difference(j[kStanceKnee], L.phi[3] - L.phi[1]), 0, 1e-12);
    EXPECT_NEAR(angle_difference(j[kStanceHip], L.phi[1] - L.phi[0] + kPi), 0, 1e-12);
    EXPECT_NEAR(angle_difference(j[kSwingHip], L.phi[2] - L.phi[0] + kPi), 0, 1e-12);
    EXPECT_NEAR(angle_difference(j[kSwingKnee], L.phi[4] - L.phi[2]), 0, 1e-12);
    // and the chain angles are the oracle's directions (tibia1 and femur1 reversed)
    EXPECT_NEAR(angle_difference(th[0], L.phi[3] + kPi), 0, 1e-12);
    EXPECT_NEAR(angle_difference(th[1], L.phi[1] + kPi), 0, 1e-12);
    EXPECT_NEAR(angle_difference(th[2], L.phi[0]), 0, 1e-12);
    EXPECT_NEAR(angle_difference(th[3], L.phi[2]), 0, 1e-12);
    EXPECT_NEAR(angle_difference(th[4], L.phi[4]), 0, 1e-12);
  }
  // RABBIT upright (model.hpp): δ = (−π, −π, 0, −π) is every link vertical, legs straight down
  Vec5d upright;
  upright << kPi / 2, -kPi, -kPi, 0, -kPi;
  const Points<double> p = points(m, chain_from_paper(m, upright));
  EXPECT_NEAR(p.hip.x(), 0, 1e-12);
  EXPECT_NEAR(p.hip.y(), robot.leg_length(), 1e-12);
  EXPECT_NEAR(p.torso_top.y(), robot.leg_length() + robot.torso.length, 1e-12);
  EXPECT_NEAR(p.swing_foot.norm(), 0, 1e-12);
}

// α is not wrapped: chain → paper → chain gives the same angles, not the same modulo 2π (a relabelled
// rear tibia puts α anywhere in (0, 2π]; the half step interpolates α between the phase ends, where a
// 2π jump would swing the stance leg a full turn). The δ stay in the joint-stop window.
TEST(CoordinateMaps, AlphaIsKeptAsTheChainAngle) {
  const ModelConstants m(rabbit());
  std::mt19937_64 rng(9);
  for (double alpha : {3.5, -3.6, 2 * kPi - 0.1, 1.2}) {
    Vec5d q = random_q(rng);
    q[0] = alpha;
    const Vec5d th = chain_from_paper(m, q);
    const Vec5d back = paper_from_chain<double>(th);
    EXPECT_NEAR(back[0], alpha, 1e-12);
    EXPECT_LT((chain_from_paper(m, back) - th).cwiseAbs().maxCoeff(), 1e-12) << alpha;
    for (int k = 1; k < 5; ++k) EXPECT_NEAR(back[k], q[k], 1e-12);
  }
  // the SS end configuration of a half step is the relabelled DS start: its α is the rear tibia's
  // angle plus π, and it survives the round trip unchanged
  Vec5d rear;
  rear << 1.3, -kPi + 0.2, -kPi + 0.1, -0.4, -kPi - 0.1;
  const Vec5d th = relabel_angles<double>(chain_from_paper(m, rear));
  EXPECT_NEAR(paper_from_chain<double>(th)[0], th[0], 0.0);
}

}  // namespace
}  // namespace gaitsynth::test
