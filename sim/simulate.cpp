#include "sim/simulate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <numbers>
#include <stdexcept>

#include <mujoco/mujoco.h>

namespace gaitsynth::sim {

namespace {

constexpr double kPi = std::numbers::pi;

// MuJoCo's default error handler exits the process: turn errors into exceptions, and keep its
// warnings out of stderr (they are read from mjData::warning instead).
void install_mujoco_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = [](const char* message) { throw std::runtime_error(std::string("MuJoCo: ") + message); };
    mju_user_warning = [](const char*) {};
  });
}

// The plan along a phase (α̇, motor torques, reactions), interpolated linearly in α (SS, α
// decreasing) or in time (DS); held at the ends.
PhaseTableRow interpolate(const std::vector<PhaseTableRow>& rows, double key, bool by_alpha) {
  auto k = [by_alpha](const PhaseTableRow& r) { return by_alpha ? -r.alpha : r.t; };  // increasing
  const double x = by_alpha ? -key : key;
  if (x <= k(rows.front())) return rows.front();
  if (x >= k(rows.back())) return rows.back();
  const auto it = std::upper_bound(rows.begin(), rows.end(), x, [&](double v, const PhaseTableRow& r) { return v < k(r); });
  const PhaseTableRow& b = *it;
  const PhaseTableRow& a = *(it - 1);
  const double w = (x - k(a)) / (k(b) - k(a));
  auto mix = [w](double u, double v) { return u + w * (v - u); };
  PhaseTableRow out;
  out.t = mix(a.t, b.t);
  out.alpha = mix(a.alpha, b.alpha);
  out.alpha_dot = mix(a.alpha_dot, b.alpha_dot);
  for (int j = 0; j < 4; ++j) out.motor_torque[j] = mix(a.motor_torque[j], b.motor_torque[j]);
  for (int i = 0; i < 2; ++i) {
    out.reaction1[i] = mix(a.reaction1[i], b.reaction1[i]);
    out.reaction2[i] = mix(a.reaction2[i], b.reaction2[i]);
  }
  return out;
}

// qpos slots of the engine's joint order (knee1, hip1, hip2, knee2) for leg 1 = a or b.
std::array<int, 4> joint_slots(bool leg1_is_a) {
  return leg1_is_a ? std::array<int, 4>{kKneeA, kHipA, kHipB, kKneeB} : std::array<int, 4>{kKneeB, kHipB, kHipA, kKneeA};
}

}  // namespace

double zero_dynamics_alpha_dot(const ModelConstants& m, const VirtualConstraints& vc, const Vec5d& th,
                               const Vec5d& thd) {
  Eigen::Matrix<double, 5, 5> A = Eigen::Matrix<double, 5, 5>::Zero();
  Vec5d rhs = Vec5d::Zero();
  A(0, 0) = 1;
  rhs[0] = 1;
  for (int j = 0; j < 4; ++j) {
    double y, dy, ddy;
    vc.ss[j].eval(th[0], y, dy, ddy);
    A.row(1 + j) = m.B.row(j);
    rhs[1 + j] = dy;
  }
  const Vec5d th_star = A.partialPivLu().solve(rhs);  // θ̇ per unit α̇ on the surface
  const Mat5<double> M = mass_matrix(m, th);
  return (M * thd).sum() / (M * th_star).sum();
}

double double_support_duration(const VirtualConstraints& vc, double alpha0, double alpha_dot0) {
  const double T = vc.ds_duration;
  // the plan's α̈ at both ends: α = Σ c_k τ^k, τ = t / T
  const std::vector<double>& c = vc.ds_alpha_of_time;
  double plan0 = 0, plan1 = 0;
  for (size_t k = 2; k < c.size(); ++k) plan1 += k * (k - 1) * c[k] / (T * T);
  if (c.size() > 2) plan0 = 2 * c[2] / (T * T);
  const double delta = vc.ds_alpha_end - alpha0, v0 = alpha_dot0, v1 = vc.ds_alpha_dot_end;
  double best = T, best_cost = 1e300;
  for (int k = 0; k <= 750; ++k) {
    const double t = T * (0.5 + 0.002 * k);  // from half to twice the plan's
    const double acc0 = 6 * delta / (t * t) - (4 * v0 + 2 * v1) / t;
    const double acc1 = -6 * delta / (t * t) + (2 * v0 + 4 * v1) / t;
    const double cost = (acc0 - plan0) * (acc0 - plan0) + (acc1 - plan1) * (acc1 - plan1);
    if (cost < best_cost) best_cost = cost, best = t;
  }
  return best;
}

SimulationReport simulate(const io::StoredGait& gait, const SimulationSettings& settings,
                          const SimulationProgress& progress) {
  validate(settings);
  install_mujoco_handlers();
  const Robot& robot = gait.request.robot;
  const Limits& limits = gait.request.limits;
  // The references are exact polynomials; only the α̇ and torque tables come from the quadrature,
  // spectrally accurate on a coarser grid than the verification one (and much cheaper to build).
  EvaluationSettings evaluation_settings = verification_settings(gait.request);
  evaluation_settings.ss_intervals = 32;
  evaluation_settings.ds_intervals = 16;
  const GaitEvaluator evaluator(robot, limits, evaluation_settings);
  Evaluation evaluation = evaluator.make_evaluation();
  evaluator.evaluate(gait.result.parameters, evaluation);
  if (!evaluation.defined) throw io::DocumentError("result.parameters", "the gait is undefined (a level 0-4 constraint fails)");
  const VirtualConstraints vc =
      virtual_constraints(evaluator, gait.result.parameters, settings.open_loop ? settings.timestep : 0.002);
  const ModelConstants& nominal = evaluator.model();  // the controller's model: the planned robot
  // [α; joint angles] = G θ + const, G constant (the joint angles are differences of link angles)
  Eigen::Matrix<double, 5, 5> outputs;
  outputs.row(0) = Vec5d::Unit(0).transpose();
  outputs.bottomRows<4>() = nominal.B;
  const Eigen::Matrix<double, 5, 5> outputs_inverse = outputs.inverse();

  MjcfOptions options;
  options.timestep = settings.timestep;
  const ModelPtr model_ptr = load_mjcf(robot_mjcf(robot, limits, options, settings.plant));
  const DataPtr data_ptr = make_data(model_ptr.get());
  mjModel* m = model_ptr.get();
  mjData* d = data_ptr.get();
  const int torso_body = mj_name2id(m, mjOBJ_BODY, "torso");
  const int foot_geom[2] = {mj_name2id(m, mjOBJ_GEOM, "a_foot"), mj_name2id(m, mjOBJ_GEOM, "b_foot")};

  // initial state: the gait's SS start on leg a, foot a at x = 0
  {
    const Trajectory start = sample_trajectory(evaluator, gait.result.parameters, 1, 1.0);
    const TrajectorySample& s0 = start.samples.front();
    Vec5d th, thd;
    th << s0.angles[kTibiaA] + kPi, s0.angles[kFemurA] + kPi, s0.angles[kTorso], s0.angles[kFemurB], s0.angles[kTibiaB];
    thd << s0.angular_velocities[kTibiaA], s0.angular_velocities[kFemurA], s0.angular_velocities[kTorso],
        s0.angular_velocities[kFemurB], s0.angular_velocities[kTibiaB];
    // SS velocities are θ* α̇: scaling them keeps the stance foot pinned and the swing foot at rest
    thd *= (vc.ss_alpha_dot_start + settings.initial_alpha_dot_error) / vc.ss_alpha_dot_start;
    Vec7 qpos, qvel;
    planar_from_chain(nominal, th, thd, true, Eigen::Vector2d::Zero(), qpos, qvel);
    for (int i = 0; i < kCoordinates; ++i) d->qpos[i] = qpos[i], d->qvel[i] = qvel[i];
    mj_forward(m, d);
  }

  SimulationReport report;
  report.half_steps_requested = settings.half_steps;
  report.planned_speed = vc.step_length / (vc.ss_duration + vc.ds_duration);
  report.planned_step_length = vc.step_length;
  report.planned_alpha_dot = vc.ss_alpha_dot_start;
  report.planned_criterion = gait.result.criterion > 0 ? gait.result.criterion : evaluation.criterion;
  report.min_normal_force = 1e300;

  // hybrid state
  bool in_ss = true;
  bool leg1_is_a = true;  // stance leg in SS, front leg in DS
  double phase_start = 0;
  double ds_alpha0 = 0, ds_alpha_dot0 = 0, ds_step = vc.step_length;
  double ds_T = vc.ds_duration;  // this double support's duration
  double ds_target_bias = 0;     // rad/s added to the DS end velocity (speed regulation)
  std::array<double, 2> ds_offset{}, ds_offset_rate{};  // front knee, front hip at touch-down
  std::array<double, 2> foot_anchor{0.0, 0.0};  // x of each foot where it last landed
  foot_anchor[1] = d->geom_xpos[3 * foot_geom[1]];
  report.poincare.push_back(vc.ss_alpha_dot_start + settings.initial_alpha_dot_error);
  {
    Vec7 q0, v0;
    for (int i = 0; i < kCoordinates; ++i) q0[i] = d->qpos[i], v0[i] = d->qvel[i];
    Vec5d th0, thd0;
    chain_from_planar(q0, v0, true, th0, thd0);
    report.poincare_zero_dynamics.push_back(zero_dynamics_alpha_dot(nominal, vc, th0, thd0));
  }
  const double x_start = d->qpos[kRootX];
  double x_last_complete = x_start, t_last_complete = 0, effort_last_complete = 0;
  double effort = 0, error_sq = 0;
  long error_count = 0, saturated_steps = 0, control_steps = 0;
  std::vector<double> step_lengths;
  double next_sample = 0, next_progress = 0.1;
  const double ss_span = vc.ss_alpha_end - vc.ss_alpha_start;
  const double dt = settings.timestep;

  auto fall = [&](const char* reason, const std::string& detail) {
    report.fell = true;
    report.fall_reason = reason;
    report.fall_detail = detail;
    report.fall_time = d->time;
  };

  Vec7 qpos, qvel;
  Vec5d th, thd;
  std::array<double, 4> reference{}, tau{};
  const long max_steps = static_cast<long>(std::ceil(settings.max_time / dt));
  for (long step = 0; step < max_steps; ++step) {
    mj_step1(m, d);  // positions, velocities, contacts of the current state
    const double t = d->time;
    for (int i = 0; i < kCoordinates; ++i) qpos[i] = d->qpos[i], qvel[i] = d->qvel[i];
    chain_from_planar(qpos, qvel, leg1_is_a, th, thd);
    double alpha = th[0], alpha_dot = thd[0];

    // touch-down: the swing foot in MuJoCo's contact list after half the single support
    if (in_ss && !settings.open_loop) {
      const int swing = leg1_is_a ? 1 : 0;
      bool touching = false;
      for (int c = 0; c < d->ncon; ++c)
        if (d->contact[c].geom1 == foot_geom[swing] || d->contact[c].geom2 == foot_geom[swing]) touching = true;
      const double s = (alpha - vc.ss_alpha_start) / ss_span;
      if (touching && s > 0.5) {
        const double x_front = d->geom_xpos[3 * foot_geom[swing]];
        const double x_rear = d->geom_xpos[3 * foot_geom[1 - swing]];
        ds_step = x_front - x_rear;
        step_lengths.push_back(ds_step);
        foot_anchor[swing] = x_front;
        in_ss = false;
        leg1_is_a = !leg1_is_a;
        phase_start = t;
        chain_from_planar(qpos, qvel, leg1_is_a, th, thd);
        alpha = th[0], alpha_dot = thd[0];
        ds_alpha0 = alpha;
        ds_alpha_dot0 = alpha_dot;
        ds_T = settings.adapt_ds_duration ? double_support_duration(vc, alpha, alpha_dot) : vc.ds_duration;
        // the front leg's departure from the gait at touch-down, removed along DS (below)
        const std::array<int, 4> front = joint_slots(leg1_is_a);
        for (int k = 0; k < 2; ++k) {
          double y, dy, ddy;
          vc.ds[k].eval(alpha, y, dy, ddy);
          const int slot_k = front[k == 0 ? kVcKnee1 : kVcHip1];
          ds_offset[k] = std::remainder(qpos[slot_k] - y, 2 * kPi);
          ds_offset_rate[k] = qvel[slot_k] - dy * alpha_dot;
        }
      }
    } else if (!in_ss && t - phase_start >= ds_T - 0.5 * dt) {
      // lift-off: the half step is complete
      const double half_step_speed = (d->qpos[kRootX] - x_last_complete) / std::max(t - t_last_complete, 1e-9);
      in_ss = true;
      phase_start = t;
      ++report.half_steps_completed;
      report.poincare.push_back(alpha_dot);
      report.poincare_zero_dynamics.push_back(zero_dynamics_alpha_dot(nominal, vc, th, thd));
      x_last_complete = d->qpos[kRootX];
      t_last_complete = t;
      effort_last_complete = effort;
      // event-based speed regulation: the next DS aims at a lift-off α̇ lowered in proportion to the
      // speed error of the half step just walked (integral action on the step-to-step map)
      ds_target_bias += settings.speed_regulation_gain * (half_step_speed - report.planned_speed) /
                        report.planned_speed * std::abs(vc.ss_alpha_dot_start);
      ds_target_bias = std::clamp(ds_target_bias, -0.5 * std::abs(vc.ss_alpha_dot_start), 0.5 * std::abs(vc.ss_alpha_dot_start));
      if (report.half_steps_completed >= settings.half_steps) break;
    }

    // references, feed-forward and the control law
    const std::array<int, 4> slot = joint_slots(leg1_is_a);
    std::array<double, 4> ref_vel{}, ff{}, joint_torque{};
    const Gains& gains = in_ss ? settings.ss_gains : settings.ds_gains;
    std::array<double, 4> e{}, ed{};
    if (in_ss) {
      std::array<double, 4> dref{}, ddref{};
      const Mat5<double> M = mass_matrix(nominal, th);
      const PhaseTableRow plan = settings.open_loop ? interpolate(vc.ss_table, t - phase_start, false)
                                                    : interpolate(vc.ss_table, alpha, true);
      ff = plan.motor_torque;
      for (int j = 0; j < 4; ++j) {
        vc.ss[j].eval(alpha, reference[j], dref[j], ddref[j]);
        ref_vel[j] = dref[j] * alpha_dot;
        e[j] = std::remainder(reference[j] - qpos[slot[j]], 2 * kPi);
        ed[j] = ref_vel[j] - qvel[slot[j]];
      }
      if (!settings.open_loop) {
        // input-output linearization on the pinned chain (the controller's nominal model):
        // M θ̈ + h = Bᵀ τ and ÿ_j = y_j'' α̇² + y_j' α̈ + v_j. The outputs give θ̈ = θ* α̈ + w (G θ̈ =
        // [α̈; B θ̈], G constant); joint torques do not change the angular momentum about the
        // stance foot (1ᵀ Bᵀ = 0), so 1ᵀ(M θ̈ + h) = 0 gives α̈, and τ = P (M θ̈ + h).
        Vec5d lift, rest;
        lift[0] = 1;
        rest[0] = 0;
        for (int j = 0; j < 4; ++j) {
          lift[1 + j] = dref[j];
          rest[1 + j] = ddref[j] * alpha_dot * alpha_dot + gains.kp * e[j] + gains.kd * ed[j];
        }
        const Vec5d h = bias_forces(nominal, th, thd);
        const Vec5d th_star = outputs_inverse * lift, w = outputs_inverse * rest;
        const double alpha_acc = -(M * w + h).sum() / (M * th_star).sum();
        const Vec4<double> tau_joint = nominal.P * (M * (th_star * alpha_acc + w) + h);
        for (int j = 0; j < 4; ++j) joint_torque[j] = tau_joint[j];
      }
    } else {
      // α clocked along a cubic from the measured touch-down state to the planned lift-off state
      const double T = ds_T;
      const double tau_ds = std::clamp((t - phase_start) / T, 0.0, 1.0);
      const double p0 = ds_alpha0, m0 = ds_alpha_dot0 * T, p1 = vc.ds_alpha_end,
                   m1 = (vc.ds_alpha_dot_end + ds_target_bias) * T;
      const double c2 = -3 * p0 - 2 * m0 + 3 * p1 - m1, c3 = 2 * p0 + m0 - 2 * p1 + m1;
      const double a_ref = p0 + tau_ds * (m0 + tau_ds * (c2 + tau_ds * c3));
      const double ad_ref = (m0 + tau_ds * (2 * c2 + 3 * tau_ds * c3)) / T;
      // The front knee and hip follow the gait's cubics at α_ref plus a correction that starts at
      // their measured departure (value and rate) at touch-down and vanishes with its rate at
      // lift-off (a cubic in τ), so that single support starts on the gait and the references
      // need no jump at touch-down.
      auto correction = [&](int k, double u, double& c0, double& c1, double& c2v) {
        const double p = ds_offset[k], v = ds_offset_rate[k] * T;
        if (u >= 1) {
          c0 = c1 = c2v = 0;
          return;
        }
        c0 = p * (1 - 3 * u * u + 2 * u * u * u) + v * (u - 2 * u * u + u * u * u);
        c1 = (p * (-6 * u + 6 * u * u) + v * (1 - 4 * u + 3 * u * u)) / T;
        c2v = (p * (-6 + 12 * u) + v * (-4 + 6 * u)) / (T * T);
      };
      auto configuration = [&](double time_in_phase, std::array<double, 4>& out) {
        const double u = std::clamp(time_in_phase / T, 0.0, 1.0);
        const double a = p0 + u * (m0 + u * (c2 + u * c3));
        double y, dy, ddy, k0, k1v, k2v;
        vc.ds[0].eval(a, y, dy, ddy);
        correction(0, u, k0, k1v, k2v);
        out[kVcKnee1] = y + k0;
        vc.ds[1].eval(a, y, dy, ddy);
        correction(1, u, k0, k1v, k2v);
        out[kVcHip1] = y + k0;
        ds_rear_leg(nominal, ds_step, a, out[kVcKnee1], out[kVcHip1], out[kVcHip2], out[kVcKnee2]);
      };
      const double t_phase = t - phase_start;
      configuration(t_phase, reference);
      const double h = 1e-5;
      std::array<double, 4> up, down;
      configuration(t_phase + h, up);
      configuration(t_phase - h, down);
      for (int j = 0; j < 4; ++j) {
        ref_vel[j] = std::remainder(up[j] - down[j], 2 * kPi) / (2 * h);
        e[j] = std::remainder(reference[j] - qpos[slot[j]], 2 * kPi);
        ed[j] = ref_vel[j] - qvel[slot[j]];
      }
      // the plan's torques and rear reaction at the same share of the double support
      const PhaseTableRow plan = interpolate(vc.ds_table, (t - phase_start) * vc.ds_duration / T, false);
      ff = plan.motor_torque;
      const std::array<double, 2>& r2_plan = plan.reaction2;
      if (!settings.open_loop && settings.ds_computed_torque) {
        // The closed chain (foot 2 at rest) leaves three degrees of freedom: α and the front leg's
        // knee and hip get the linearizing law. The biped is over-actuated: of the torques and rear
        // reactions that realize it, the one closest to the plan's (its allocation (27)-(30)).
        const bool clocked = t - phase_start < T;
        const double add_ref = clocked ? (2 * c2 + 6 * tau_ds * c3) / (T * T) : 0.0;
        double k1, dk1, ddk1, h1, dh1, ddh1;
        vc.ds[0].eval(a_ref, k1, dk1, ddk1);
        vc.ds[1].eval(a_ref, h1, dh1, ddh1);
        const double acc_alpha = add_ref + gains.kp * (a_ref - alpha) + gains.kd * (ad_ref - alpha_dot);
        double q0, q1, ck2, ch2;
        correction(0, tau_ds, q0, q1, ck2);
        correction(1, tau_ds, q0, q1, ch2);
        if (!clocked) ck2 = ch2 = 0;
        const double acc_knee =
            ddk1 * ad_ref * ad_ref + dk1 * add_ref + ck2 + gains.kp * e[kVcKnee1] + gains.kd * ed[kVcKnee1];
        const double acc_hip =
            ddh1 * ad_ref * ad_ref + dh1 * add_ref + ch2 + gains.kp * e[kVcHip1] + gains.kd * ed[kVcHip1];
        // The closure (2) and the outputs (3) fix θ̈; the dynamics then ask Bᵀ τ + J2ᵀ R2 = M θ̈ + h
        // of the six torques and rear reactions y, and the one nearest the plan's y_p is
        // y_p + Eᵀ (E Eᵀ)⁻¹ (M θ̈ + h − E y_p), E = [Bᵀ J2ᵀ].
        const Mat25<double> J2 = chain_jacobian(nominal.rho, th);
        Eigen::Matrix<double, 5, 5> D;
        Vec5d kinematics;
        D.topRows<2>() = J2;
        kinematics.head<2>() = -chain_bias(nominal.rho, th, thd);
        D.row(2) = Vec5d::Unit(0).transpose();
        kinematics[2] = acc_alpha;
        D.row(3) = nominal.B.row(kVcKnee1);
        kinematics[3] = acc_knee;
        D.row(4) = nominal.B.row(kVcHip1);
        kinematics[4] = acc_hip;
        const Vec5d thdd = D.partialPivLu().solve(kinematics);
        const Vec5d g = mass_matrix(nominal, th) * thdd + bias_forces(nominal, th, thd);
        Eigen::Matrix<double, 5, 6> E;
        E.leftCols<4>() = nominal.B.transpose();
        E.rightCols<2>() = J2.transpose();
        Eigen::Matrix<double, 6, 1> y_plan;
        for (int j = 0; j < 4; ++j)
          y_plan[j] = ff[j] - nominal.viscous[j] * qvel[slot[j]] - nominal.coulomb[j] * std::clamp(ref_vel[j] / 0.05, -1.0, 1.0);
        y_plan[4] = r2_plan[0];
        y_plan[5] = r2_plan[1];
        const Eigen::Matrix<double, 5, 5> EEt = E * E.transpose();
        Eigen::Matrix<double, 6, 1> x = y_plan + E.transpose() * EEt.llt().solve(g - E * y_plan);
        if (x[5] < 0) {
          // A foot cannot pull: the rear foot's normal force is held at zero and α̈ left free (the
          // α output dropped, its clock kept by the PD on the next steps); of the torques and the
          // rear tangential force then possible, the nearest the plan's (a KKT solve; rare).
          // Without it the rear foot lifts in double support and lands again hard (measured on a
          // plant 10 % heavier, docs/simulation.md §5).
          Eigen::Matrix<double, 21, 21> K = Eigen::Matrix<double, 21, 21>::Zero();
          Eigen::Matrix<double, 21, 1> r = Eigen::Matrix<double, 21, 1>::Zero();
          for (int i = 0; i < 5; ++i) K(i, i) = 1e-8;
          for (int i = 0; i < 6; ++i) K(5 + i, 5 + i) = 1, r[5 + i] = y_plan[i];
          Eigen::Matrix<double, 10, 11> C = Eigen::Matrix<double, 10, 11>::Zero();
          Eigen::Matrix<double, 10, 1> c;
          C.block<5, 5>(0, 0) = mass_matrix(nominal, th);
          C.block<5, 6>(0, 5) = -E;
          c.head<5>() = -bias_forces(nominal, th, thd);
          C.block<2, 5>(5, 0) = J2;
          c.segment<2>(5) = kinematics.head<2>();
          C.block<1, 5>(7, 0) = D.row(3);
          c[7] = kinematics[3];
          C.block<1, 5>(8, 0) = D.row(4);
          c[8] = kinematics[4];
          C(9, 10) = 1;
          c[9] = 0;
          K.block<11, 10>(0, 11) = C.transpose();
          K.block<10, 11>(11, 0) = C;
          r.tail<10>() = c;
          const Eigen::Matrix<double, 21, 1> z = K.partialPivLu().solve(r);
          x = z.segment<6>(5);
        }
        for (int j = 0; j < 4; ++j)
          joint_torque[j] = x[j] + nominal.viscous[j] * qvel[slot[j]] +
                            nominal.coulomb[j] * std::clamp(ref_vel[j] / 0.05, -1.0, 1.0);
      } else if (!settings.open_loop) {
        // joint PD around the planned torques (N m/rad, N m s/rad)
        for (int j = 0; j < 4; ++j) joint_torque[j] = ff[j] + gains.kp * e[j] + gains.kd * ed[j];
      }
    }
    bool saturated = false;
    for (int j = 0; j < 4; ++j) {
      double u = ff[j];
      if (!settings.open_loop && !in_ss) {
        u = joint_torque[j];
      } else if (!settings.open_loop) {
        // motor torque = joint torque + the friction the plant's joint will take (2)
        const double w = qvel[slot[j]];
        u = joint_torque[j] + nominal.viscous[j] * w +
            nominal.coulomb[j] * std::clamp(ref_vel[j] / 0.05, -1.0, 1.0);
      }
      const double cap = limits.max_torque(std::abs(qvel[slot[j]]));
      if (std::abs(u) > cap) {
        u = std::copysign(cap, u);
        saturated = true;
      }
      tau[j] = u;
      d->ctrl[slot[j] - kHipA] = u;
      error_sq += e[j] * e[j];
      ++error_count;
      report.tracking_peak = std::max(report.tracking_peak, std::abs(e[j]));
      report.peak_torque = std::max(report.peak_torque, std::abs(u));
      effort += u * u * dt;
    }
    ++control_steps;
    if (saturated) ++saturated_steps;

    // pushes: an impulse at the hip spread over one step
    mju_zero(d->qfrc_applied, m->nv);
    for (const Push& p : settings.pushes)
      if (p.time >= t && p.time < t + dt && p.impulse != 0) {
        const mjtNum force[3] = {p.impulse / dt, 0, 0}, torque[3] = {0, 0, 0};
        const mjtNum point[3] = {d->qpos[kRootX], 0, d->qpos[kRootY]};
        mj_applyFT(m, d, force, torque, point, torso_body, d->qfrc_applied);
      }

    mj_step2(m, d);
    ++report.steps;


    // contact forces of the supporting feet (the middle of DS: touch-down and lift-off move the
    // load between the feet in a few milliseconds)
    std::array<Eigen::Vector2d, 2> reaction{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
    for (int c = 0; c < d->ncon; ++c) {
      const mjContact& con = d->contact[c];
      for (int leg = 0; leg < 2; ++leg) {
        if (con.geom1 != foot_geom[leg] && con.geom2 != foot_geom[leg]) continue;
        mjtNum f[6];
        mj_contactForce(m, d, c, f);
        const double sign = con.geom2 == foot_geom[leg] ? 1.0 : -1.0;  // normal from geom1 to geom2
        Eigen::Vector3d w = Eigen::Vector3d::Zero();
        for (int r = 0; r < 3; ++r)
          for (int k = 0; k < 3; ++k) w[k] += f[r] * con.frame[3 * r + k];
        reaction[leg] += sign * Eigen::Vector2d(w[0], w[2]);
      }
    }
    {
      const double phase_t = d->time - phase_start;
      const int stance = leg1_is_a ? 0 : 1;
      std::array<bool, 2> supporting{false, false};  // (no allocation in the step loop)
      if (in_ss && phase_t > 0.05 * vc.ss_duration) supporting[stance] = true;
      if (!in_ss && phase_t > 0.1 * ds_T && phase_t < 0.9 * ds_T) supporting = {true, true};
      for (int leg = 0; leg < 2; ++leg) {
        if (!supporting[leg]) continue;
        const double n = reaction[leg][1];
        report.min_normal_force = std::min(report.min_normal_force, n);
        if (n > 1.0) report.friction_ratio = std::max(report.friction_ratio, std::abs(reaction[leg][0]) / n);
      }
    }

    // falls
    bool finite = true;
    for (int i = 0; i < kCoordinates; ++i) finite = finite && std::isfinite(d->qpos[i]) && std::isfinite(d->qvel[i]);
    if (!finite || d->warning[mjWARN_BADQACC].number > 0 || d->warning[mjWARN_BADQPOS].number > 0 ||
        d->warning[mjWARN_BADQVEL].number > 0) {
      fall("numerical", "the simulation became numerically unstable");
      break;
    }
    const double pitch = d->qpos[kRootPitch];
    const double hip_x = d->qpos[kRootX], hip_y = d->qpos[kRootY];
    const double phi_torso = pitch + kPi / 2;
    Eigen::Vector2d knee[2], foot[2];
    for (int leg = 0; leg < 2; ++leg) {
      const double femur = d->qpos[leg == 0 ? kHipA : kHipB] + phi_torso - kPi;
      const double tibia = femur + d->qpos[leg == 0 ? kKneeA : kKneeB];
      knee[leg] = Eigen::Vector2d(hip_x, hip_y) + robot.femur.length * Eigen::Vector2d(std::cos(femur), std::sin(femur));
      foot[leg] = knee[leg] + robot.tibia.length * Eigen::Vector2d(std::cos(tibia), std::sin(tibia));
    }
    const Eigen::Vector2d torso_top =
        Eigen::Vector2d(hip_x, hip_y) + robot.torso.length * Eigen::Vector2d(std::cos(phi_torso), std::sin(phi_torso));
    char line[160];
    if (std::abs(pitch) > settings.max_torso_lean) {
      std::snprintf(line, sizeof line, "torso leans %.2f rad from upright (limit %.2f)", pitch, settings.max_torso_lean);
      fall("torso_lean", line);
    } else if (torso_top[1] < 0) {
      fall("torso_touched_ground", "the torso touched the ground");
    } else if (knee[0][1] < 0 || knee[1][1] < 0) {
      fall("knee_touched_ground", "a knee touched the ground");
    } else if (hip_y < settings.min_hip_height) {
      std::snprintf(line, sizeof line, "hip below %.2f m", settings.min_hip_height);
      fall("hip_too_low", line);
    } else {
      const int stance = leg1_is_a ? 0 : 1;
      for (int leg = 0; leg < 2; ++leg) {
        const bool supporting = leg == stance || !in_ss;
        if (supporting && std::abs(foot[leg][0] - foot_anchor[leg]) > settings.max_foot_slip) {
          std::snprintf(line, sizeof line, "the %s foot slipped %.3f m", leg == 0 ? "a" : "b",
                        foot[leg][0] - foot_anchor[leg]);
          fall("foot_slip", line);
        }
      }
      if (!report.fell && in_ss && d->time - phase_start > settings.max_ss_duration_ratio * vc.ss_duration)
        fall("stalled", "single support lasted more than " + std::to_string(settings.max_ss_duration_ratio) +
                            " times the plan (the robot stopped or walks backward)");
    }

    // samples
    if (d->time >= next_sample - 1e-12 || report.fell) {
      next_sample += settings.sample_dt;
      SimulationSample s;
      s.t = d->time;
      s.support = !in_ss ? Support::kDouble : (leg1_is_a ? Support::kLegA : Support::kLegB);
      s.hip = Eigen::Vector2d(hip_x, hip_y);
      s.knee_a = knee[0], s.knee_b = knee[1], s.foot_a = foot[0], s.foot_b = foot[1];
      s.torso_top = torso_top;
      s.com = Eigen::Vector2d(d->subtree_com[3 * torso_body], d->subtree_com[3 * torso_body + 2]);
      const double femur_a = d->qpos[kHipA] + phi_torso - kPi, femur_b = d->qpos[kHipB] + phi_torso - kPi;
      s.angles = {std::remainder(phi_torso, 2 * kPi), std::remainder(femur_a, 2 * kPi), std::remainder(femur_b, 2 * kPi),
                  std::remainder(femur_a + d->qpos[kKneeA], 2 * kPi), std::remainder(femur_b + d->qpos[kKneeB], 2 * kPi)};
      s.joint_angles = {d->qpos[kHipA], d->qpos[kKneeA], d->qpos[kHipB], d->qpos[kKneeB]};
      s.joint_rates = {d->qvel[kHipA], d->qvel[kKneeA], d->qvel[kHipB], d->qvel[kKneeB]};
      const Vec5d q_paper = paper_from_chain<double>(th);
      for (int i = 0; i < 5; ++i) s.q[i] = q_paper[i];
      for (int j = 0; j < 4; ++j) {
        s.reference_joint_angles[slot[j] - kHipA] = reference[j];
        s.motor_torques[slot[j] - kHipA] = tau[j];
      }
      s.reaction_a = reaction[0], s.reaction_b = reaction[1];
      s.alpha = alpha, s.alpha_dot = alpha_dot;
      s.half_step = report.half_steps_completed;
      report.samples.push_back(s);
    }
    if (report.fell) break;
    if (progress && d->time >= next_progress) {
      next_progress += 0.1;
      if (!progress(d->time, report.half_steps_completed)) {
        report.cancelled = true;
        break;
      }
    }
  }

  report.simulated_time = d->time;
  report.walked = !report.fell && !report.cancelled && report.half_steps_completed >= settings.half_steps;
  if (t_last_complete > 0) {
    report.average_speed = (x_last_complete - x_start) / t_last_complete;
    if (x_last_complete > x_start) report.criterion = effort_last_complete / (x_last_complete - x_start);
  }
  if (!step_lengths.empty()) {
    double sum = 0;
    for (double l : step_lengths) sum += l;
    report.step_length = sum / step_lengths.size();
  }
  if (report.min_normal_force > 1e299) report.min_normal_force = 0;
  report.tracking_rms = error_count ? std::sqrt(error_sq / error_count) : 0;
  report.saturated_share = control_steps ? static_cast<double>(saturated_steps) / control_steps : 0;
  const size_t n = report.poincare.size();
  if (n >= 5) {
    double spread = 0;
    for (size_t i = n - 4; i < n; ++i) spread = std::max(spread, std::abs(report.poincare[i] - report.poincare[n - 1]));
    report.poincare_settled = spread < 0.05 * std::abs(report.planned_alpha_dot);
  }
  return report;
}

}  // namespace gaitsynth::sim
