// Physics along the sampled feasible optimum at 0.3 m/s (sample_trajectory, exact friction, several
// half steps): power balance, the reduced model (1) at every sample, the swing foot at rest at
// take-off and touch-down, both feet fixed in double support, Newton's law (6) for the reactions,
// continuity across the phase boundaries and the cyclicity of the half step. The energy, the
// centre of mass and the foot velocities are recomputed here from the world-frame fields of each
// sample and the robot table (docs/method.md §2), not through the engine's mass matrix.
#include <gtest/gtest.h>

#include <cstdio>
#include <functional>

#include "engine/model.hpp"
#include "tests/engine/test_support.hpp"

namespace gaitsynth::test {
namespace {

using Vec5d = Eigen::Matrix<double, 5, 1>;

constexpr int kHalfSteps = 4;
constexpr double kDt = 5e-4;

struct Sampled {
  OptimizeRequest request = default_request(0.3);
  OptimizeResult result;
  Trajectory trajectory;
};

const Sampled& sampled_optimum() {
  static const Sampled s = [] {
    Sampled out;
    out.result = feasible_optimum();
    const GaitEvaluator ev(out.request.robot, out.request.limits, verification_settings(out.request));
    out.trajectory = sample_trajectory(ev, out.result.parameters, kHalfSteps, kDt);
    return out;
  }();
  return s;
}

class OptimumTrajectory : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(feasible_optimum().feasible) << feasible_optimum().limiting_constraint;
  }
  const Robot& robot() const { return sampled_optimum().request.robot; }
  const std::vector<TrajectorySample>& samples() const { return sampled_optimum().trajectory.samples; }
  double weight() const { return robot().total_mass() * robot().gravity; }
  // i-1, i, i+1 in the same phase of the same half step (a boundary sample appears twice)
  bool interior(size_t i) const {
    const auto& s = samples();
    return i > 0 && i + 1 < s.size() && s[i - 1].support == s[i].support && s[i + 1].support == s[i].support &&
           s[i - 1].half_step == s[i].half_step && s[i + 1].half_step == s[i].half_step && s[i].t > s[i - 1].t &&
           s[i + 1].t > s[i].t;
  }
  bool uniform(size_t i) const {
    const auto& s = samples();
    return interior(i) && std::abs((s[i + 1].t - s[i].t) - (s[i].t - s[i - 1].t)) < 1e-12;
  }
};

// Leg 1 of the paper's coordinates: the SS stance leg, in DS the front leg.
bool leg1_is_a(const TrajectorySample& s) {
  if (s.support == Support::kLegA) return true;
  if (s.support == Support::kLegB) return false;
  return s.half_step % 2 == 1;  // DS of half step k: the leg that was swinging in SS (b for even k)
}

// Chain rates [tibia1, femur1, torso, femur2, tibia2] of a sample, and the paper's q̇ from them.
Vec5d chain_of(const std::array<double, 5>& links, bool leg1_a) {
  Vec5d c;
  c << links[leg1_a ? kTibiaA : kTibiaB], links[leg1_a ? kFemurA : kFemurB], links[kTorso],
      links[leg1_a ? kFemurB : kFemurA], links[leg1_a ? kTibiaB : kTibiaA];
  return c;
}
Vec5d paper_rates(const Vec5d& c) {  // θ1 = α, θ2 = α + δ1 + π, θ3 = θ2 + δ2 + π, θ4 = θ2 + δ3 − π, θ5 = θ4 − δ4 − π
  Vec5d q;
  q << c[0], c[1] - c[0], c[2] - c[1], c[3] - c[1], c[3] - c[4];
  return q;
}
// The paper's Γ (= −τ) in the engine's joint order: knee1, hip1, hip2, knee2.
Eigen::Vector4d paper_torques(const std::array<double, 4>& tau, bool leg1_a) {
  const int k1 = leg1_a ? kKneeA : kKneeB, h1 = leg1_a ? kHipA : kHipB;
  const int h2 = leg1_a ? kHipB : kHipA, k2 = leg1_a ? kKneeB : kKneeA;
  return -Eigen::Vector4d(tau[k1], tau[h1], tau[h2], tau[k2]);
}

// ---- 3. power balance and the friction law ---------------------------------------------------------

struct PowerBalance {
  double max_residual = 0, typical_power = 0;
};

PowerBalance power_balance(const Robot& robot, const std::vector<TrajectorySample>& s,
                           const std::function<bool(size_t)>& interior, double rotor_factor) {
  PowerBalance out;
  auto energy = [&](size_t i) {
    const SampleMechanics m = sample_mechanics(robot, s[i]);
    return m.kinetic_links + rotor_factor * m.kinetic_rotors + m.potential;
  };
  std::vector<double> residual;
  for (size_t i = 0; i < s.size(); ++i) {
    if (!interior(i)) continue;
    const double h0 = s[i].t - s[i - 1].t, h1 = s[i + 1].t - s[i].t;
    // second-order derivative at t_i on a non-uniform stencil
    const double dE = (-h1 / (h0 * (h0 + h1))) * energy(i - 1) + ((h1 - h0) / (h0 * h1)) * energy(i) +
                      (h0 / (h1 * (h0 + h1))) * energy(i + 1);
    double power = 0;
    for (int j = 0; j < 4; ++j) power += s[i].joint_torques[j] * s[i].joint_rates[j];
    const SampleMechanics m = sample_mechanics(robot, s[i]);
    power += s[i].reaction_a.dot(m.foot_velocity[0]) + s[i].reaction_b.dot(m.foot_velocity[1]);  // ≈ 0
    out.typical_power = std::max(out.typical_power, std::abs(power));
    out.max_residual = std::max(out.max_residual, std::abs(dE - power));
  }
  return out;
}

TEST_F(OptimumTrajectory, PowerBalanceHolds) {
  auto in_phase = [this](size_t i) { return interior(i); };
  const PowerBalance pb = power_balance(robot(), samples(), in_phase, 1.0);
  // The residual is the truncation error of the central difference of E (second order): it
  // falls fourfold when dt halves, so it is not a modelling error.
  const OptimizeRequest& req = sampled_optimum().request;
  const GaitEvaluator ev(req.robot, req.limits, verification_settings(req));
  const Trajectory coarse = sample_trajectory(ev, feasible_optimum().parameters, kHalfSteps, 2 * kDt);
  auto coarse_interior = [&](size_t i) {
    const auto& c = coarse.samples;
    return i > 0 && i + 1 < c.size() && c[i - 1].support == c[i].support && c[i + 1].support == c[i].support &&
           c[i].t > c[i - 1].t && c[i + 1].t > c[i].t;
  };
  const PowerBalance pb2 = power_balance(robot(), coarse.samples, coarse_interior, 1.0);
  EXPECT_GT(pb.typical_power, 10.0);  // a real power flow, about a hundred watts
  EXPECT_LT(pb.max_residual, 3e-4 * pb.typical_power);
  EXPECT_GT(pb2.max_residual / pb.max_residual, 3.0);
  EXPECT_LT(pb2.max_residual / pb.max_residual, 5.0);
  // Not vacuous: the energy without the rotors misses the balance by far.
  const PowerBalance without = power_balance(robot(), samples(), in_phase, 0.0);
  EXPECT_GT(without.max_residual, 100 * pb.max_residual);
}

TEST_F(OptimumTrajectory, JointTorquesFollowTheFrictionLaw) {
  const Robot& r = robot();
  const double coulomb[4] = {r.coulomb.hip, r.coulomb.knee, r.coulomb.hip, r.coulomb.knee};  // a_hip, a_knee, b_hip, b_knee
  const double viscous[4] = {r.viscous.hip, r.viscous.knee, r.viscous.hip, r.viscous.knee};
  double worst = 0, largest_friction = 0;
  for (const TrajectorySample& s : samples()) {
    for (int j = 0; j < 4; ++j) {
      const double w = s.joint_rates[j];
      const double sign = w > 0 ? 1.0 : (w < 0 ? -1.0 : 0.0);
      const double expected = s.motor_torques[j] - coulomb[j] * sign - viscous[j] * w;
      worst = std::max(worst, std::abs(s.joint_torques[j] - expected));
      largest_friction = std::max(largest_friction, std::abs(s.motor_torques[j] - s.joint_torques[j]));
    }
  }
  EXPECT_LT(worst, 1e-10);
  EXPECT_GT(largest_friction, r.coulomb.hip);  // friction is really there
}

TEST_F(OptimumTrajectory, SamplesAreKinematicallyConsistent) {
  // velocities and accelerations are the time derivatives of the positions and velocities, the
  // com field is the links' centre of mass, q is the paper's coordinates of the sample
  const auto& s = samples();
  double worst_v = 0, worst_w = 0, worst_com = 0, worst_q = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    const SampleMechanics m = sample_mechanics(robot(), s[i]);
    worst_com = std::max(worst_com, (m.com - s[i].com).norm());
    const bool a1 = leg1_is_a(s[i]);
    Vec5d th = chain_of(s[i].angles, a1);
    th[0] += kPi, th[1] += kPi;  // chain directions: stance tibia foot→knee, femur knee→hip
    const Vec5d th_q = (Vec5d() << s[i].q[0], s[i].q[0] + s[i].q[1] + kPi, s[i].q[0] + s[i].q[1] + s[i].q[2],
                        s[i].q[0] + s[i].q[1] + s[i].q[3], s[i].q[0] + s[i].q[1] + s[i].q[3] - s[i].q[4] - kPi)
                           .finished();
    for (int k = 0; k < 5; ++k) worst_q = std::max(worst_q, std::abs(angle_difference(th[k], th_q[k])));
    if (!uniform(i)) continue;
    const double h = s[i + 1].t - s[i].t;
    worst_v = std::max(worst_v, ((s[i + 1].hip - s[i - 1].hip) / (2 * h) - s[i].hip_velocity).norm());
    for (int k = 0; k < 5; ++k) {
      worst_w = std::max(worst_w, std::abs((s[i + 1].angular_velocities[k] - s[i - 1].angular_velocities[k]) / (2 * h) -
                                           s[i].angular_accelerations[k]));
      worst_w = std::max(worst_w, std::abs(angle_difference(s[i + 1].angles[k], s[i - 1].angles[k]) / (2 * h) -
                                           s[i].angular_velocities[k]));
    }
  }
  EXPECT_LT(worst_com, 1e-12);
  EXPECT_LT(worst_q, 1e-12);
  // central differences, O(dt²): 1.2e-5 m/s and 5e-3 rad/s(²) measured at dt = 5e-4 s, mostly in DS
  EXPECT_LT(worst_v, 5e-5);
  EXPECT_LT(worst_w, 2e-2);
}

// ---- 4. the reduced model (1) at every sample -------------------------------------------------------

// Residual of (1), A q̈ + H + Q − D_Γ Γ − D2 R2 in paper coordinates, for the sample's own q, q̇, q̈,
// torques and reaction on leg 2; `alpha_ddot_error` perturbs α̈ to show the check is sensitive.
Vec5d equation_one_residual(const ModelConstants& m, const TrajectorySample& s, double alpha_ddot_error = 0) {
  const bool a1 = leg1_is_a(s);
  const Vec5d qd = paper_rates(chain_of(s.angular_velocities, a1));
  Vec5d qdd = paper_rates(chain_of(s.angular_accelerations, a1));
  qdd[0] += alpha_ddot_error;
  const ReducedModel r = reduced_model(m, s.q, qd);
  const Eigen::Vector2d R2 = a1 ? s.reaction_b : s.reaction_a;
  return r.A * qdd + r.H + r.Q - r.D_gamma * paper_torques(s.joint_torques, a1) - r.D2 * R2;
}

TEST_F(OptimumTrajectory, SingleSupportSatisfiesEquationOne) {
  const ModelConstants m(robot());
  const double scale = weight() * robot().leg_length();
  double first_row = 0, all_rows = 0, perturbed_first_row = 1e300;
  int n = 0;
  for (const TrajectorySample& s : samples()) {
    if (s.support == Support::kDouble) continue;
    ++n;
    const Vec5d res = equation_one_residual(m, s);
    first_row = std::max(first_row, std::abs(res[0]));
    all_rows = std::max(all_rows, res.cwiseAbs().maxCoeff());
    // the first row does not involve the torques: with D_Γ's first row zero it is the moment
    // balance about the stance foot, so a 1 % error of α̈ shows
    const double alpha_ddot = paper_rates(chain_of(s.angular_accelerations, leg1_is_a(s)))[0];
    if (std::abs(alpha_ddot) > 0.1)
      perturbed_first_row = std::min(perturbed_first_row, std::abs(equation_one_residual(m, s, 0.01 * alpha_ddot)[0]));
  }
  EXPECT_GT(n, 1000);
  EXPECT_LT(first_row, 1e-9 * scale);
  EXPECT_LT(all_rows, 1e-9 * scale);
  EXPECT_GT(perturbed_first_row, 1e-5 * scale);
}

TEST_F(OptimumTrajectory, DoubleSupportSatisfiesEquationOneWithBothReactions) {
  const ModelConstants m(robot());
  const double scale = weight() * robot().leg_length();
  double worst = 0;
  int n = 0;
  for (const TrajectorySample& s : samples()) {
    if (s.support != Support::kDouble) continue;
    ++n;
    worst = std::max(worst, equation_one_residual(m, s).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(n, 100);
  EXPECT_LT(worst, 1e-9 * scale);
}

TEST_F(OptimumTrajectory, SwingFootIsAtRestAtTakeOffAndTouchDown) {
  const auto& s = samples();
  double at_ends = 0, mid_speed = 0, stance = 0, typical_hip_speed = 0;
  int ends = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i].support == Support::kDouble) continue;
    const SampleMechanics m = sample_mechanics(robot(), s[i]);
    const int swing = s[i].support == Support::kLegA ? 1 : 0;
    stance = std::max(stance, m.foot_velocity[1 - swing].norm());
    typical_hip_speed = std::max(typical_hip_speed, s[i].hip_velocity.norm());
    const bool first = i == 0 || s[i - 1].support != s[i].support;
    const bool last = i + 1 == s.size() || s[i + 1].support != s[i].support;
    if (first || last) {
      ++ends;
      at_ends = std::max(at_ends, m.foot_velocity[swing].norm());
      EXPECT_NEAR(m.foot[swing].y(), 0.0, 1e-12);
    } else {
      mid_speed = std::max(mid_speed, m.foot_velocity[swing].norm());
    }
  }
  EXPECT_EQ(ends, 2 * kHalfSteps);
  EXPECT_LT(at_ends, 1e-7 * typical_hip_speed);  // the SS end velocity equality holds to ~1e-9
  EXPECT_LT(stance, 1e-12);
  EXPECT_GT(mid_speed, 0.2);
}

TEST_F(OptimumTrajectory, DoubleSupportKeepsBothFeetOnTheGround) {
  const double d = sampled_optimum().trajectory.step_length;
  double position = 0, velocity = 0, acceleration = 0;
  for (const TrajectorySample& s : samples()) {
    if (s.support != Support::kDouble) continue;
    const SampleMechanics m = sample_mechanics(robot(), s);
    // half step k: the SS stance foot stays at k d, the other landed at (k + 1) d
    const double x_rear = s.half_step * d, x_front = (s.half_step + 1) * d;
    const Eigen::Vector2d rear(x_rear, 0), front(x_front, 0);
    const bool a_front = leg1_is_a(s);
    const Eigen::Vector2d expect_a = a_front ? front : rear, expect_b = a_front ? rear : front;
    position = std::max({position, (s.foot_a - expect_a).norm(), (s.foot_b - expect_b).norm(),
                         (m.foot[0] - expect_a).norm(), (m.foot[1] - expect_b).norm()});
    velocity = std::max({velocity, m.foot_velocity[0].norm(), m.foot_velocity[1].norm()});
    acceleration = std::max({acceleration, m.foot_acceleration[0].norm(), m.foot_acceleration[1].norm()});
  }
  EXPECT_LT(position, 1e-12);
  EXPECT_LT(velocity, 1e-11);
  EXPECT_LT(acceleration, 1e-9);
}

TEST_F(OptimumTrajectory, ReactionsSatisfyNewtonsLaw) {
  // (6): M a_G = R_a + R_b + (0, −M g), a_G by central differences of the sampled com
  const auto& s = samples();
  const double M = robot().total_mass();
  double worst = 0, typical = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    // a foot in the air carries no reaction
    if (s[i].support == Support::kLegA) {
      EXPECT_EQ(s[i].reaction_b.norm(), 0.0);
    }
    if (s[i].support == Support::kLegB) {
      EXPECT_EQ(s[i].reaction_a.norm(), 0.0);
    }
    if (!uniform(i)) continue;
    const double h = s[i + 1].t - s[i].t;
    const Eigen::Vector2d a_G = (s[i + 1].com - 2 * s[i].com + s[i - 1].com) / (h * h);
    const Eigen::Vector2d net = s[i].reaction_a + s[i].reaction_b + Eigen::Vector2d(0, -M * robot().gravity);
    worst = std::max(worst, (M * a_G - net).norm());
    typical = std::max(typical, (M * a_G).norm());
  }
  EXPECT_LT(worst, 1e-3 * weight());
  EXPECT_GT(typical, 1.0);
}

TEST_F(OptimumTrajectory, ReactionsRespectTheGroundOnTheDenseGrid) {
  // The optimum is verified on 97 + 33 Chebyshev nodes; between them the normal-force bound and
  // the friction cones hold to a small fraction of the weight.
  const Limits limits = default_limits();
  double normal = -1e300, cone = -1e300;
  for (const TrajectorySample& s : samples()) {
    for (int leg = 0; leg < 2; ++leg) {
      const bool supporting = s.support == Support::kDouble || (leg == 0) == (s.support == Support::kLegA);
      if (!supporting) continue;
      const Eigen::Vector2d R = leg == 0 ? s.reaction_a : s.reaction_b;
      normal = std::max(normal, limits.min_normal_force - R.y());
      cone = std::max(cone, std::abs(R.x()) - limits.friction_coefficient * R.y());
    }
  }
  EXPECT_LT(normal, 1e-3 * weight());
  EXPECT_LT(cone, 1e-3 * weight());
}

// ---- 5. continuity and cyclicity -------------------------------------------------------------------

struct StateDistance {
  double position = 0, velocity = 0;
};

// Distance between two samples' configuration and velocity, after mapping `b` by swapping the legs
// (if `swap`) and shifting it back by `shift` in x.
StateDistance distance(const TrajectorySample& a, const TrajectorySample& b, bool swap, double shift) {
  StateDistance d;
  const Eigen::Vector2d dx(shift, 0);
  auto pos = [&](const Eigen::Vector2d& p, const Eigen::Vector2d& q) { d.position = std::max(d.position, (p - (q - dx)).norm()); };
  auto vel = [&](double v) { d.velocity = std::max(d.velocity, std::abs(v)); };
  pos(a.hip, b.hip);
  pos(a.torso_top, b.torso_top);
  pos(a.com, b.com);
  pos(a.knee_a, swap ? b.knee_b : b.knee_a);
  pos(a.knee_b, swap ? b.knee_a : b.knee_b);
  pos(a.foot_a, swap ? b.foot_b : b.foot_a);
  pos(a.foot_b, swap ? b.foot_a : b.foot_b);
  vel((a.hip_velocity - b.hip_velocity).norm());
  const int link_map[5] = {kTorso, swap ? kFemurB : kFemurA, swap ? kFemurA : kFemurB, swap ? kTibiaB : kTibiaA,
                           swap ? kTibiaA : kTibiaB};
  for (int k = 0; k < 5; ++k) {
    d.position = std::max(d.position, std::abs(angle_difference(a.angles[k], b.angles[link_map[k]])));
    vel(a.angular_velocities[k] - b.angular_velocities[link_map[k]]);
  }
  const int joint_map[4] = {swap ? kHipB : kHipA, swap ? kKneeB : kKneeA, swap ? kHipA : kHipB, swap ? kKneeA : kKneeB};
  for (int j = 0; j < 4; ++j) {
    d.position = std::max(d.position, std::abs(angle_difference(a.joint_angles[j], b.joint_angles[joint_map[j]])));
    vel(a.joint_rates[j] - b.joint_rates[joint_map[j]]);
  }
  return d;
}

struct Boundaries {
  StateDistance ss_to_ds, ds_to_ss;
  int n_ss_to_ds = 0, n_ds_to_ss = 0;
  double relabelled_q = 0;
};

Boundaries boundaries(const ModelConstants& m, const std::vector<TrajectorySample>& s) {
  Boundaries b;
  for (size_t i = 0; i + 1 < s.size(); ++i) {
    if (s[i].support == s[i + 1].support) continue;
    EXPECT_NEAR(s[i].t, s[i + 1].t, 1e-12);  // a phase boundary appears twice
    const StateDistance d = distance(s[i], s[i + 1], false, 0.0);
    StateDistance& into = s[i + 1].support == Support::kDouble ? b.ss_to_ds : b.ds_to_ss;
    (s[i + 1].support == Support::kDouble ? b.n_ss_to_ds : b.n_ds_to_ss)++;
    into.position = std::max(into.position, d.position);
    into.velocity = std::max(into.velocity, d.velocity);
    if (s[i + 1].support == Support::kDouble) {
      // the paper's q jumps: the front leg becomes leg 1
      const Vec5d q = paper_from_chain<double>(relabel_angles<double>(chain_from_paper(m, s[i].q)));
      for (int k = 0; k < 5; ++k) b.relabelled_q = std::max(b.relabelled_q, std::abs(angle_difference(q[k], s[i + 1].q[k])));
    }
  }
  return b;
}

TEST_F(OptimumTrajectory, StateIsContinuousAcrossPhaseBoundaries) {
  const ModelConstants m(robot());
  const Boundaries b = boundaries(m, samples());
  EXPECT_EQ(b.n_ss_to_ds, kHalfSteps);
  EXPECT_EQ(b.n_ds_to_ss, kHalfSteps - 1);
  EXPECT_LT(b.ss_to_ds.position, 1e-10);
  EXPECT_LT(b.ss_to_ds.velocity, 1e-7);
  EXPECT_LT(b.ds_to_ss.position, 1e-10);
  EXPECT_LT(b.ds_to_ss.velocity, 1e-10);
  EXPECT_LT(b.relabelled_q, 1e-10);
}

TEST_F(OptimumTrajectory, ContinuityCheckSeesAVelocityMismatch) {
  // α̇_fss off the integrated end velocity by 0.02 rad/s: DS starts with another velocity and the
  // check above catches the jump (the ss_end_velocity equality is what makes the state continuous).
  const OptimizeRequest& req = sampled_optimum().request;
  const GaitEvaluator ev(req.robot, req.limits, verification_settings(req));
  Parameters p = feasible_optimum().parameters;
  p[kAlphaDotFss] += 0.02;
  const Trajectory t = sample_trajectory(ev, p, 2, 0.01);
  const Boundaries b = boundaries(ev.model(), t.samples);
  EXPECT_GT(b.ss_to_ds.velocity, 1e-3);
  EXPECT_LT(b.ss_to_ds.position, 1e-10);  // configurations stay continuous by construction
}

TEST_F(OptimumTrajectory, HalfStepIsCyclicWithLegsSwappedAndShifted) {
  const auto& s = samples();
  const double d = sampled_optimum().trajectory.step_length;
  // index of the first sample of every half step
  std::vector<size_t> first;
  for (size_t i = 0; i < s.size(); ++i)
    if (i == 0 || s[i].half_step != s[i - 1].half_step) first.push_back(i);
  ASSERT_EQ(first.size(), static_cast<size_t>(kHalfSteps));
  const size_t per_half_step = first[1] - first[0];
  StateDistance start, whole, end;
  double torque = 0;
  for (int k = 0; k + 1 < kHalfSteps; ++k) {
    // the state after a half step (its last sample, end of DS) is the start state mirrored, shifted by d
    const StateDistance de = distance(s[first[k]], s[first[k + 1] - 1], true, d);
    end.position = std::max(end.position, de.position);
    end.velocity = std::max(end.velocity, de.velocity);
    const StateDistance ds = distance(s[first[k]], s[first[k + 1]], true, d);
    start.position = std::max(start.position, ds.position);
    start.velocity = std::max(start.velocity, ds.velocity);
    for (size_t j = 0; j < per_half_step; ++j) {
      const TrajectorySample& a = s[first[k] + j];
      const TrajectorySample& b = s[first[k + 1] + j];
      EXPECT_NEAR(b.t - a.t, sampled_optimum().trajectory.ss_duration + sampled_optimum().trajectory.ds_duration, 1e-12);
      const StateDistance w = distance(a, b, true, d);
      whole.position = std::max(whole.position, w.position);
      whole.velocity = std::max(whole.velocity, w.velocity);
      for (int jj = 0; jj < 4; ++jj) {
        const int mirrored[4] = {kHipB, kKneeB, kHipA, kKneeA};
        torque = std::max(torque, std::abs(a.motor_torques[jj] - b.motor_torques[mirrored[jj]]));
      }
      EXPECT_LT((a.q - b.q).cwiseAbs().maxCoeff(), 1e-12);  // leg 1 convention: identical
    }
  }
  EXPECT_LT(end.position, 1e-10);
  EXPECT_LT(end.velocity, 1e-10);
  EXPECT_LT(start.position, 1e-10);
  EXPECT_LT(start.velocity, 1e-10);
  EXPECT_LT(whole.position, 1e-10);
  EXPECT_LT(whole.velocity, 1e-10);
  EXPECT_LT(torque, 1e-9);
  // Not vacuous: without the swap, or without the shift, the states differ.
  EXPECT_GT(distance(s[first[0]], s[first[1]], false, d).position, 0.1);
  EXPECT_GT(distance(s[first[0]], s[first[1]], true, 0.0).position, 0.1);
}

}  // namespace
}  // namespace gaitsynth::test
