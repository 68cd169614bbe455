#include "engine/virtual_constraints.hpp"

#include <cmath>
#include <numbers>

#include "engine/support_phases.hpp"
#include "engine/trajectory.hpp"

namespace gaitsynth {

namespace {

constexpr double kPi = std::numbers::pi;

double binomial(int n, int k) {
  double r = 1;
  for (int i = 1; i <= k; ++i) r = r * (n - k + i) / i;
  return r;
}

template <int N>
std::vector<double> coefficients_of(const detail::Poly<double, N>& p, size_t size) {
  // the first `size`: the paper's degrees (SS quartics, DS cubics, the rest zeros) unless smooth
  // transitions raised them (docs/method.md §14)
  return std::vector<double>(p.c.begin(), p.c.begin() + std::min<size_t>(size, N));
}

// y = a + b·δ for each coefficient (the constant also gets `offset`).
std::vector<double> affine(const std::vector<double>& c, double sign, double offset) {
  std::vector<double> out(c.size());
  for (size_t k = 0; k < c.size(); ++k) out[k] = sign * c[k];
  out[0] += offset;
  return out;
}

}  // namespace

std::vector<double> PhasePolynomial::alpha_coefficients() const {
  const double inv = 1.0 / (alpha_end - alpha_start);
  std::vector<double> a(s_coefficients.size());
  double scale = 1;
  for (size_t k = 0; k < a.size(); ++k, scale *= inv) a[k] = s_coefficients[k] * scale;
  return a;
}

std::vector<double> PhasePolynomial::bezier() const {
  // Bernstein coefficients of a polynomial of degree n: b_i = Σ_{k ≤ i} C(i,k)/C(n,k) c_k.
  const int n = static_cast<int>(s_coefficients.size()) - 1;
  std::vector<double> b(n + 1, 0.0);
  for (int i = 0; i <= n; ++i)
    for (int k = 0; k <= i; ++k) b[i] += binomial(i, k) / binomial(n, k) * s_coefficients[k];
  return b;
}

void PhasePolynomial::eval(double alpha, double& y, double& dy, double& ddy) const {
  const double span = alpha_end - alpha_start;
  const double s = (alpha - alpha_start) / span;
  y = 0, dy = 0, ddy = 0;
  for (int k = static_cast<int>(s_coefficients.size()) - 1; k >= 0; --k) {
    ddy = ddy * s + 2.0 * dy;
    dy = dy * s + y;
    y = y * s + s_coefficients[k];
  }
  dy /= span;
  ddy /= span * span;
}

void ds_rear_leg(const ModelConstants& m, double step_length, double alpha, double knee1, double hip1,
                 double& hip2, double& knee2) {
  // θ1 = α, θ2 = θ1 − knee1, θ3 = θ2 − hip1 (engine/model.hpp), the rear foot at (−d, 0).
  const double th1 = alpha, th2 = th1 - knee1, th3 = th2 - hip1;
  const Vec2<double> hip = m.tibia * unit(th1) + m.femur * unit(th2);
  const detail::LegAngles<double> leg = detail::solve_leg(hip, Vec2<double>(-step_length, 0.0), m.femur, m.tibia, 0.0);
  hip2 = wrap_angle(leg.femur - th3 + kPi);
  knee2 = wrap_angle(leg.tibia - leg.femur);
}

VirtualConstraints virtual_constraints(const GaitEvaluator& ev, const Parameters& p, double table_dt) {
  const ModelConstants& m = ev.model();
  const detail::GaitShape<double> g = detail::build_shape<double>(m, ev.limits(), p, ev.settings().transitions == Transitions::kSmooth);
  VirtualConstraints vc;
  vc.step_length = g.d;
  vc.femur_length = m.femur;
  vc.tibia_length = m.tibia;
  vc.speed = ev.settings().speed;
  vc.ss_alpha_start = g.alpha_iss;
  vc.ss_alpha_end = g.alpha_fss;
  vc.ss_alpha_dot_start = g.alpha_dot_iss;
  vc.ss_alpha_dot_end = g.alpha_dot_fss;
  const size_t ss_size = g.smooth ? 7 : 5, ds_size = g.smooth ? 6 : 4;
  // δ1..δ4 → knee1, hip1, hip2, knee2
  const std::vector<double> d1 = coefficients_of(g.ss_delta[0], ss_size), d2 = coefficients_of(g.ss_delta[1], ss_size),
                            d3 = coefficients_of(g.ss_delta[2], ss_size), d4 = coefficients_of(g.ss_delta[3], ss_size);
  std::vector<double> d3_minus_d2(d3.size());
  for (size_t k = 0; k < d3.size(); ++k) d3_minus_d2[k] = d3[k] - d2[k];
  const std::vector<double> ss_out[4] = {affine(d1, -1, -kPi), affine(d2, -1, -kPi), affine(d3_minus_d2, 1, -kPi),
                                         affine(d4, -1, -kPi)};
  for (int j = 0; j < 4; ++j) {
    vc.ss[j].s_coefficients = ss_out[j];
    vc.ss[j].alpha_start = g.alpha_iss;
    vc.ss[j].alpha_end = g.alpha_fss;
  }
  vc.ds_alpha_start = g.alpha_ids;
  vc.ds_alpha_end = g.alpha_fds;
  vc.ds_alpha_dot_start = g.alpha_dot_ids;
  vc.ds_alpha_dot_end = g.alpha_dot_fds;
  vc.ds[0].s_coefficients = affine(coefficients_of(g.ds_delta[0], ds_size), -1, -kPi);
  vc.ds[1].s_coefficients = affine(coefficients_of(g.ds_delta[1], ds_size), -1, -kPi);
  for (auto& poly : vc.ds) {
    poly.alpha_start = g.alpha_ids;
    poly.alpha_end = g.alpha_fds;
  }
  vc.ds_alpha_of_time = coefficients_of(g.ds_alpha, ds_size);

  // Tables from one sampled half step: SS on leg a, then DS with leg b in front (leg 1).
  const Trajectory traj = sample_trajectory(ev, p, 1, table_dt);
  vc.ss_duration = traj.ss_duration;
  vc.ds_duration = traj.ds_duration;
  for (const TrajectorySample& s : traj.samples) {
    const bool ss = s.support != Support::kDouble;
    // joint slots of leg 1 in the sample (the documents' order a_hip, a_knee, b_hip, b_knee)
    const int knee1 = ss ? kKneeA : kKneeB, hip1 = ss ? kHipA : kHipB;
    const int hip2 = ss ? kHipB : kHipA, knee2 = ss ? kKneeB : kKneeA;
    PhaseTableRow row;
    row.t = ss ? s.t : s.t - traj.ss_duration;
    row.alpha = s.q[0];
    // α̇ = θ̇1, the stance (front) tibia's angular velocity
    row.alpha_dot = s.angular_velocities[ss ? kTibiaA : kTibiaB];
    row.motor_torque = {s.motor_torques[knee1], s.motor_torques[hip1], s.motor_torques[hip2], s.motor_torques[knee2]};
    const Eigen::Vector2d r1 = ss ? s.reaction_a : s.reaction_b, r2 = ss ? s.reaction_b : s.reaction_a;
    row.reaction1 = {r1[0], r1[1]};
    row.reaction2 = {r2[0], r2[1]};
    (ss ? vc.ss_table : vc.ds_table).push_back(row);
  }
  return vc;
}

}  // namespace gaitsynth
