// The physics of a half step, phase by phase: the gait's shape from its 18 parameters, then at one
// instant the single-support state by (7)–(14) and (25), the double-support state by the closed
// chain, (26) and the allocation (27)–(30). Templated on the scalar, shared by the node-wise
// evaluation (gait.cpp, double and dual numbers) and the trajectory sampler (trajectory.cpp, double).
// Internal to the engine (namespace detail).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Dense>
#include "engine/dual.hpp"
#include "engine/gait.hpp"
#include "engine/model.hpp"

namespace gaitsynth::detail {

using AD = Dual<kParameterCount>;  // values and gradients in the 18 parameters

inline double val(double x) { return x; }
inline double val(const AD& x) { return x.value(); }

// wrap_angle under the name the trajectory sampler uses.
template <class S>
S wrap(const S& a) {
  return wrap_angle(a);
}

// Keep |x| ≥ floor with the sign of x (for denominators at undefined points; no effect elsewhere).
template <class S>
S away_from_zero(const S& x, double floor) {
  if (std::abs(val(x)) >= floor) return x;
  return S(val(x) < 0 ? -floor : floor);
}

// Polynomial in a normalized variable s ∈ [0, 1]: value, first and second derivatives in s.
template <class S, int N>
struct Poly {
  std::array<S, N> c;
  // s a double (the SS nodes) or a scalar S (DS: u depends on p)
  template <class X>
  void eval_at(const X& s, S& v, S& d1, S& d2) const {
    v = c[N - 1];
    d1 = S(0);
    d2 = S(0);
    for (int k = N - 2; k >= 0; --k) {  // Horner with derivatives, in place
      d2 *= s;
      add_product(d2, 2.0, d1);
      d1 *= s;
      d1 += v;
      v *= s;
      v += c[k];
    }
  }
};

// Cubic Hermite on [0, 1]: values p0, p1 and slopes m0, m1 (in s).
template <class S>
Poly<S, 4> hermite(const S& p0, const S& m0, const S& p1, const S& m1) {
  return Poly<S, 4>{{p0, m0, -3.0 * p0 - 2.0 * m0 + 3.0 * p1 - m1, 2.0 * p0 + m0 - 2.0 * p1 + m1}};
}

// Quartic (7): the Hermite cubic plus k s²(1−s)², through `mid` at s = 1/2.
template <class S>
Poly<S, 5> hermite_with_midpoint(const S& p0, const S& m0, const S& p1, const S& m1, const S& mid) {
  const Poly<S, 4> h = hermite(p0, m0, p1, m1);
  const S h_mid = 0.5 * (p0 + p1) + 0.125 * (m0 - m1);
  const S k = 16.0 * (mid - h_mid);
  return Poly<S, 5>{{h.c[0], h.c[1], h.c[2] + k, h.c[3] - 2.0 * k, k}};
}

// A polynomial widened to N coefficients by zeros (Horner then evaluates exactly as before).
template <int N, class S, int M>
Poly<S, N> widen(const Poly<S, M>& p) {
  static_assert(N >= M);
  Poly<S, N> out;
  for (int k = 0; k < N; ++k) out.c[k] = k < M ? p.c[k] : S(0);
  return out;
}

// Quintic Hermite on [0, 1]: values p0, p1, slopes m0, m1 and second derivatives a0, a1 (in s):
// the cubic Hermite plus s²(1−s)²(a + b s), which keeps its values and slopes at both ends and has
// second derivative 2a at 0 and 2(a + b) at 1.
template <class S>
Poly<S, 6> hermite5(const S& p0, const S& m0, const S& a0, const S& p1, const S& m1, const S& a1) {
  const Poly<S, 4> h = hermite(p0, m0, p1, m1);
  const S a = 0.5 * (a0 - 2.0 * h.c[2]);
  const S b = 0.5 * (a1 - 2.0 * h.c[2] - 6.0 * h.c[3]) - a;
  // s²(1−s)²(a + b s) = a s² + (b − 2a) s³ + (a − 2b) s⁴ + b s⁵
  return Poly<S, 6>{{h.c[0], h.c[1], h.c[2] + a, h.c[3] + b - 2.0 * a, a - 2.0 * b, b}};
}

// Sextic through `mid` at s = 1/2 with values, slopes and second derivatives at both ends: the
// cubic Hermite plus s²(1−s)²(a + b s + c s²); b = c = 0 is the paper's quartic (7).
template <class S>
Poly<S, 7> hermite6_with_midpoint(const S& p0, const S& m0, const S& a0, const S& p1, const S& m1, const S& a1,
                                  const S& mid) {
  const Poly<S, 4> h = hermite(p0, m0, p1, m1);
  const S h_mid = 0.5 * (p0 + p1) + 0.125 * (m0 - m1);
  const S a = 0.5 * (a0 - 2.0 * h.c[2]);               // q(0)
  const S q1 = 0.5 * (a1 - 2.0 * h.c[2] - 6.0 * h.c[3]);  // q(1) = a + b + c
  const S qm = 16.0 * (mid - h_mid);                   // q(1/2) = a + b/2 + c/4
  const S b = 4.0 * qm - 3.0 * a - q1;
  const S c = 2.0 * q1 + 2.0 * a - 4.0 * qm;
  // s²(1−s)² q(s) = a s² + (b − 2a) s³ + (c − 2b + a) s⁴ + (b − 2c) s⁵ + c s⁶
  return Poly<S, 7>{{h.c[0], h.c[1], h.c[2] + a, h.c[3] + b - 2.0 * a, c - 2.0 * b + a, b - 2.0 * c, c}};
}

// atan2(y, x), for doubles and duals: d atan2 = (x dy − y dx) / (x² + y²).
inline double angle_of(double y, double x) { return std::atan2(y, x); }
inline AD angle_of(const AD& y, const AD& x) {
  const double r2 = x.value() * x.value() + y.value() * y.value();
  return AD::make(std::atan2(y.value(), x.value()),
                  [&](int i) { return (y.derivative(i) * x.value() - x.derivative(i) * y.value()) / r2; });
}

// Inverse geometry of a leg: femur (hip→knee) and tibia (knee→foot) angles reaching `foot`
// from `hip`, knee on the +x side of the hip–foot line. `reach` = D/D_max − 1 (≤ 0 when
// reachable, (16)); beyond reach the distance is clamped so that every value stays finite.
template <class S>
struct LegAngles {
  S femur, tibia, reach;
};

template <class S>
LegAngles<S> solve_leg(const Vec2<S>& hip, const Vec2<S>& foot, double femur, double tibia, double margin) {
  using std::acos;
  using std::sqrt;
  Vec2<S> v = foot - hip;
  // Foot on the hip: √ and atan2 have no derivative at 0 (a dual gives NaN); a constant
  // stand-in direction keeps values and gradients finite.
  if (val(v.squaredNorm()) < 1e-24) v = Vec2<S>(S(0), S(-1e-12));
  const S distance = sqrt(v.squaredNorm());
  const double d_max = (femur + tibia) * (1.0 - margin);
  LegAngles<S> out;
  out.reach = distance / d_max - 1.0;
  const double d_hi = (femur + tibia) * (1.0 - 1e-9);
  const double d_lo = std::abs(femur - tibia) + 1e-9 * (femur + tibia);
  S d = distance;
  if (val(d) > d_hi) d = S(d_hi);
  if (val(d) < d_lo) d = S(d_lo);
  const S beta = angle_of(v[1], v[0]);
  S cos_gamma = (femur * femur + d * d - tibia * tibia) / (2.0 * femur * d);
  if (val(cos_gamma) > 1.0) cos_gamma = S(1.0);
  if (val(cos_gamma) < -1.0) cos_gamma = S(-1.0);
  out.femur = beta + acos(cos_gamma);
  const Vec2<S> knee = hip + femur * unit(out.femur);
  const Vec2<S> shank = foot - knee;
  out.tibia = angle_of(shank[1], shank[0]);
  return out;
}

// A chain configuration of the stance leg, torso and a leg whose foot is placed by inverse geometry.
template <class S>
Vec5<S> configuration_with_foot(const ModelConstants& m, const S& alpha, const S& delta1, const S& torso,
                                const Vec2<S>& foot, double margin, S& reach) {
  const double pi = std::numbers::pi;
  Vec5<S> th;
  th[0] = alpha;
  th[1] = alpha + delta1 + pi;
  th[2] = torso;
  const Vec2<S> hip = m.tibia * unit(th[0]) + m.femur * unit(th[1]);
  const LegAngles<S> leg = solve_leg(hip, foot, m.femur, m.tibia, margin);
  th[3] = leg.femur;
  th[4] = leg.tibia;
  reach = leg.reach;
  return th;
}

// Swing-leg slopes δ3*, δ4* giving zero swing-foot velocity (NOTES: a 2×2 solve).
template <class S>
void swing_slopes_for_rest(const ModelConstants& m, const Vec5<S>& th, const S& s1, const S& s2, S& s3, S& s4) {
  const Mat25<S> J = chain_jacobian(m.rho, th);
  Eigen::Matrix<S, 2, 5> A;
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 5; ++c) {
      S v = S(0);
      for (int k = 0; k < 5; ++k)
        if (m.T(k, c) != 0) v += J(r, k) * m.T(k, c);
      A(r, c) = v;
    }
  const S rhs0 = -(A(0, 0) + s1 * A(0, 1) + s2 * A(0, 2));
  const S rhs1 = -(A(1, 0) + s1 * A(1, 1) + s2 * A(1, 2));
  const S det = away_from_zero(S(A(0, 3) * A(1, 4) - A(0, 4) * A(1, 3)), 1e-9);
  s3 = (rhs0 * A(1, 4) - A(0, 4) * rhs1) / det;
  s4 = (A(0, 3) * rhs1 - rhs0 * A(1, 3)) / det;
}

// Swing-leg second derivatives δ3**, δ4** (in α) giving zero swing-foot acceleration on the SS
// surface: with θ̇ = θ* α̇ the foot's velocity J θ* α̇ is zero (the slopes above), so its
// acceleration is (J θ** + J̇(θ*)) α̇², whatever α̈: a 2×2 solve again (docs/method.md §14).
template <class S>
void swing_curvatures_for_rest(const ModelConstants& m, const Vec5<S>& th, const Vec5<S>& th_star, const S& c1,
                               const S& c2, S& c3, S& c4) {
  const Mat25<S> J = chain_jacobian(m.rho, th);
  Eigen::Matrix<S, 2, 5> A;
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 5; ++c) {
      S v = S(0);
      for (int k = 0; k < 5; ++k)
        if (m.T(k, c) != 0) v += J(r, k) * m.T(k, c);
      A(r, c) = v;
    }
  const Vec2<S> bias = chain_bias(m.rho, th, th_star);
  const S rhs0 = -(c1 * A(0, 1) + c2 * A(0, 2) + bias[0]);
  const S rhs1 = -(c1 * A(1, 1) + c2 * A(1, 2) + bias[1]);
  const S det = away_from_zero(S(A(0, 3) * A(1, 4) - A(0, 4) * A(1, 3)), 1e-9);
  c3 = (rhs0 * A(1, 4) - A(0, 4) * rhs1) / det;
  c4 = (A(0, 3) * rhs1 - rhs0 * A(1, 3)) / det;
}

// Everything about a half step that does not depend on the node: boundary configurations,
// polynomials, boundary velocities.
template <class S>
struct GaitShape {
  S T_ds, d;
  // configurations (chain angles) and their reach rows
  Vec5<S> th_ids, th_fds, th_int;
  S reach_ids, reach_fds, reach_int;
  // SS
  S alpha_iss, alpha_fss, alpha_dot_iss, alpha_dot_fss;
  // δ1..δ4 in s = (α − α_iss)/(α_fss − α_iss): quartics (7); with smooth transitions δ3, δ4 are
  // sextics that also fix the curvatures at both ends (docs/method.md §14)
  std::array<Poly<S, 7>, 4> ss_delta;
  S ss_dalpha;                         // α_fss − α_iss
  Vec5<S> th_star_fss;                 // θ* at the end of SS (for the DS start velocity)
  // DS
  S alpha_ids, alpha_fds, alpha_dot_ids, alpha_dot_fds;
  // α in τ = t / T_ds, δ1, δ2 in u = (α − α_ids)/(α_fds − α_ids): cubics, quintics with smooth
  // transitions (docs/method.md §14)
  Poly<S, 6> ds_alpha;
  std::array<Poly<S, 6>, 2> ds_delta;
  bool smooth = false;
  S alpha_ddot_iss = S(0), alpha_ddot_fss = S(0);  // smooth transitions: α̈ at the SS ends by (14)
  S ds_dalpha;                         // α_fds − α_ids
};

template <class S>
struct SsGeometry;
template <class S>
SsGeometry<S> ss_geometry(const ModelConstants& m, const GaitShape<S>& g, double s);
template <class S>
void ss_momentum_terms(const ModelConstants& m, const SsGeometry<S>& geo, S& f, S& f_prime, S& mass_xg);

template <class S>
GaitShape<S> build_shape(const ModelConstants& m, const Limits& limits, const Eigen::Matrix<S, kParameterCount, 1>& p,
                         bool smooth = false) {
  GaitShape<S> g;
  g.smooth = smooth;
  const double margin = limits.leg_reach_margin;
  g.T_ds = away_from_zero(p[kDoubleSupportDuration], 1e-4);
  g.d = away_from_zero(p[kStepLength], 1e-4);
  const Vec2<S> rear_foot(-g.d, S(0));
  g.th_ids = configuration_with_foot(m, p[kAlphaIds], p[kDelta1Ids], p[kTorsoIds], rear_foot, margin, g.reach_ids);
  g.th_fds = configuration_with_foot(m, p[kAlphaFds], p[kDelta1Fds], p[kTorsoFds], rear_foot, margin, g.reach_fds);

  // SS starts where DS ends and ends in the DS start configuration seen from the other leg.
  const Vec5<S> th_iss = g.th_fds;
  const Vec5<S> th_fss = relabel_angles(g.th_ids);
  g.alpha_iss = th_iss[0];
  g.alpha_fss = th_fss[0];
  const S alpha_int = 0.5 * (g.alpha_iss + g.alpha_fss);
  const Vec2<S> swing_foot_int(p[kSwingFootXInt], p[kSwingFootYInt]);
  g.th_int = configuration_with_foot(m, alpha_int, p[kDelta1Int], p[kTorsoInt], swing_foot_int, margin, g.reach_int);

  const Vec5<S> q_iss = paper_from_chain(th_iss), q_fss = paper_from_chain(th_fss), q_int = paper_from_chain(g.th_int);
  S s3i, s4i, s3f, s4f;
  swing_slopes_for_rest(m, th_iss, p[kDelta1SlopeIss], p[kDelta2SlopeIss], s3i, s4i);
  swing_slopes_for_rest(m, th_fss, p[kDelta1SlopeFss], p[kDelta2SlopeFss], s3f, s4f);
  const std::array<S, 4> slope_iss{p[kDelta1SlopeIss], p[kDelta2SlopeIss], s3i, s4i};
  const std::array<S, 4> slope_fss{p[kDelta1SlopeFss], p[kDelta2SlopeFss], s3f, s4f};
  g.ss_dalpha = away_from_zero(S(g.alpha_fss - g.alpha_iss), 1e-6);
  for (int j = 0; j < 4; ++j) {
    // δ3 and its slope are continuous through the inter-femur angle; keep q_int on the same branch
    g.ss_delta[j] = widen<7>(hermite_with_midpoint(q_iss[j + 1], S(slope_iss[j] * g.ss_dalpha), q_fss[j + 1],
                                                   S(slope_fss[j] * g.ss_dalpha), q_int[j + 1]));
  }
  // Smooth transitions: the swing foot also leaves and meets the ground with zero acceleration
  // (the DS has it pinned), so δ3, δ4 get the curvatures at both ends that give it.
  std::array<S, 4> curv_iss{}, curv_fss{};  // d²δj/dα² at the SS ends
  if (smooth) {
    const S inv2 = 1.0 / (g.ss_dalpha * g.ss_dalpha);
    for (int end = 0; end < 2; ++end) {
      const double s = end;
      std::array<S, 4>& curv = end == 0 ? curv_iss : curv_fss;
      const std::array<S, 4>& slope = end == 0 ? slope_iss : slope_fss;
      for (int j = 0; j < 2; ++j) {
        S v, d1, d2;
        g.ss_delta[j].eval_at(s, v, d1, d2);
        curv[j] = d2 * inv2;
      }
      Vec5<S> q_star;
      q_star << S(1), slope[0], slope[1], slope[2], slope[3];
      const Vec5<S> th_star = sparse_times(m.T, q_star);
      swing_curvatures_for_rest(m, end == 0 ? th_iss : th_fss, th_star, curv[0], curv[1], curv[2], curv[3]);
    }
    for (int j = 2; j < 4; ++j)
      g.ss_delta[j] = hermite6_with_midpoint(q_iss[j + 1], S(slope_iss[j] * g.ss_dalpha),
                                             S(curv_iss[j] * g.ss_dalpha * g.ss_dalpha), q_fss[j + 1],
                                             S(slope_fss[j] * g.ss_dalpha), S(curv_fss[j] * g.ss_dalpha * g.ss_dalpha),
                                             q_int[j + 1]);
  }
  g.alpha_dot_iss = p[kAlphaDotIss];
  g.alpha_dot_fss = p[kAlphaDotFss];
  Vec5<S> q_star_fss;
  q_star_fss << S(1), slope_fss[0], slope_fss[1], slope_fss[2], slope_fss[3];
  g.th_star_fss = sparse_times(m.T, q_star_fss);

  // DS: starts with the SS end velocity relabelled, ends with the SS start velocity.
  const Vec5<S> thd_ids = relabel_rates(Vec5<S>(g.th_star_fss * g.alpha_dot_fss));
  g.alpha_ids = g.th_ids[0];
  g.alpha_fds = g.th_fds[0];
  g.alpha_dot_ids = thd_ids[0];
  g.alpha_dot_fds = g.alpha_dot_iss;
  const S alpha_dot_ids_safe = away_from_zero(g.alpha_dot_ids, 1e-6);
  const S slope1_ids = (thd_ids[1] - thd_ids[0]) / alpha_dot_ids_safe;
  const S slope2_ids = (thd_ids[2] - thd_ids[1]) / alpha_dot_ids_safe;
  g.ds_dalpha = away_from_zero(S(g.alpha_fds - g.alpha_ids), 1e-6);
  const Vec5<S> q_ids = paper_from_chain(g.th_ids), q_fds = paper_from_chain(g.th_fds);
  if (!smooth) {
    g.ds_alpha = widen<6>(hermite(g.alpha_ids, S(g.alpha_dot_ids * g.T_ds), g.alpha_fds, S(g.alpha_dot_fds * g.T_ds)));
    g.ds_delta[0] =
        widen<6>(hermite(q_ids[1], S(slope1_ids * g.ds_dalpha), q_fds[1], S(p[kDelta1SlopeIss] * g.ds_dalpha)));
    g.ds_delta[1] =
        widen<6>(hermite(q_ids[2], S(slope2_ids * g.ds_dalpha), q_fds[2], S(p[kDelta2SlopeIss] * g.ds_dalpha)));
    return g;
  }
  // Smooth transitions: DS starts with the SS end accelerations relabelled and ends with the SS
  // start accelerations, α̈ at the SS ends by (14) (docs/method.md §14).
  for (int end = 0; end < 2; ++end) {
    S f, f_prime, mass_xg;
    ss_momentum_terms(m, ss_geometry(m, g, double(end)), f, f_prime, mass_xg);
    const S ad = end == 0 ? g.alpha_dot_iss : g.alpha_dot_fss;
    const S f_safe = away_from_zero(f, 1e-9);
    (end == 0 ? g.alpha_ddot_iss : g.alpha_ddot_fss) = -(m.gravity * mass_xg + f_prime * ad * ad) / f_safe;
  }
  auto ss_accelerations = [&](int end) {
    const SsGeometry<S> geo = ss_geometry(m, g, double(end));
    const S ad = end == 0 ? g.alpha_dot_iss : g.alpha_dot_fss;
    const S add = end == 0 ? g.alpha_ddot_iss : g.alpha_ddot_fss;
    return Vec5<S>(geo.th_star * add + geo.th_star2 * (ad * ad));
  };
  const Vec5<S> thdd_ids = relabel_rates(ss_accelerations(1));
  const Vec5<S> thdd_fds = ss_accelerations(0);
  // θ̈1 − θ̈0 = δ1' α̈ + δ1'' α̇², θ̈2 − θ̈1 = δ2' α̈ + δ2'' α̇² (in α), at each end
  const S ad_i2 = alpha_dot_ids_safe * alpha_dot_ids_safe;
  const S ad_f = away_from_zero(g.alpha_dot_fds, 1e-6);
  const S ad_f2 = ad_f * ad_f;
  const S curv1_ids = (thdd_ids[1] - thdd_ids[0] - slope1_ids * thdd_ids[0]) / ad_i2;
  const S curv2_ids = (thdd_ids[2] - thdd_ids[1] - slope2_ids * thdd_ids[0]) / ad_i2;
  const S curv1_fds = (thdd_fds[1] - thdd_fds[0] - p[kDelta1SlopeIss] * thdd_fds[0]) / ad_f2;
  const S curv2_fds = (thdd_fds[2] - thdd_fds[1] - p[kDelta2SlopeIss] * thdd_fds[0]) / ad_f2;
  const S T2 = g.T_ds * g.T_ds, u2 = g.ds_dalpha * g.ds_dalpha;
  g.ds_alpha = hermite5(g.alpha_ids, S(g.alpha_dot_ids * g.T_ds), S(thdd_ids[0] * T2), g.alpha_fds,
                        S(g.alpha_dot_fds * g.T_ds), S(thdd_fds[0] * T2));
  g.ds_delta[0] = hermite5(q_ids[1], S(slope1_ids * g.ds_dalpha), S(curv1_ids * u2), q_fds[1],
                           S(p[kDelta1SlopeIss] * g.ds_dalpha), S(curv1_fds * u2));
  g.ds_delta[1] = hermite5(q_ids[2], S(slope2_ids * g.ds_dalpha), S(curv2_ids * u2), q_fds[2],
                           S(p[kDelta2SlopeIss] * g.ds_dalpha), S(curv2_fds * u2));
  return g;
}

// SS geometry at s ∈ [0, 1] along α: θ(α), θ*, θ** and paper q (eq. 7–8). With θ̇ = θ* α̇ and
// θ̈ = θ* α̈ + θ** α̇², the generalized forces M θ̈ + C + G and M·a_G are affine in α̈ and α̇²; their
// coefficients depend on the node alone and are computed here, once per node (for the evaluator's
// dual numbers the dynamics would otherwise be most of the gradient's cost).
template <class S>
struct SsGeometry {
  S alpha;
  Vec5<S> q, th, th_star, th_star2;
  Vec5<S> inertia_star;          // M θ*
  Vec5<S> inertia_star2;         // M θ** + C(θ, θ*), C_i = Σ_j c_ij sin(θi − θj) θ*j²
  Vec5<S> b_cos;                 // b_i cos θi (G_i = g b_i cos θi, M·x_G = Σ b_i cos θi)
  Vec2<S> com_star, com_star2;   // M·a_G = com_star α̈ + com_star2 α̇²
  Vec2<S> swing_foot;            // position of foot 2
};

template <class S>
void ss_geometry(const ModelConstants& m, const GaitShape<S>& g, double s, SsGeometry<S>& out) {
  out.alpha = g.alpha_iss + s * g.ss_dalpha;
  Vec5<S> q_star, q_star2;
  out.q[0] = out.alpha;
  q_star[0] = S(1);
  q_star2[0] = S(0);
  const S inv = 1.0 / g.ss_dalpha;
  for (int j = 0; j < 4; ++j) {
    S v, d1, d2;
    g.ss_delta[j].eval_at(s, v, d1, d2);
    out.q[j + 1] = v;
    q_star[j + 1] = d1 * inv;
    q_star2[j + 1] = d2 * inv * inv;
  }
  out.th = sparse_times(m.T, out.q);
  for (int i = 0; i < 5; ++i) out.th[i] += m.offset[i];
  out.th_star = sparse_times(m.T, q_star);
  out.th_star2 = sparse_times(m.T, q_star2);

  const ChainTrig<S> t = chain_trig(out.th);
  const Mat5<S> M = mass_matrix(m, t);
  Vec5<S> star_sq;
  for (int j = 0; j < 5; ++j) star_sq[j] = out.th_star[j] * out.th_star[j];
  out.com_star = out.com_star2 = out.swing_foot = Vec2<S>::Zero();
  for (int i = 0; i < 5; ++i) {
    S a = val(M(i, i)) * out.th_star[i], b = val(M(i, i)) * out.th_star2[i];
    for (int j = 0; j < 5; ++j) {
      if (j == i) continue;
      add_product(a, M(i, j), out.th_star[j]);
      add_product(b, M(i, j), out.th_star2[j]);
      add_product(b, S(m.c(i, j) * t.sin_diff(i, j)), star_sq[j]);
    }
    out.inertia_star[i] = a;
    out.inertia_star2[i] = b;
    out.b_cos[i] = m.b[i] * t.cos[i];
    const S bs = m.b[i] * out.th_star[i];
    out.com_star += Vec2<S>(-bs * t.sin[i], bs * t.cos[i]);
    const S b2 = m.b[i] * out.th_star2[i], bq = m.b[i] * star_sq[i];
    out.com_star2 += Vec2<S>(-b2 * t.sin[i] - bq * t.cos[i], b2 * t.cos[i] - bq * t.sin[i]);
    out.swing_foot += Vec2<S>(m.rho[i] * t.cos[i], m.rho[i] * t.sin[i]);
  }
}

template <class S>
SsGeometry<S> ss_geometry(const ModelConstants& m, const GaitShape<S>& g, double s) {
  SsGeometry<S> out;
  ss_geometry(m, g, s, out);
  return out;
}

// f(α) = 1ᵀ M θ* (σ = f α̇), df/dα = 1ᵀ(M θ** + C(θ, θ*)) and M·x_G (eqs. 9–11): the terms
// Σ c_ij sin(θi − θj) θ*i θ*j of dM/dα θ* cancel in pairs (c symmetric, the sine odd).
template <class S>
void ss_momentum_terms(const ModelConstants& m, const SsGeometry<S>& geo, S& f, S& f_prime, S& mass_xg) {
  f = S(0);
  f_prime = S(0);
  mass_xg = S(0);
  for (int i = 0; i < 5; ++i) {
    f += geo.inertia_star[i];
    f_prime += geo.inertia_star2[i];
    mass_xg += geo.b_cos[i];
  }
}

// Friction law (2): motor torque = joint torque + Γs sign(ω) + Fv ω.
template <class S>
Vec4<S> friction_torque(const ModelConstants& m, const EvaluationSettings& settings, const Vec4<S>& omega) {
  using std::sqrt;
  Vec4<S> fr;
  const double eps = settings.friction_smoothing;
  for (int j = 0; j < 4; ++j) {
    S sgn;
    if (eps > 0) {
      sgn = omega[j] / sqrt(omega[j] * omega[j] + eps * eps);
    } else {
      sgn = S(val(omega[j]) > 0 ? 1.0 : (val(omega[j]) < 0 ? -1.0 : 0.0));
    }
    fr[j] = m.viscous[j] * omega[j];
    if (settings.coulomb_friction) fr[j] += m.coulomb[j] * sgn;
  }
  return fr;
}

// The mechanical state at one instant, in chain coordinates with foot 1 at the origin.
template <class S>
struct NodeState {
  Vec5<S> th, thd, thdd;
  Vec4<S> omega, tau_joint, tau_motor;
  Vec2<S> R1, R2;           // ground reactions on foot 1 (pinned) and foot 2
  Vec2<S> mass_acc_com;     // M·a_G
  S alpha_dot, alpha_ddot;
};

template <class S>
Vec2<S> mass_com_acceleration(const ModelConstants& m, const ChainTrig<S>& t, const Vec5<S>& thd, const Vec5<S>& thdd) {
  Vec2<S> a = Vec2<S>::Zero();
  for (int i = 0; i < 5; ++i) {
    const S tangential = m.b[i] * thdd[i], normal = m.b[i] * (thd[i] * thd[i]);
    a += Vec2<S>(-tangential * t.sin[i] - normal * t.cos[i], tangential * t.cos[i] - normal * t.sin[i]);
  }
  return a;
}

// SS torques by (25) and reaction by (6), given α̇ and α̈.
template <class S>
void ss_dynamics(const ModelConstants& m, const EvaluationSettings& settings, const SsGeometry<S>& geo,
                 const S& alpha_dot, const S& alpha_ddot, NodeState<S>& st) {
  st.alpha_dot = alpha_dot;
  st.alpha_ddot = alpha_ddot;
  st.th = geo.th;
  const S alpha_dot2 = alpha_dot * alpha_dot;
  st.thd = geo.th_star * alpha_dot;
  st.thdd = geo.th_star * alpha_ddot + geo.th_star2 * alpha_dot2;
  Vec5<S> generalized;  // M θ̈ + C + G
  for (int i = 0; i < 5; ++i)
    generalized[i] = geo.inertia_star[i] * alpha_ddot + geo.inertia_star2[i] * alpha_dot2 + m.gravity * geo.b_cos[i];
  st.tau_joint = sparse_times(m.P, generalized);
  st.omega = sparse_times(m.B, st.thd);
  st.tau_motor = st.tau_joint + friction_torque(m, settings, st.omega);
  st.mass_acc_com = geo.com_star * alpha_ddot + geo.com_star2 * alpha_dot2;
  st.R1 = st.mass_acc_com + Vec2<S>(S(0), S(m.mass * m.gravity));
  st.R2 = Vec2<S>::Zero();
}

// DS kinematics at time t ∈ [0, T_ds]: α(t) cubic, δ1(α), δ2(α) cubic, the rear leg by the closure.
template <class S>
void ds_kinematics(const ModelConstants& m, const Limits& limits, const GaitShape<S>& g, const S& t,
                   NodeState<S>& st, Vec5<S>& q, S& reach) {
  const double pi = std::numbers::pi;
  S a, a1, a2;
  g.ds_alpha.eval_at(S(t / g.T_ds), a, a1, a2);
  const S alpha = a, alpha_dot = a1 / g.T_ds, alpha_ddot = a2 / (g.T_ds * g.T_ds);
  const S u = (alpha - g.alpha_ids) / g.ds_dalpha;
  S d1[3], d2[3];
  g.ds_delta[0].eval_at(u, d1[0], d1[1], d1[2]);
  g.ds_delta[1].eval_at(u, d2[0], d2[1], d2[2]);
  const S inv = 1.0 / g.ds_dalpha;
  const S d1_dot = d1[1] * inv * alpha_dot;
  const S d1_ddot = d1[1] * inv * alpha_ddot + d1[2] * inv * inv * alpha_dot * alpha_dot;
  const S d2_dot = d2[1] * inv * alpha_dot;
  const S d2_ddot = d2[1] * inv * alpha_ddot + d2[2] * inv * inv * alpha_dot * alpha_dot;
  Vec5<S>& th = st.th;
  Vec5<S>& thd = st.thd;
  Vec5<S>& thdd = st.thdd;
  th[0] = alpha;
  th[1] = alpha + d1[0] + pi;
  th[2] = alpha + d1[0] + d2[0];
  thd[0] = alpha_dot;
  thd[1] = alpha_dot + d1_dot;
  thd[2] = alpha_dot + d1_dot + d2_dot;
  thdd[0] = alpha_ddot;
  thdd[1] = alpha_ddot + d1_ddot;
  thdd[2] = alpha_ddot + d1_ddot + d2_ddot;
  const Vec2<S> hip = m.tibia * unit(th[0]) + m.femur * unit(th[1]);
  const Vec2<S> v_hip = m.tibia * thd[0] * unit_perp(th[0]) + m.femur * thd[1] * unit_perp(th[1]);
  const Vec2<S> a_hip = m.tibia * (thdd[0] * unit_perp(th[0]) - thd[0] * thd[0] * unit(th[0])) +
                        m.femur * (thdd[1] * unit_perp(th[1]) - thd[1] * thd[1] * unit(th[1]));
  const LegAngles<S> leg = solve_leg(hip, Vec2<S>(-g.d, S(0)), m.femur, m.tibia, limits.leg_reach_margin);
  reach = leg.reach;
  th[3] = leg.femur;
  th[4] = leg.tibia;
  // rear foot velocity and acceleration zero: [l_f u⊥4, l_t u⊥5] [θ̇4, θ̇5]ᵀ = rhs
  const Vec2<S> c4 = m.femur * unit_perp(th[3]);
  const Vec2<S> c5 = m.tibia * unit_perp(th[4]);
  const S det = away_from_zero(S(c4[0] * c5[1] - c5[0] * c4[1]), 1e-9);
  const Vec2<S> r1 = -v_hip;
  thd[3] = (r1[0] * c5[1] - c5[0] * r1[1]) / det;
  thd[4] = (c4[0] * r1[1] - r1[0] * c4[1]) / det;
  const Vec2<S> r2 = -a_hip + m.femur * thd[3] * thd[3] * unit(th[3]) + m.tibia * thd[4] * thd[4] * unit(th[4]);
  thdd[3] = (r2[0] * c5[1] - c5[0] * r2[1]) / det;
  thdd[4] = (c4[0] * r2[1] - r2[0] * c4[1]) / det;
  st.alpha_dot = alpha_dot;
  st.alpha_ddot = alpha_ddot;
  q = paper_from_chain(th);
}

// DS torques and reactions: R2y from (26), R1 from (6), R2x by the allocation (27)–(30).
// Returns false when no R2x satisfies both friction cones (the midpoint is used then).
template <class S>
bool ds_dynamics(const ModelConstants& m, const Limits& limits, const EvaluationSettings& settings, const S& d,
                 NodeState<S>& st) {
  const ChainTrig<S> trig = chain_trig(st.th);
  const Vec5<S> generalized = mass_matrix(m, trig) * st.thdd + bias_forces(m, trig, st.thd);
  const Mat25<S> J2 = chain_jacobian(m.rho, trig);
  S moment = S(0);
  for (int i = 0; i < 5; ++i) moment += generalized[i];
  // Moment about foot 1 (26): 1ᵀ(Mθ̈ + C + G) = 1ᵀJ2ᵀR2 = (−y2, x2)·R2 = −d R2y, foot 2 at (−d, 0).
  const S R2y = -moment / d;
  st.omega = sparse_times(m.B, st.thd);
  const Vec4<S> fr = friction_torque(m, settings, st.omega);
  const Vec4<S> J = sparse_times(m.P, Vec5<S>(generalized - J2.row(1).transpose() * R2y)) + fr;
  const Vec4<S> K = sparse_times(m.P, Vec5<S>(J2.row(0).transpose()));
  st.mass_acc_com = mass_com_acceleration(m, trig, st.thd, st.thdd);
  const S R1y = st.mass_acc_com[1] + m.mass * m.gravity - R2y;
  const double mu = limits.friction_coefficient;
  S lo = -mu * R2y, hi = mu * R2y;
  const S lo1 = st.mass_acc_com[0] - mu * R1y, hi1 = st.mass_acc_com[0] + mu * R1y;
  if (val(lo1) > val(lo)) lo = lo1;
  if (val(hi1) < val(hi)) hi = hi1;
  S R2x;
  bool admissible = val(lo) <= val(hi);
  if (admissible) {
    R2x = K.dot(J) / away_from_zero(K.dot(K), 1e-12);  // (29)
    if (val(R2x) < val(lo)) R2x = lo;
    if (val(R2x) > val(hi)) R2x = hi;
  } else {
    R2x = 0.5 * (lo + hi);
  }
  st.tau_motor = J - K * R2x;  // (28)
  st.tau_joint = st.tau_motor - fr;
  st.R2 = Vec2<S>(R2x, R2y);
  st.R1 = Vec2<S>(st.mass_acc_com[0] - R2x, R1y);
  return admissible;
}

}  // namespace gaitsynth::detail
