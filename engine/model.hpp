// Kinematics and Lagrangian dynamics of the five-link biped pinned at the foot of leg 1 (the
// reduced model of §2.2), in closed form, templated on the scalar so that the same code gives
// values (double) and exact gradients (the dual numbers of engine/dual.hpp).
//
// Chain coordinates. Internally the configuration is the vector θ of absolute link angles along
// the kinematic chain from the pinned foot (counterclockwise from +x):
//   θ1 stance tibia (foot→knee), θ2 stance femur (knee→hip), θ3 torso (hip→top),
//   θ4 swing femur (hip→knee),   θ5 swing tibia (knee→foot).
// Every point is P = Σ r_k u(θ_k) (docs/method.md §4), the kinetic energy ½ θ̇ᵀ M(θ) θ̇ with
// M_ij = c_ij cos(θi − θj) + I_i δ_ij, plus the rotor energy ½ I_r |B θ̇|².
//
// Paper coordinates. q = [α, δ1, δ2, δ3, δ4] is affine in θ: θ = T q + c, with
//   α = θ1, δ1 = −knee_stance − π, δ2 = −hip_stance − π, δ2 − δ3 = −hip_swing − π, δ4 = −knee_swing − π,
// (hip and knee as docs/method.md §2 defines them), which puts RABBIT's upright pose at δ = (−π, −π, 0, −π)
// and the joint-stop table of §3.4 around it. A(δ) = Tᵀ M T etc. (eq. 1) follow by the chain rule.
//
// Joints are ordered as the paper's torques Γ1..Γ4: stance knee, stance hip, swing hip, swing knee.
// Joint rates and torques carry the sign of docs/method.md §2 (ω = d(joint angle)/dt; τ positive counterclockwise
// on the distal link); the paper's Γ is −τ, which changes no criterion and no template.
#pragma once

#include <cmath>
#include <numbers>

#include <type_traits>

#include <Eigen/Dense>

#include "engine/dual.hpp"
#include "engine/robot.hpp"

namespace gaitsynth {

template <class S> using Vec2 = Eigen::Matrix<S, 2, 1>;
template <class S> using Vec4 = Eigen::Matrix<S, 4, 1>;
template <class S> using Vec5 = Eigen::Matrix<S, 5, 1>;
template <class S> using Mat5 = Eigen::Matrix<S, 5, 5>;
template <class S> using Mat25 = Eigen::Matrix<S, 2, 5>;

enum Joint { kStanceKnee = 0, kStanceHip = 1, kSwingHip = 2, kSwingKnee = 3 };

// Constants derived once from a Robot: everything the hot evaluation reads.
struct ModelConstants {
  explicit ModelConstants(const Robot& robot);

  double mass = 0, gravity = 0, rotor = 0;
  double femur = 0, tibia = 0, torso = 0;  // link lengths
  Eigen::Matrix<double, 5, 5> c;           // c_ij = Σ_links m r_i r_j
  Eigen::Matrix<double, 5, 1> b;           // b_i = Σ_links m r_i   (M·x_G = Σ b_i cos θ_i)
  Eigen::Matrix<double, 5, 1> inertia;     // link inertia about its CoM, per chain angle
  Eigen::Matrix<double, 5, 1> rho;         // foot-1 → foot-2 chain lengths
  Eigen::Matrix<double, 4, 5> B;           // joint rates ω = B θ̇
  Eigen::Matrix<double, 4, 5> P;           // (B Bᵀ)⁻¹ B: joint torques from generalized forces ⊥ 1
  Eigen::Matrix<double, 5, 5> rotor_matrix;  // I_r Bᵀ B
  Eigen::Matrix<double, 4, 1> coulomb, viscous;  // per joint, in joint order
  Eigen::Matrix<double, 5, 5> T;           // θ = T q + offset
  Eigen::Matrix<double, 5, 5> T_inverse;
  Eigen::Matrix<double, 5, 1> offset;
};

template <class S> inline Vec2<S> unit(const S& a) { S s, c; sin_cos(a, s, c); return {c, s}; }
template <class S> inline Vec2<S> unit_perp(const S& a) { S s, c; sin_cos(a, s, c); return {-s, c}; }

// A constant matrix times a vector, zero entries skipped (T and B hold 0 and ±1 only): for dual
// numbers a plain loop of fused operations, without Eigen's product machinery and its copies.
template <class S, int R, int C>
Eigen::Matrix<S, R, 1> sparse_times(const Eigen::Matrix<double, R, C>& a, const Eigen::Matrix<S, C, 1>& x) {
  Eigen::Matrix<S, R, 1> y;
  for (int r = 0; r < R; ++r) {
    S v = S(0);
    for (int c = 0; c < C; ++c) {
      if (a(r, c) == 1) v += x[c];
      else if (a(r, c) == -1) v -= x[c];
      else if (a(r, c) != 0) add_product(v, a(r, c), x[c]);
    }
    y[r] = v;
  }
  return y;
}

// Sines and cosines of the chain angles and of their differences θi − θj, computed once per
// configuration and shared by the mass matrix, the bias forces, the Jacobians and the centre of
// mass: for dual numbers the trigonometry is most of their cost.
template <class S>
struct ChainTrig {
  Vec5<S> sin, cos;           // of θi
  Mat5<S> sin_diff, cos_diff;  // of θi − θj: antisymmetric and symmetric, diagonal 0 and 1
};

template <class S>
ChainTrig<S> chain_trig(const Vec5<S>& th) {
  ChainTrig<S> t;
  for (int i = 0; i < 5; ++i) {
    sin_cos(th[i], t.sin[i], t.cos[i]);
    t.sin_diff(i, i) = S(0);
    t.cos_diff(i, i) = S(1);
    for (int j = i + 1; j < 5; ++j) {
      sin_cos(S(th[i] - th[j]), t.sin_diff(i, j), t.cos_diff(i, j));
      t.sin_diff(j, i) = -t.sin_diff(i, j);
      t.cos_diff(j, i) = t.cos_diff(i, j);
    }
  }
  return t;
}

// Mass matrix in chain coordinates, rotor inertia included.
template <class S>
Mat5<S> mass_matrix(const ModelConstants& m, const ChainTrig<S>& t) {
  Mat5<S> M;
  for (int i = 0; i < 5; ++i) {
    M(i, i) = S(m.c(i, i) + m.inertia[i] + m.rotor_matrix(i, i));
    for (int j = i + 1; j < 5; ++j) {
      M(i, j) = m.c(i, j) * t.cos_diff(i, j) + m.rotor_matrix(i, j);
      M(j, i) = M(i, j);
    }
  }
  return M;
}
template <class S>
Mat5<S> mass_matrix(const ModelConstants& m, const Vec5<S>& th) {
  return mass_matrix(m, chain_trig(th));
}

// Coriolis/centrifugal plus gravity generalized forces: C_i = Σ_j c_ij sin(θi − θj) θ̇j², G_i = g b_i cos θi.
template <class S>
Vec5<S> bias_forces(const ModelConstants& m, const ChainTrig<S>& t, const Vec5<S>& thd) {
  Vec5<S> h;
  for (int i = 0; i < 5; ++i) {
    S v = m.gravity * m.b[i] * t.cos[i];
    for (int j = 0; j < 5; ++j)
      if (j != i) add_product(v, S(m.c(i, j) * t.sin_diff(i, j) * thd[j]), thd[j]);
    h[i] = v;
  }
  return h;
}
template <class S>
Vec5<S> bias_forces(const ModelConstants& m, const Vec5<S>& th, const Vec5<S>& thd) {
  return bias_forces(m, chain_trig(th), thd);
}

// Positions of the named points with foot 1 at the origin.
template <class S>
struct Points {
  Vec2<S> stance_knee, hip, torso_top, swing_knee, swing_foot, com;
};

template <class S>
Points<S> points(const ModelConstants& m, const Vec5<S>& th) {
  Points<S> p;
  p.stance_knee = m.tibia * unit(th[0]);
  p.hip = p.stance_knee + m.femur * unit(th[1]);
  p.torso_top = p.hip + m.torso * unit(th[2]);
  p.swing_knee = p.hip + m.femur * unit(th[3]);
  p.swing_foot = p.swing_knee + m.tibia * unit(th[4]);
  p.com = Vec2<S>::Zero();
  for (int i = 0; i < 5; ++i) p.com += (m.b[i] / m.mass) * unit(th[i]);
  return p;
}

// Jacobian of a point Σ r_k u(θ_k) with respect to θ, and its bias acceleration −Σ r_k θ̇k² u(θk).
template <class S>
Mat25<S> chain_jacobian(const Eigen::Matrix<double, 5, 1>& r, const Vec5<S>& th) {
  Mat25<S> J;
  for (int k = 0; k < 5; ++k) J.col(k) = r[k] * unit_perp(th[k]);
  return J;
}
template <class S>
Mat25<S> chain_jacobian(const Eigen::Matrix<double, 5, 1>& r, const ChainTrig<S>& t) {
  Mat25<S> J;
  for (int k = 0; k < 5; ++k) {
    J(0, k) = r[k] * (-t.sin[k]);
    J(1, k) = r[k] * t.cos[k];
  }
  return J;
}

template <class S>
Vec2<S> chain_bias(const Eigen::Matrix<double, 5, 1>& r, const Vec5<S>& th, const Vec5<S>& thd) {
  Vec2<S> a = Vec2<S>::Zero();
  for (int k = 0; k < 5; ++k) a -= (r[k] * thd[k] * thd[k]) * unit(th[k]);
  return a;
}

// Total kinetic (links + rotors) and potential energy: the test oracle for power balance.
template <class S>
S kinetic_energy(const ModelConstants& m, const Vec5<S>& th, const Vec5<S>& thd) {
  return S(0.5) * thd.dot(mass_matrix(m, th) * thd);
}

template <class S>
S potential_energy(const ModelConstants& m, const Vec5<S>& th) {
  using std::sin;
  S v = S(0);
  for (int i = 0; i < 5; ++i) v += m.gravity * m.b[i] * sin(th[i]);
  return v;
}

// Joint angles in the convention of docs/method.md §2 from chain angles, wrapped to (−π, π].
template <class S>
Vec4<S> joint_angles(const Vec5<S>& th);

// Paper coordinates ---------------------------------------------------------------------------
Eigen::Matrix<double, 5, 1> chain_from_paper(const ModelConstants& m, const Eigen::Matrix<double, 5, 1>& q);

// The reduced model (1) in paper coordinates: A(δ) q̈ + H(q, q̇) + Q(q) = D_Γ Γ + D2(q) R2.
struct ReducedModel {
  Eigen::Matrix<double, 5, 5> A;
  Eigen::Matrix<double, 5, 1> H, Q;
  Eigen::Matrix<double, 5, 4> D_gamma;  // for the paper's Γ (= −τ, docs/method.md §2)
  Eigen::Matrix<double, 5, 2> D2;       // = D_e2 of (3)
  Eigen::Matrix<double, 2, 1> C_e2;     // of (4)
};
ReducedModel reduced_model(const ModelConstants& m, const Eigen::Matrix<double, 5, 1>& q,
                           const Eigen::Matrix<double, 5, 1>& q_dot);

// Relabelling at touch-down (NOTES): the front leg becomes leg 1. Its own inverse.
template <class S>
Vec5<S> relabel_angles(const Vec5<S>& th) {
  const double pi = std::numbers::pi;
  Vec5<S> o;
  o << th[4] + pi, th[3] + pi, th[2], th[1] + pi, th[0] + pi;
  return o;
}
template <class S>
Vec5<S> relabel_rates(const Vec5<S>& thd) {
  Vec5<S> o;
  o << thd[4], thd[3], thd[2], thd[1], thd[0];
  return o;
}

// The value of a double or of a dual number.
template <class S>
double value_of(const S& x) {
  if constexpr (std::is_arithmetic_v<S>) return x;
  else return x.value();
}

// To (−π, π], the shift decided on the value alone (a 2π shift has no derivative).
template <class S>
inline S wrap_angle(const S& a) {
  const double two_pi = 2 * std::numbers::pi;
  return a - two_pi * std::floor((value_of(a) + std::numbers::pi) / two_pi);
}

template <class S>
Vec4<S> joint_angles(const Vec5<S>& th) {
  const double pi = std::numbers::pi;
  Vec4<S> j;
  j[kStanceKnee] = wrap_angle(S(th[0] - th[1]));       // φ_tibia − φ_femur with φ = θ + π for both
  j[kStanceHip] = wrap_angle(S(th[1] - th[2]));        // (θ2 + π) − θ3 + π
  j[kSwingHip] = wrap_angle(S(th[3] - th[2] + pi));    // θ4 − θ3 + π
  j[kSwingKnee] = wrap_angle(S(th[4] - th[3]));        // θ5 − θ4
  return j;
}

// Paper coordinates q = [α, δ1, δ2, δ3, δ4] from chain angles; the inverse of chain_from_paper.
// α is the chain's first angle as it is, not wrapped: the half step interpolates α between the
// ends of each phase, where a 2π jump would swing the stance leg a full turn, and the round trip
// chain → paper → chain must give the same angles, not the same angles modulo 2π. The δ go through
// the wrapped joint angles, so that they land in the window of the joint-stop table.
template <class S>
Vec5<S> paper_from_chain(const Vec5<S>& th) {
  const double pi = std::numbers::pi;
  const Vec4<S> j = joint_angles<S>(th);
  Vec5<S> q;
  q[0] = th[0];
  q[1] = -j[kStanceKnee] - pi;
  q[2] = -j[kStanceHip] - pi;
  q[3] = q[2] - (-j[kSwingHip] - pi);
  q[4] = -j[kSwingKnee] - pi;
  return q;
}

}  // namespace gaitsynth
