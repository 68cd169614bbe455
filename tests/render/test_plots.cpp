// The paper's plots: axes that predict where data land, round ticks, the template, the lines.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "render/chart.hpp"
#include "render/plots.hpp"
#include "render/render.hpp"
#include "render/style.hpp"
#include "tests/render/render_test_support.hpp"
#include "tests/render/synthetic_trajectory.hpp"

namespace gaitsynth::render {
namespace {

using namespace testing;

nlohmann::json sweeps() { return nlohmann::json::array({synthetic_sweep(true), synthetic_sweep(false)}); }

nlohmann::json document_for(const std::string& name) {
  return name == "criterion-speed" ? sweeps() : synthetic_trajectory();
}

int floor_px(double v) { return static_cast<int>(std::floor(v)); }

TEST(Plots, ListsThePapersFigures) {
  EXPECT_THAT(plot_names(),
              ::testing::ElementsAre("torque-velocity", "normal-forces", "joints", "alpha", "criterion-speed"));
  EXPECT_TRUE(plot_takes_sweep("criterion-speed"));
  EXPECT_FALSE(plot_takes_sweep("alpha"));
  try {
    plot_takes_sweep("energy");
    FAIL();
  } catch (const FieldError& e) {
    EXPECT_EQ(e.field(), "plot");
    EXPECT_THAT(e.what(), ::testing::HasSubstr("torque-velocity"));
  }
}

TEST(Plots, TemplateCornerLandsAtThePixelTheAxesPredict) {
  const RenderOptions options;
  const auto traj = synthetic_trajectory();
  const PlotAxes axes = plot_axes("torque-velocity", traj, options);
  const Image image = render_plot("torque-velocity", traj, options);
  // the axes include the template (±12 rad/s, ±140 N·m) with the corners inside the box
  EXPECT_LT(axes.x_min, -12.0);
  EXPECT_GT(axes.x_max, 12.0);
  EXPECT_LT(axes.y_min, -140.0);
  EXPECT_GT(axes.y_max, 140.0);
  for (const double sx : {1.0, -1.0})
    for (const double sy : {1.0, -1.0}) {
      SCOPED_TRACE("corner " + std::to_string(sx) + ", " + std::to_string(sy));
      const Vec2 corner = axes.to_pixel({sx * 12.0, sy * 140.0});
      EXPECT_TRUE(is(image, floor_px(corner.x), floor_px(corner.y), style::kTemplateLine, 40));
      // outside the corner: the background; inside it: the template's fill
      const double out = 6.0;
      EXPECT_TRUE(is(image, floor_px(corner.x + sx * out), floor_px(corner.y - sy * out), style::kBackground, 30));
      EXPECT_TRUE(is(image, floor_px(corner.x - sx * out), floor_px(corner.y + sy * out), style::kTemplateFill, 3));
      // and the outline leaves the corner along both edges
      EXPECT_TRUE(is(image, floor_px(corner.x - sx * 20), floor_px(corner.y), style::kTemplateLine, 40));
      EXPECT_TRUE(is(image, floor_px(corner.x), floor_px(corner.y + sy * 20), style::kTemplateLine, 40));
    }
}

TEST(Plots, AxesFrameAndTicksAreWhereTheMapPutsThem) {
  const RenderOptions options;
  for (const std::string& name : plot_names()) {
    SCOPED_TRACE(name);
    const auto doc = document_for(name);
    const PlotAxes axes = plot_axes(name, doc, options);
    const Image image = render_plot(name, doc, options);
    // frame lines
    const int mid_y = floor_px(0.5 * (axes.top + axes.bottom)), mid_x = floor_px(0.5 * (axes.left + axes.right));
    EXPECT_TRUE(is(image, floor_px(axes.left), mid_y, style::kAxis, 3));
    EXPECT_TRUE(is(image, floor_px(axes.right), mid_y, style::kAxis, 3));
    EXPECT_TRUE(is(image, mid_x, floor_px(axes.top), style::kAxis, 3));
    EXPECT_TRUE(is(image, mid_x, floor_px(axes.bottom), style::kAxis, 3));
    // tick marks outside the frame, at the mapped tick values
    for (const double x : axes.x_ticks)
      EXPECT_TRUE(is(image, floor_px(axes.to_pixel({x, axes.y_min}).x), floor_px(axes.bottom) + 2, style::kAxis, 3))
          << x;
    for (const double y : axes.y_ticks)
      EXPECT_TRUE(is(image, floor_px(axes.left) - 2, floor_px(axes.to_pixel({axes.x_min, y}).y), style::kAxis, 3)) << y;
    // text (title, legend, numbers) drawn with FreeType: dark pixels above and below the box
    EXPECT_GT(count_pixels(image, [](auto p) { return distance(p, style::kText) < 50; }), 1500u);
  }
}

TEST(Plots, TicksAreRoundValuesInsideTheAxes) {
  const RenderOptions options;
  for (const std::string& name : plot_names()) {
    SCOPED_TRACE(name);
    const PlotAxes axes = plot_axes(name, document_for(name), options);
    for (const auto* ticks : {&axes.x_ticks, &axes.y_ticks}) {
      const bool is_x = ticks == &axes.x_ticks;
      ASSERT_GE(ticks->size(), 3u);
      EXPECT_LE(ticks->size(), 11u);
      const double step = (*ticks)[1] - (*ticks)[0];
      const double mantissa = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
      EXPECT_TRUE(std::abs(mantissa - 1) < 1e-9 || std::abs(mantissa - 2) < 1e-9 || std::abs(mantissa - 5) < 1e-9)
          << step;
      for (std::size_t i = 0; i < ticks->size(); ++i) {
        const double v = (*ticks)[i];
        EXPECT_NEAR(v / step, std::round(v / step), 1e-9);
        EXPECT_GE(v, is_x ? axes.x_min : axes.y_min);
        EXPECT_LE(v, is_x ? axes.x_max : axes.y_max);
        if (i > 0) {
          EXPECT_NEAR(v - (*ticks)[i - 1], step, 1e-9 * step);
        }
      }
    }
  }
  using ::testing::DoubleNear;
  using ::testing::Pointwise;
  EXPECT_THAT(nice_ticks(0.0, 1.0, 5), Pointwise(DoubleNear(1e-12), std::vector<double>{0.0, 0.2, 0.4, 0.6, 0.8, 1.0}));
  EXPECT_THAT(nice_ticks(-13.0, 13.0, 5), Pointwise(DoubleNear(1e-12), std::vector<double>{-10, -5, 0, 5, 10}));
  EXPECT_THAT(nice_ticks(0.013, 0.0261, 4), Pointwise(DoubleNear(1e-12), std::vector<double>{0.015, 0.020, 0.025}));
}

TEST(Plots, MinimumNormalForceLineIsDrawnAtItsValue) {
  RenderOptions options;
  auto traj = synthetic_trajectory();
  traj["limits"]["min_normal_force"] = 50.0;  // drawn from the document
  const PlotAxes axes = plot_axes("normal-forces", traj, options);
  const Image image = render_plot("normal-forces", traj, options);
  EXPECT_LE(axes.y_min, 0.0);  // forces are shown from zero
  const int row = floor_px(axes.to_pixel({0, 50.0}).y);
  int on = 0, total = 0;
  for (int x = floor_px(axes.left) + 2; x < floor_px(axes.right) - 1; ++x, ++total)
    on += is(image, x, row, style::kTemplateLine, 40);
  EXPECT_GT(on, total / 3);  // a dashed line
  int elsewhere = 0;
  for (int x = floor_px(axes.left) + 2; x < floor_px(axes.right) - 1; ++x)
    elsewhere += is(image, x, row - 6, style::kTemplateLine, 40);
  EXPECT_LT(elsewhere, total / 20);
}

TEST(Plots, TimePlotsFollowTheData) {
  const RenderOptions options;
  const auto traj = synthetic_trajectory();
  const GaitScene scene = gait_scene_from_json(traj);
  const PlotAxes axes = plot_axes("alpha", traj, options);
  const Image image = render_plot("alpha", traj, options);
  // α at a few instants of each single support lands on the series' line
  int hits = 0, tried = 0;
  for (const GaitPhase& p : scene.phases) {
    for (std::size_t k = p.first + 5; k + 5 <= p.last; k += 17, ++tried) {
      const Vec2 q = axes.to_pixel({scene.samples[k].t, scene.samples[k].q[0]});
      bool hit = false;
      for (int dy = -1; dy <= 1; ++dy) hit = hit || is(image, floor_px(q.x), floor_px(q.y) + dy, style::kSeries[0], 25);
      hits += hit;
    }
  }
  EXPECT_GT(tried, 10);
  EXPECT_GE(hits, tried - 1);
  // the phase boundaries are marked
  const Vec2 boundary = axes.to_pixel({scene.samples[scene.phases[1].first].t, 0});
  int dashes = 0;
  for (int y = floor_px(axes.top) + 2; y < floor_px(axes.bottom) - 1; ++y)
    dashes += is(image, floor_px(boundary.x), y, style::kPhaseLine, 30);
  EXPECT_GT(dashes, 20);
}

TEST(Plots, CriterionSpeedMarksEveryFeasiblePoint) {
  const RenderOptions options;
  for (const nlohmann::json& doc : {sweeps(), synthetic_sweep(false)}) {
    const PlotAxes axes = plot_axes("criterion-speed", doc, options);
    const Image image = render_plot("criterion-speed", doc, options);
    for (const SweepSeries& series : sweeps_from_json(doc)) {
      const Rgba colour = style::kSeries[series.coulomb_friction ? 0 : 1];
      for (const SweepPoint& p : series.points) {
        if (!p.feasible) continue;
        const Vec2 q = axes.to_pixel({p.speed, p.criterion});
        EXPECT_TRUE(is(image, floor_px(q.x), floor_px(q.y), colour, 10)) << p.speed;
      }
    }
    // the infeasible speed is on the axis though it has no marker
    EXPECT_GE(axes.x_max, 0.6);
  }
}

TEST(Plots, RejectTheWrongDocument) {
  const RenderOptions options;
  EXPECT_THROW(render_plot_png("alpha", synthetic_sweep(true), options), FieldError);
  EXPECT_THROW(render_plot_png("criterion-speed", synthetic_trajectory(), options), FieldError);
  EXPECT_THROW(render_plot_png("gait", synthetic_trajectory(), options), FieldError);
}

TEST(Plots, TemplateBoundaryFollowsTheTemplatePolyline) {
  GaitLimits limits;
  limits.torque_template = {{0, 150}, {6, 150}, {12, 90}};
  limits.max_joint_rate = 10;
  const std::vector<Vec2> b = torque_template_boundary(limits);
  // (10, 110) is where the polyline is cut at the joint-rate limit; it and its mirrors are vertices
  for (const Vec2 v : {Vec2{10, 110}, Vec2{-10, 110}, Vec2{-10, -110}, Vec2{10, -110}, Vec2{6, 150}, Vec2{0, -150}}) {
    const bool found =
        std::any_of(b.begin(), b.end(), [&](Vec2 p) { return std::abs(p.x - v.x) + std::abs(p.y - v.y) < 1e-9; });
    EXPECT_TRUE(found) << v.x << "," << v.y;
  }
  for (const Vec2 p : b) EXPECT_LE(std::abs(p.x), 10.0);
}

}  // namespace
}  // namespace gaitsynth::render
