#include "engine/trajectory.hpp"

#include <cmath>
#include <stdexcept>

#include "engine/chebyshev.hpp"
#include "engine/root_finding.hpp"
#include "engine/support_phases.hpp"

namespace gaitsynth {

namespace {

using detail::NodeState;

// SS as a function of time: Φ and t(α) as Chebyshev series over the SS interval.
class SingleSupportClock {
 public:
  SingleSupportClock(const GaitEvaluator& ev, const detail::GaitShape<double>& g, int intervals)
      : ev_(ev), g_(g), rule_owner_(ChebyshevRule::shared(intervals)), rule_(*rule_owner_) {
    const ModelConstants& m = ev.model();
    const int n = rule_.nodes();
    half_ = -0.5 * g.ss_dalpha;
    Eigen::VectorXd integrand(n), inv_rate(n);
    std::vector<double> f(n), mxg(n), fp(n);
    for (int k = 0; k < n; ++k) {
      const auto geo = detail::ss_geometry(m, g, 0.5 * (1.0 - rule_.x()[k]));
      detail::ss_momentum_terms(m, geo, f[k], fp[k], mxg[k]);
      integrand[k] = mxg[k] * f[k];
    }
    sigma_iss2_ = std::pow(f[0] * g.alpha_dot_iss, 2);
    phi_integral_ = chebyshev_integral(rule_.to_coefficients() * integrand);
    for (int k = 0; k < n; ++k) inv_rate[k] = 1.0 / alpha_dot_from(f[k], rule_.x()[k]);
    time_integral_ = chebyshev_integral(rule_.to_coefficients() * inv_rate);
    duration_ = time_at(-1.0);
  }

  double duration() const { return duration_; }
  double time_at(double x) const { return half_ * chebyshev_series(time_integral_, x); }

  // Chebyshev coordinate of time t (t(x) decreases with x, from duration at x = -1 to 0 at x = 1);
  // a time outside the phase by rounding maps to its nearer end.
  double x_at(double t) const {
    const double f_start = time_at(-1.0) - t, f_end = time_at(1.0) - t;
    if (f_start <= 0) return -1.0;
    if (f_end >= 0) return 1.0;
    return find_root([&](double x) { return time_at(x) - t; }, -1.0, f_start, 1.0, f_end, 1e-15);
  }

  void state_at(double x, NodeState<double>& st, Eigen::Matrix<double, 5, 1>& q) const {
    const ModelConstants& m = ev_.model();
    const auto geo = detail::ss_geometry(m, g_, 0.5 * (1.0 - x));
    double f, fp, mxg;
    detail::ss_momentum_terms(m, geo, f, fp, mxg);
    const double alpha_dot = alpha_dot_from(f, x);
    const double alpha_ddot = -(m.gravity * mxg + fp * alpha_dot * alpha_dot) / f;  // (14)
    detail::ss_dynamics(m, ev_.settings(), geo, alpha_dot, alpha_ddot, st);
    q = geo.q;
  }

 private:
  double alpha_dot_from(double f, double x) const {  // (13)
    const double phi = -2.0 * ev_.model().gravity * half_ * chebyshev_series(phi_integral_, x);
    return -std::sqrt(std::max(phi + sigma_iss2_, 0.0)) / f;
  }

  const GaitEvaluator& ev_;
  const detail::GaitShape<double>& g_;
  std::shared_ptr<const ChebyshevRule> rule_owner_;
  const ChebyshevRule& rule_;  // *rule_owner_
  double half_ = 0, sigma_iss2_ = 0, duration_ = 0;
  Eigen::VectorXd phi_integral_, time_integral_;
};

// Offsets of the samples inside one phase: every dt from 0, then the phase's end itself.
std::vector<double> phase_times(double duration, double dt) {
  std::vector<double> t;
  for (int i = 0;; ++i) {
    const double ti = i * dt;
    if (ti >= duration - 1e-9 * std::max(1.0, duration)) break;
    t.push_back(ti);
  }
  t.push_back(duration);
  return t;
}

// The instants where the phases meet, computed once: boundary 2k starts half step k's SS,
// boundary 2k+1 its DS. Every sample time is taken from these (start + offset, capped below the
// next boundary, the phase's last sample the next boundary itself), so time never decreases and a
// phase boundary is the same double in both phases, however far the trajectory runs.
std::vector<double> phase_boundaries(int half_steps, double ss_duration, double ds_duration) {
  std::vector<double> b(2 * static_cast<std::size_t>(half_steps) + 1);
  const double period = ss_duration + ds_duration;
  for (int k = 0; k <= half_steps; ++k) b[2 * k] = k * period;
  for (int k = 0; k < half_steps; ++k) b[2 * k + 1] = std::min(b[2 * k] + ss_duration, b[2 * k + 2]);
  return b;
}

// Time of the sample at `offset` in the phase [start, end], `offset == duration` for its last one.
double sample_time(double start, double end, double offset, bool last) {
  return last ? end : std::min(start + offset, end);
}

// Chain state → world-frame sample with legs named a and b.
TrajectorySample to_sample(const ModelConstants& m, const NodeState<double>& st, const Eigen::Matrix<double, 5, 1>& q,
                           bool leg1_is_a, double origin_x, double t) {
  const double pi = std::numbers::pi;
  TrajectorySample s;
  s.t = t;
  s.q = q;
  const Eigen::Vector2d origin(origin_x, 0.0);
  const Points<double> pts = points(m, st.th);
  Eigen::Matrix<double, 5, 1> r_hip;
  r_hip << m.tibia, m.femur, 0, 0, 0;
  const Mat25<double> J_hip = chain_jacobian(r_hip, st.th);
  s.hip = origin + pts.hip;
  s.hip_velocity = J_hip * st.thd;
  s.hip_acceleration = J_hip * st.thdd + chain_bias(r_hip, st.th, st.thd);
  s.torso_top = origin + pts.torso_top;
  s.com = origin + pts.com;
  const Eigen::Vector2d knee1 = origin + pts.stance_knee, knee2 = origin + pts.swing_knee;
  const Eigen::Vector2d foot1 = origin, foot2 = origin + pts.swing_foot;
  s.knee_a = leg1_is_a ? knee1 : knee2;
  s.knee_b = leg1_is_a ? knee2 : knee1;
  s.foot_a = leg1_is_a ? foot1 : foot2;
  s.foot_b = leg1_is_a ? foot2 : foot1;
  s.reaction_a = leg1_is_a ? st.R1 : st.R2;
  s.reaction_b = leg1_is_a ? st.R2 : st.R1;
  // link directions of docs/method.md §2: tibia knee→foot, femur hip→knee
  const double a1[5] = {st.th[2], st.th[1] + pi, st.th[3], st.th[0] + pi, st.th[4]};  // torso, f1, f2, t1, t2
  const double w1[5] = {st.thd[2], st.thd[1], st.thd[3], st.thd[0], st.thd[4]};
  const double e1[5] = {st.thdd[2], st.thdd[1], st.thdd[3], st.thdd[0], st.thdd[4]};
  const int femur1 = leg1_is_a ? kFemurA : kFemurB, femur2 = leg1_is_a ? kFemurB : kFemurA;
  const int tibia1 = leg1_is_a ? kTibiaA : kTibiaB, tibia2 = leg1_is_a ? kTibiaB : kTibiaA;
  const int slot[5] = {kTorso, femur1, femur2, tibia1, tibia2};
  for (int i = 0; i < 5; ++i) {
    s.angles[slot[i]] = detail::wrap(a1[i]);
    s.angular_velocities[slot[i]] = w1[i];
    s.angular_accelerations[slot[i]] = e1[i];
  }
  const Vec4<double> ja = joint_angles<double>(st.th);
  // joint order in the engine: leg1 knee, leg1 hip, leg2 hip, leg2 knee
  const int hip1 = leg1_is_a ? kHipA : kHipB, knee1j = leg1_is_a ? kKneeA : kKneeB;
  const int hip2 = leg1_is_a ? kHipB : kHipA, knee2j = leg1_is_a ? kKneeB : kKneeA;
  const int jslot[4] = {knee1j, hip1, hip2, knee2j};
  for (int j = 0; j < 4; ++j) {
    s.joint_angles[jslot[j]] = ja[j];
    s.joint_rates[jslot[j]] = st.omega[j];
    s.motor_torques[jslot[j]] = st.tau_motor[j];
    s.joint_torques[jslot[j]] = st.tau_joint[j];
  }
  return s;
}

}  // namespace

Trajectory sample_trajectory(const GaitEvaluator& ev, const Parameters& p, int half_steps, double dt) {
  if (half_steps < 1) throw std::invalid_argument("half_steps must be at least 1");
  if (!(dt > 0)) throw std::invalid_argument("dt must be positive");
  const ModelConstants& m = ev.model();
  Evaluation e = ev.make_evaluation();
  ev.evaluate(p, e);
  if (!e.defined) throw std::invalid_argument("the gait is undefined at these parameters (a level 0-4 constraint fails)");

  const detail::GaitShape<double> g = detail::build_shape<double>(m, ev.limits(), p, ev.settings().transitions == Transitions::kSmooth);
  const SingleSupportClock clock(ev, g, std::max(64, 2 * ev.settings().ss_intervals));
  Trajectory traj;
  traj.speed = ev.settings().speed;
  traj.step_length = g.d;
  traj.ss_duration = clock.duration();
  traj.ds_duration = g.T_ds;
  traj.criterion = e.criterion;
  traj.half_steps = half_steps;
  traj.limits = ev.limits();
  const std::vector<double> ss_times = phase_times(clock.duration(), dt);
  const std::vector<double> ds_times = phase_times(g.T_ds, dt);

  const std::vector<double> boundary = phase_boundaries(half_steps, clock.duration(), g.T_ds);

  NodeState<double> st;
  Eigen::Matrix<double, 5, 1> q;
  for (int k = 0; k < half_steps; ++k) {
    const bool stance_is_a = (k % 2 == 0);
    const double x0 = k * g.d;
    const double ss_start = boundary[2 * k], ds_start = boundary[2 * k + 1], next_start = boundary[2 * k + 2];
    for (std::size_t i = 0; i < ss_times.size(); ++i) {
      const double t = ss_times[i];
      const double x = (t <= 0) ? 1.0 : (t >= clock.duration() ? -1.0 : clock.x_at(t));
      clock.state_at(x, st, q);
      TrajectorySample s = to_sample(m, st, q, stance_is_a, x0,
                                     sample_time(ss_start, ds_start, t, i + 1 == ss_times.size()));
      s.support = stance_is_a ? Support::kLegA : Support::kLegB;
      s.half_step = k;
      traj.samples.push_back(s);
    }
    for (std::size_t i = 0; i < ds_times.size(); ++i) {
      const double t = ds_times[i];
      double reach;
      detail::ds_kinematics(m, ev.limits(), g, t, st, q, reach);
      detail::ds_dynamics(m, ev.limits(), ev.settings(), g.d, st);
      // DS: leg 1 is the front leg, the SS swing leg, its foot at x0 + d
      TrajectorySample s = to_sample(m, st, q, !stance_is_a, x0 + g.d,
                                     sample_time(ds_start, next_start, t, i + 1 == ds_times.size()));
      s.support = Support::kDouble;
      s.half_step = k;
      traj.samples.push_back(s);
    }
  }
  return traj;
}

}  // namespace gaitsynth
