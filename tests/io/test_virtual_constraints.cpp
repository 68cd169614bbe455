// gaitsynth.virtual_constraints/1 rebuilt by a few independent lines, from the JSON only (as a user
// would, following docs/virtual-constraints.md), against the sampled trajectory of the same gait.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "engine/io/virtual_constraints_io.hpp"
#include "tests/engine/test_support.hpp"

namespace gaitsynth::io {
namespace {

constexpr double kPi = std::numbers::pi;

// de Casteljau on Bernstein coefficients
double bezier(const json& b, double s) {
  std::vector<double> c = b.get<std::vector<double>>();
  for (size_t n = c.size(); n > 1; --n)
    for (size_t i = 0; i + 1 < n; ++i) c[i] = (1 - s) * c[i] + s * c[i + 1];
  return c[0];
}

double power_series(const json& a, double x) {
  double y = 0, xk = 1;
  for (const auto& c : a) y += c.get<double>() * xk, xk *= x;
  return y;
}

double wrap(double a) { return std::remainder(a, 2 * kPi); }

struct Rebuilt {
  json doc;
  Trajectory traj;
};

const Rebuilt& fixture() {
  static const Rebuilt r = [] {
    const OptimizeRequest request = test::default_request(0.3);
    const OptimizeResult& result = test::feasible_optimum();
    StoredGait gait{request, result};
    return Rebuilt{virtual_constraints_to_json(virtual_constraints_of(gait)), trajectory_of(gait, 2, 0.005)};
  }();
  return r;
}

TEST(VirtualConstraints, RebuiltJointAnglesMatchTheTrajectory) {
  const json& vc = fixture().doc;
  const Trajectory& traj = fixture().traj;
  ASSERT_EQ(vc["schema"], kVirtualConstraintsSchema);
  const json& ss = vc["single_support"];
  const json& ds = vc["double_support"];
  const double d = vc["step_length"];
  int ss_checked = 0, ds_checked = 0;
  double worst = 0;
  for (const TrajectorySample& s : traj.samples) {
    // legs of this half step in the sample's a/b slots (the documents' order a_hip, a_knee, b_hip, b_knee)
    const bool a_first = (s.half_step % 2 == 0) == (s.support != Support::kDouble);
    const int knee1 = a_first ? 1 : 3, hip1 = a_first ? 0 : 2, hip2 = a_first ? 2 : 0, knee2 = a_first ? 3 : 1;
    // α from the joint angle of docs/method.md §2s: the leg-1 tibia points knee → foot, α is foot → knee
    const double alpha = wrap(s.angles[a_first ? kTibiaA : kTibiaB] + kPi);
    if (s.support != Support::kDouble) {
      const double a0 = ss["alpha_range"][0], a1 = ss["alpha_range"][1];
      const double u = (alpha - a0) / (a1 - a0);
      const char* names[4] = {"stance_knee", "stance_hip", "swing_hip", "swing_knee"};
      const int slot[4] = {knee1, hip1, hip2, knee2};
      for (int j = 0; j < 4; ++j) {
        const json& joint = ss["joints"][names[j]];
        const double y = bezier(joint["bezier"], u);
        worst = std::max(worst, std::abs(wrap(y - s.joint_angles[slot[j]])));
        // the power series in (α − α_start) is the same curve
        EXPECT_NEAR(power_series(joint["alpha_coefficients"], alpha - a0), y, 1e-9);
      }
      ++ss_checked;
    } else {
      const double a0 = ds["alpha_range"][0], a1 = ds["alpha_range"][1];
      const double u = (alpha - a0) / (a1 - a0);
      const double knee = bezier(ds["joints"]["front_knee"]["bezier"], u);
      const double hip = bezier(ds["joints"]["front_hip"]["bezier"], u);
      // the rear leg by the closure: hip from the front leg, two-link inverse geometry to (−d, 0)
      const double lf = ds["rear_leg"]["femur_length"], lt = ds["rear_leg"]["tibia_length"];
      const double th2 = alpha - knee, th3 = th2 - hip;
      const double hx = lt * std::cos(alpha) + lf * std::cos(th2), hy = lt * std::sin(alpha) + lf * std::sin(th2);
      const double vx = -d - hx, vy = -hy, D = std::hypot(vx, vy);
      const double femur = std::atan2(vy, vx) + std::acos((lf * lf + D * D - lt * lt) / (2 * lf * D));
      const double kx = hx + lf * std::cos(femur), ky = hy + lf * std::sin(femur);
      const double tibia = std::atan2(-ky, -d - kx);
      const double rear_hip = femur - th3 + kPi, rear_knee = tibia - femur;
      worst = std::max({worst, std::abs(wrap(knee - s.joint_angles[knee1])), std::abs(wrap(hip - s.joint_angles[hip1])),
                        std::abs(wrap(rear_hip - s.joint_angles[hip2])), std::abs(wrap(rear_knee - s.joint_angles[knee2]))});
      // α(t) in DS is the cubic in τ
      const double t_ds = s.t - (s.half_step + 1) * traj.ss_duration - s.half_step * traj.ds_duration;
      EXPECT_NEAR(power_series(ds["alpha_of_time"]["coefficients"], t_ds / traj.ds_duration), alpha, 1e-9);
      ++ds_checked;
    }
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(ss_checked, 300);
  EXPECT_GT(ds_checked, 20);
}

TEST(VirtualConstraints, TablesAreThePlannedStatesAndTorques) {
  const json& vc = fixture().doc;
  const Trajectory& traj = fixture().traj;
  const json& table = vc["single_support"]["table"];
  const size_t n = table["alpha"].size();
  ASSERT_GT(n, 100u);
  // first and last rows are the phase ends: α range and α̇ range of the document
  EXPECT_NEAR(table["alpha"][0].get<double>(), vc["single_support"]["alpha_range"][0].get<double>(), 1e-12);
  EXPECT_NEAR(table["alpha"][n - 1].get<double>(), vc["single_support"]["alpha_range"][1].get<double>(), 1e-9);
  EXPECT_NEAR(table["alpha_dot"][0].get<double>(), vc["single_support"]["alpha_dot_range"][0].get<double>(), 1e-9);
  // α decreases along SS and α̇ < 0
  for (size_t i = 1; i < n; ++i) EXPECT_LT(table["alpha"][i].get<double>(), table["alpha"][i - 1].get<double>());
  // the torque at the first row is the trajectory's first-sample motor torque of the stance knee (a)
  EXPECT_NEAR(table["motor_torques"]["stance_knee"][0].get<double>(), traj.samples[0].motor_torques[kKneeA], 1e-9);
  // Bézier end coefficients are the end values (a property of the Bernstein form)
  const json& knee = vc["single_support"]["joints"]["stance_knee"]["bezier"];
  EXPECT_NEAR(knee[0].get<double>(), traj.samples[0].joint_angles[kKneeA], 1e-9);
  EXPECT_EQ(knee.size(), 5u);
  EXPECT_EQ(vc["double_support"]["joints"]["front_knee"]["bezier"].size(), 4u);
}

}  // namespace
}  // namespace gaitsynth::io
