// The MJCF model against the engine's closed-form model (engine/model.hpp): MuJoCo's mass matrix
// and bias forces, reduced to the engine's pinned chain, must be the engine's to 1e-9.
//
// The reduction (docs/simulation.md): with foot 1 pinned, MuJoCo's velocity is qvel = J(θ) θ̇
// (sim/mjcf.hpp, planar_jacobian), so the kinetic energy ½ qvelᵀ M_mj qvel equals ½ θ̇ᵀ M(θ) θ̇ with
// M = Jᵀ M_mj J, and Lagrange's equations give the engine's bias (Coriolis + gravity) as
// Jᵀ (qfrc_bias + M_mj J̇θ̇).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <mujoco/mujoco.h>

#include "engine/model.hpp"
#include "engine/robot.hpp"
#include "sim/mjcf.hpp"

namespace gaitsynth::sim {
namespace {

struct Mismatch {
  double mass = 0, bias = 0;  // largest relative difference over the states
};

// MuJoCo model built from `plant`, compared with the engine's model of `robot`.
Mismatch compare(const Robot& plant, const Robot& robot, int states, bool leg1_is_a) {
  const ModelPtr model = load_mjcf(robot_mjcf(plant, default_limits()));
  const DataPtr data = make_data(model.get());
  const ModelConstants m(robot);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> angle(-0.6, 0.6), rate(-3.0, 3.0);
  Mismatch worst;
  for (int k = 0; k < states; ++k) {
    // around a walking posture: stance tibia near vertical, torso upright, legs bent
    Vec5d th, thd;
    th << std::numbers::pi / 2 + angle(rng), std::numbers::pi / 2 + angle(rng), std::numbers::pi / 2 + angle(rng),
        -std::numbers::pi / 2 + angle(rng), -std::numbers::pi / 2 + angle(rng);
    for (int i = 0; i < 5; ++i) thd[i] = rate(rng);
    Vec7 qpos, qvel;
    planar_from_chain(m, th, thd, leg1_is_a, Eigen::Vector2d(0.3, 0.0), qpos, qvel);
    for (int i = 0; i < 7; ++i) {
      data->qpos[i] = qpos[i];
      data->qvel[i] = qvel[i];
    }
    mj_forward(model.get(), data.get());
    Eigen::Matrix<double, 7, 7, Eigen::RowMajor> M_mj;
    mj_fullM(model.get(), M_mj.data(), data->qM);  // the 2.2.2 signature
    const Vec7 bias_mj = Eigen::Map<const Vec7>(data->qfrc_bias);
    const Eigen::Matrix<double, 7, 5> J = planar_jacobian(m, th, leg1_is_a);
    const Eigen::Matrix<double, 5, 5> M_reduced = J.transpose() * M_mj * J;
    const Vec5d bias_reduced = J.transpose() * (bias_mj + M_mj * planar_jacobian_dot_times_rate(m, th, thd));
    const Eigen::Matrix<double, 5, 5> M_engine = mass_matrix(m, th);
    const Vec5d bias_engine = bias_forces(m, th, thd);
    worst.mass = std::max(worst.mass, (M_reduced - M_engine).cwiseAbs().maxCoeff() / M_engine.cwiseAbs().maxCoeff());
    worst.bias =
        std::max(worst.bias, (bias_reduced - bias_engine).cwiseAbs().maxCoeff() / bias_engine.cwiseAbs().maxCoeff());
  }
  return worst;
}

TEST(Mjcf, LoadsWithMujocoAndHasThePlanarStructure) {
  const ModelPtr model = load_mjcf(robot_mjcf(rabbit(), default_limits()));
  EXPECT_EQ(model->nq, 7);
  EXPECT_EQ(model->nv, 7);
  EXPECT_EQ(model->nu, 4);
  EXPECT_EQ(model->jnt_type[0], mjJNT_SLIDE);
  EXPECT_EQ(model->jnt_type[1], mjJNT_SLIDE);
  for (int j = 2; j < 7; ++j) EXPECT_EQ(model->jnt_type[j], mjJNT_HINGE);
  // total mass, rotor inertia as armature, friction, joint stops, actuator range from the template
  double mass = 0;
  for (int b = 0; b < model->nbody; ++b) mass += model->body_mass[b];
  EXPECT_NEAR(mass, rabbit().total_mass(), 1e-12);
  for (int j = 3; j < 7; ++j) {
    EXPECT_DOUBLE_EQ(model->dof_armature[j], 0.83);
    EXPECT_DOUBLE_EQ(model->dof_damping[j], 2.0);
    EXPECT_DOUBLE_EQ(model->dof_frictionloss[j], 3.0);
    EXPECT_TRUE(model->jnt_limited[j]);
  }
  for (int j = 0; j < 3; ++j) EXPECT_DOUBLE_EQ(model->dof_armature[j], 0.0);
  // hip: δ2 ∈ [−260°, −110°] ⇔ hip ∈ [−70°, 80°]; knee: δ1 ∈ [−230°, −127°] ⇔ knee ∈ [−53°, 50°]
  const double deg = std::numbers::pi / 180;
  EXPECT_NEAR(model->jnt_range[2 * kHipA], -70 * deg, 1e-6);
  EXPECT_NEAR(model->jnt_range[2 * kHipA + 1], 80 * deg, 1e-6);
  EXPECT_NEAR(model->jnt_range[2 * kKneeA], -53 * deg, 1e-6);
  EXPECT_NEAR(model->jnt_range[2 * kKneeA + 1], 50 * deg, 1e-6);
  for (int u = 0; u < 4; ++u) EXPECT_DOUBLE_EQ(model->actuator_ctrlrange[2 * u + 1], 140.0);
  EXPECT_DOUBLE_EQ(model->geom_friction[3 * mj_name2id(model.get(), mjOBJ_GEOM, "a_foot")], 0.7);
  // the only contacts MuJoCo looks for: each foot on the ground (no broad phase over the links)
  EXPECT_EQ(model->opt.collision, mjCOL_PAIR);
  ASSERT_EQ(model->npair, 2);
  const int ground = mj_name2id(model.get(), mjOBJ_GEOM, "ground");
  for (int p = 0; p < 2; ++p) {
    EXPECT_EQ(model->pair_geom1[p], ground);
    EXPECT_EQ(model->pair_geom2[p], mj_name2id(model.get(), mjOBJ_GEOM, p == 0 ? "a_foot" : "b_foot"));
    EXPECT_EQ(model->pair_dim[p], 3);
    EXPECT_DOUBLE_EQ(model->pair_friction[5 * p], 0.7);
    EXPECT_DOUBLE_EQ(model->pair_friction[5 * p + 1], 0.7);
    EXPECT_DOUBLE_EQ(model->pair_solref[2 * p], MjcfOptions{}.contact_timeconst);
  }
  // a foot on the ground is found, a foot above it is not
  const DataPtr data = make_data(model.get());
  // legs straight down (joint angles 0), the feet 0.1 mm into the ground
  data->qpos[kRootY] = rabbit().femur.length + rabbit().tibia.length - 1e-4;
  data->qpos[kKneeA] = data->qpos[kKneeB] = 0;
  data->qpos[kHipA] = data->qpos[kHipB] = 0;
  mj_forward(model.get(), data.get());
  EXPECT_EQ(data->ncon, 2);
  data->qpos[kRootY] += 0.01;
  mj_forward(model.get(), data.get());
  EXPECT_EQ(data->ncon, 0);
}

TEST(Mjcf, MassMatrixAndBiasForcesAreTheEnginesOnEitherStanceLeg) {
  for (bool leg1_is_a : {true, false}) {
    const Mismatch d = compare(rabbit(), rabbit(), 50, leg1_is_a);
    EXPECT_LT(d.mass, 1e-9) << "leg1_is_a " << leg1_is_a;
    EXPECT_LT(d.bias, 1e-9) << "leg1_is_a " << leg1_is_a;
  }
}

TEST(Mjcf, AOnePercentInertiaErrorIsDetected) {
  // the comparison can fail: 1 % on one link inertia, and 1 % on the rotor inertia
  Robot wrong = rabbit();
  wrong.femur.inertia *= 1.01;
  EXPECT_GT(compare(wrong, rabbit(), 20, true).mass, 1e-4);
  Robot wrong_rotor = rabbit();
  wrong_rotor.rotor_inertia *= 1.01;
  EXPECT_GT(compare(wrong_rotor, rabbit(), 20, true).mass, 1e-4);
  Robot wrong_com = rabbit();
  wrong_com.tibia.com *= 1.01;
  EXPECT_GT(compare(wrong_com, rabbit(), 20, true).bias, 1e-4);
}

TEST(Mjcf, StateMapRoundTrips) {
  const ModelConstants m(rabbit());
  Vec5d th, thd;
  th << 1.7, 1.4, 1.6, -1.9, -1.5;
  thd << -0.8, 0.3, 0.1, 1.2, -2.0;
  for (bool leg1_is_a : {true, false}) {
    Vec7 qpos, qvel;
    planar_from_chain(m, th, thd, leg1_is_a, Eigen::Vector2d(0.1, 0.0), qpos, qvel);
    Vec5d th2, thd2;
    chain_from_planar(qpos, qvel, leg1_is_a, th2, thd2);
    for (int i = 0; i < 5; ++i) {
      EXPECT_NEAR(std::remainder(th2[i] - th[i], 2 * std::numbers::pi), 0.0, 1e-12);
      EXPECT_NEAR(thd2[i], thd[i], 1e-12);
    }
  }
}

TEST(Mjcf, BadVariationsNameTheField) {
  PlantVariation v;
  v.mass_scale[2] = -1;
  try {
    robot_mjcf(rabbit(), default_limits(), {}, v);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("mass_scale"), std::string::npos);
  }
  PlantVariation s;
  s.slope = std::nan("");
  EXPECT_THROW(robot_mjcf(rabbit(), default_limits(), {}, s), std::invalid_argument);
}

}  // namespace
}  // namespace gaitsynth::sim
