// Reading the documents into a scene: phases, validation messages, the frame camera.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "render/scene.hpp"
#include "tests/render/render_test_support.hpp"
#include "tests/render/synthetic_trajectory.hpp"

namespace gaitsynth::render {
namespace {

using ::testing::HasSubstr;
using testing::synthetic_sweep;
using testing::synthetic_trajectory;

using testing::field_error;

TEST(Scene, ReadsPhasesAndHalfStepsFromTheSupportLabels) {
  const GaitScene scene = gait_scene_from_json(synthetic_trajectory());
  ASSERT_EQ(scene.phases.size(), 4u);
  EXPECT_EQ(scene.half_steps, 2);
  const Support expected[] = {Support::a, Support::both, Support::b, Support::both};
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(scene.phases[i].support, expected[i]);
    EXPECT_EQ(scene.phases[i].half_step, static_cast<int>(i / 2));
  }
  // a phase boundary appears twice: the last sample of a phase and the first of the next share t
  for (std::size_t i = 1; i < 4; ++i)
    EXPECT_DOUBLE_EQ(scene.samples[scene.phases[i].first].t, scene.samples[scene.phases[i - 1].last].t);
  EXPECT_NEAR(scene.duration(), 1.2, 1e-12);
  EXPECT_EQ(&scene.phase_of(scene.phases[2].first + 3), &scene.phases[2]);
  EXPECT_TRUE(scene.samples[0].on_ground(kLegA));
  EXPECT_FALSE(scene.samples[0].on_ground(kLegB));
}

TEST(Scene, RejectsADocumentOfAnotherSchema) {
  auto doc = synthetic_trajectory();
  doc["schema"] = "gaitsynth.result/1";
  const FieldError e = field_error([&] { gait_scene_from_json(doc); });
  EXPECT_EQ(e.field(), "schema");
  EXPECT_THAT(e.what(), HasSubstr("gaitsynth.trajectory/1"));
}

TEST(Scene, NamesAMissingField) {
  auto doc = synthetic_trajectory();
  doc["samples"][3]["feet"].erase("b");
  const FieldError e = field_error([&] { gait_scene_from_json(doc); });
  EXPECT_EQ(e.field(), "samples[3].feet.b");
  EXPECT_THAT(e.what(), HasSubstr("missing"));
}

TEST(Scene, NamesAValueOfTheWrongType) {
  auto doc = synthetic_trajectory();
  doc["samples"][5]["hip"] = "forward";
  EXPECT_EQ(field_error([&] { gait_scene_from_json(doc); }).field(), "samples[5].hip");
  doc = synthetic_trajectory();
  doc["samples"][7]["motor_torques"]["b_knee"] = nullptr;
  EXPECT_EQ(field_error([&] { gait_scene_from_json(doc); }).field(), "samples[7].motor_torques.b_knee");
  doc = synthetic_trajectory();
  doc["samples"][2]["q"] = {0.1, 0.2};
  EXPECT_EQ(field_error([&] { gait_scene_from_json(doc); }).field(), "samples[2].q");
}

TEST(Scene, RejectsAnUnknownSupportLabel) {
  auto doc = synthetic_trajectory();
  doc["samples"][4]["support"] = "left";
  const FieldError e = field_error([&] { gait_scene_from_json(doc); });
  EXPECT_EQ(e.field(), "samples[4].support");
  EXPECT_THAT(e.what(), HasSubstr("\"double\""));
}

TEST(Scene, RejectsTimeGoingBackwards) {
  auto doc = synthetic_trajectory();
  doc["samples"][10]["t"] = 0.0;
  EXPECT_EQ(field_error([&] { gait_scene_from_json(doc); }).field(), "samples[10].t");
}

TEST(Scene, RejectsTooFewSamplesAndANonPositiveStepLength) {
  auto doc = synthetic_trajectory();
  doc["samples"] = nlohmann::json::array({doc["samples"][0]});
  EXPECT_EQ(field_error([&] { gait_scene_from_json(doc); }).field(), "samples");
  doc = synthetic_trajectory();
  doc["step_length"] = 0.0;
  EXPECT_EQ(field_error([&] { gait_scene_from_json(doc); }).field(), "step_length");
}

TEST(Sweep, ReadsOneOrTwoSweeps) {
  const auto one = sweeps_from_json(synthetic_sweep(true));
  ASSERT_EQ(one.size(), 1u);
  EXPECT_TRUE(one[0].coulomb_friction);
  EXPECT_EQ(one[0].points.size(), 11u);
  EXPECT_FALSE(one[0].points[9].feasible);
  const auto two = sweeps_from_json(nlohmann::json::array({synthetic_sweep(true), synthetic_sweep(false)}));
  ASSERT_EQ(two.size(), 2u);
  EXPECT_FALSE(two[1].coulomb_friction);
}

TEST(Sweep, RejectsBadSweeps) {
  EXPECT_EQ(field_error([] {
              sweeps_from_json(nlohmann::json::array({synthetic_sweep(true), synthetic_sweep(true)}));
            }).field(),
            "sweeps[1].coulomb_friction");
  EXPECT_EQ(field_error([] {
              sweeps_from_json(
                  nlohmann::json::array({synthetic_sweep(true), synthetic_sweep(false), synthetic_sweep(false)}));
            }).field(),
            "sweeps");
  auto doc = synthetic_sweep(true);
  doc["points"][3]["speed"] = 0.01;
  EXPECT_EQ(field_error([&] { sweeps_from_json(doc); }).field(), "points[3].speed");
  doc = synthetic_sweep(false);
  doc["points"][2].erase("criterion");  // feasible points need their criterion
  EXPECT_EQ(field_error([&] { sweeps_from_json(doc); }).field(), "points[2].criterion");
  EXPECT_EQ(field_error([] { sweeps_from_json(synthetic_trajectory()); }).field(), "schema");
}

TEST(Camera, FollowsTheHipAtOneScaleWithTheGroundOnAFixedRow) {
  const GaitScene scene = gait_scene_from_json(synthetic_trajectory());
  const int w = 640, h = 480;
  const FrameCamera first = frame_camera(scene, 0, w, h);
  EXPECT_GT(first.scale, 100.0);
  for (std::size_t k = 0; k < scene.samples.size(); ++k) {
    const FrameCamera c = frame_camera(scene, k, w, h);
    EXPECT_DOUBLE_EQ(c.scale, first.scale);
    EXPECT_DOUBLE_EQ(c.ground_px, first.ground_px);
    const GaitSample& s = scene.samples[k];
    EXPECT_DOUBLE_EQ(c.to_pixel(s.hip).x, 0.5 * w);
    // every point of the figure is on the image, below the text band
    for (const Vec2& p : {s.hip, s.torso_top, s.knees[0], s.knees[1], s.feet[0], s.feet[1]}) {
      const Vec2 q = c.to_pixel(p);
      EXPECT_GT(q.x, 0.0);
      EXPECT_LT(q.x, w);
      EXPECT_GT(q.y, 0.13 * h - 1e-9);
      EXPECT_LE(q.y, c.ground_px + 1e-9);
    }
  }
}

}  // namespace
}  // namespace gaitsynth::render
