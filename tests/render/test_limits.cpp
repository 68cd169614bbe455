// Requests outside the limits are refused with a message naming the field and its range.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "render/render.hpp"
#include "tests/render/render_test_support.hpp"
#include "tests/render/synthetic_trajectory.hpp"

namespace gaitsynth::render {
namespace {

using ::testing::HasSubstr;
using testing::synthetic_trajectory;
using testing::synthetic_limits;

using testing::field_error;

RenderOptions sized(int width, int height) {
  RenderOptions o;
  o.width = width;
  o.height = height;
  return o;
}

TEST(Limits, RejectOutOfRangeSizes) {
  const auto traj = synthetic_trajectory();
  for (const auto& [w, h, field] : std::vector<std::tuple<int, int, std::string>>{{0, 480, "width"},
                                                                                  {31, 480, "width"},
                                                                                  {4097, 480, "width"},
                                                                                  {-640, 480, "width"},
                                                                                  {640, 0, "height"},
                                                                                  {640, 20, "height"},
                                                                                  {640, 5000, "height"}}) {
    SCOPED_TRACE(std::to_string(w) + "x" + std::to_string(h));
    const RenderOptions o = sized(w, h);
    const FieldError e = field_error([&] { validate(o); });
    EXPECT_EQ(e.field(), field);
    EXPECT_THAT(e.what(), HasSubstr("out of range [32, 4096] px"));
    // every entry point checks before drawing
    EXPECT_THROW(render_frame_png(traj, 0, o), FieldError);
    EXPECT_THROW(render_gif(traj, o), FieldError);
    EXPECT_THROW(render_plot_png("alpha", traj, o), FieldError);
  }
  // each side in range, but too many pixels in all
  const FieldError e = field_error([] { validate(sized(4096, 4096)); });
  EXPECT_EQ(e.field(), "width");
  EXPECT_THAT(e.what(), HasSubstr("more than the limit"));
  EXPECT_NO_THROW(validate(sized(32, 32)));
  EXPECT_NO_THROW(validate(sized(3840, 2160)));
}

TEST(Limits, RejectAFrameIntervalOutsideGifDelays) {
  RenderOptions o;
  o.frame_interval = 0.01;
  EXPECT_EQ(field_error([&] { validate(o); }).field(), "frame_interval");
  o.frame_interval = 2.0;
  EXPECT_EQ(field_error([&] { validate(o); }).field(), "frame_interval");
}

TEST(Limits, RejectTooManyGifPixelsBeforeDrawing) {
  const GaitScene scene = gait_scene_from_json(synthetic_trajectory());
  RenderOptions o = sized(3840, 2160);
  o.frame_interval = 0.03;  // 40 frames of 8.3 Mpx: over 250 Mpx
  const FieldError e = field_error([&] { gif_frames(scene, o); });
  EXPECT_EQ(e.field(), "frames");
  EXPECT_THAT(e.what(), HasSubstr("exceed the limit"));
}

TEST(Limits, RejectAFrameIndexOutOfRange) {
  const auto traj = synthetic_trajectory();
  const std::size_t n = frame_count(traj);
  EXPECT_EQ(n, traj["samples"].size());
  const FieldError e = field_error([&] { render_frame_png(traj, n, RenderOptions{}); });
  EXPECT_EQ(e.field(), "frame");
  EXPECT_THAT(e.what(), HasSubstr("[0, " + std::to_string(n - 1) + "]"));
}

TEST(Limits, RejectAnInvalidTemplate) {
  RenderOptions o;
  o.limits = gait_limits_from_json(synthetic_limits());
  validate(o);
  o.limits->torque_template = {{1, 140}};
  EXPECT_EQ(field_error([&] { validate(o); }).field(), "limits.torque_template[0]");
  o.limits->torque_template = {{0, 140}, {0, 100}};
  EXPECT_EQ(field_error([&] { validate(o); }).field(), "limits.torque_template[1]");
  o.limits->torque_template = {{0, 140}};
  o.limits->max_joint_rate = 0;
  EXPECT_EQ(field_error([&] { validate(o); }).field(), "limits.max_joint_rate");
}

// The limits come from the documents: an incomplete limits document is refused, field by field,
// and a plot that draws the limits refuses a trajectory that carries none.
TEST(Limits, AreReadFromTheDocuments) {
  nlohmann::json partial = synthetic_limits();
  partial.erase("min_normal_force");
  EXPECT_EQ(field_error([&] { gait_limits_from_json(partial); }).field(), "limits.min_normal_force");
  EXPECT_EQ(gait_limits_from_json(partial, gait_limits_from_json(synthetic_limits())).min_normal_force, 20.0);
  nlohmann::json traj = synthetic_trajectory();
  traj["limits"]["min_normal_force"] = 35.0;
  EXPECT_EQ(gait_limits_from_json(traj).min_normal_force, 35.0);
  traj.erase("limits");
  EXPECT_EQ(field_error([&] { render_plot("normal-forces", traj, RenderOptions{}); }).field(), "limits");
  EXPECT_NO_THROW(render_plot("joints", traj, RenderOptions{}));
}

TEST(Limits, OptionFieldsDocumentTheRanges) {
  const auto& fields = option_fields();
  ASSERT_EQ(fields.size(), 3u);
  EXPECT_EQ(fields[0].name, "width");
  EXPECT_EQ(fields[0].min, kMinImageSize);
  EXPECT_EQ(fields[0].max, kMaxImageSize);
  EXPECT_EQ(fields[2].name, "frame_interval");
  EXPECT_EQ(fields[2].unit, "s");
}

}  // namespace
}  // namespace gaitsynth::render
