// Study plots (render/study_plots.hpp): the heatmap's cells land where its axes say, in the colour
// of their C_Γ or of their limiting constraint; the curves and the frontier carry the data.
#include <gtest/gtest.h>

#include <cmath>

#include "render/render.hpp"
#include "render/study_plots.hpp"
#include "tests/render/render_test_support.hpp"

namespace gaitsynth::render {
namespace {

using nlohmann::json;
using testing::decode_png;
using testing::distance;

// 3 torso masses × 2 femur lengths × 2 speeds; C_Γ = 1000 m + 2000 l + 3000 v; the cell (14 kg,
// 0.45 m) is infeasible at 0.4 m/s (knee torque), (10 kg, 0.45 m) at both speeds (speed).
json cells_document() {
  const std::vector<double> masses = {10, 12, 14}, lengths = {0.35, 0.45}, speeds = {0.3, 0.4};
  json cells = json::array();
  int index = 0;
  for (double m : masses)
    for (double l : lengths)
      for (double v : speeds) {
        json c = {{"index", index++}, {"values", {{"robot.links.torso.mass", m}, {"robot.links.femur.length", l}}}, {"speed", v},
                  {"status", "succeeded"}};
        const bool knee = m == 14 && l == 0.45 && v == 0.4, slow = m == 10 && l == 0.45;
        c["feasible"] = !(knee || slow);
        c["criterion"] = 1000 * m + 2000 * l + 3000 * v;
        if (knee) c["limiting_constraint"] = "torque_template.leg2_knee";
        if (slow) c["limiting_constraint"] = "speed";
        cells.push_back(c);
      }
  return {{"axes", {{{"field", "robot.links.torso.mass"}, {"values", masses}}, {{"field", "robot.links.femur.length"}, {"values", lengths}}}},
          {"speeds", speeds},
          {"cells", cells}};
}

TEST(StudyPlots, TheHeatmapColoursEachCellByItsCriterionOrItsLimitingConstraint) {
  RenderOptions o;
  o.width = 480;
  o.height = 360;
  StudyPlotQuery q;
  q.speed = 0.4;
  const json doc = cells_document();
  const PlotAxes axes = study_plot_axes("heatmap", doc, q, o);
  const Image image = decode_png(render_study_plot_png("heatmap", doc, q, o));
  // the feasible cells at 0.4 m/s span C_Γ 11900 (10 kg, 0.35 m) to 15900 (14 kg, 0.35 m)
  const double lo = 1000 * 10 + 2000 * 0.35 + 1200, hi = 1000 * 14 + 2000 * 0.35 + 1200;
  const auto sample = [&](double m, double l) {
    // off the centre (grid lines and the cross run through it), inside the cell (2 kg × 0.1 m)
    const Vec2 p = axes.to_pixel({m + 0.6, l + 0.01});
    return image.at(static_cast<int>(p.x), static_cast<int>(p.y));
  };
  EXPECT_LE(distance(sample(10, 0.35), criterion_colour(0)), 3);
  EXPECT_LE(distance(sample(14, 0.35), criterion_colour(1)), 3);
  EXPECT_LE(distance(sample(12, 0.35), criterion_colour((1000 * 12 + 700 + 1200 - lo) / (hi - lo))), 3);
  EXPECT_LE(distance(sample(12, 0.45), criterion_colour((1000 * 12 + 900 + 1200 - lo) / (hi - lo))), 3);
  // infeasible: the constraints in name order, "speed" before "torque_template.leg2_knee"
  EXPECT_LE(distance(sample(10, 0.45), constraint_colour(0)), 3);
  EXPECT_LE(distance(sample(14, 0.45), constraint_colour(1)), 3);
  // and crossed: the cross's dark line crosses the cell's diagonal
  const Vec2 a = axes.to_pixel({14 - 0.4, 0.45 - 0.02}), b = axes.to_pixel({14 + 0.4, 0.45 + 0.02});
  int dark = 0;
  for (int i = 0; i <= 20; ++i) {
    const auto p = image.at(static_cast<int>(a.x + (b.x - a.x) * i / 20), static_cast<int>(a.y + (b.y - a.y) * i / 20));
    dark += p[0] < 90 && p[1] < 90 && p[2] < 90;
  }
  EXPECT_GE(dark, 3);
  EXPECT_LE(dark, 20);
  // the axes cover the cells' edges (9 to 15 kg, 0.3 to 0.5 m)
  EXPECT_LE(axes.x_min, 9);
  EXPECT_GE(axes.x_max, 15);
  EXPECT_LE(axes.y_min, 0.3);
  EXPECT_GE(axes.y_max, 0.5);

  // at 0.3 m/s the (14 kg, 0.45 m) cell is feasible, the highest C_Γ
  q.speed = 0.3;
  const PlotAxes axes3 = study_plot_axes("heatmap", doc, q, o);
  const Image image3 = decode_png(render_study_plot_png("heatmap", doc, q, o));
  const Vec2 p = axes3.to_pixel({14.6, 0.46});
  EXPECT_LE(distance(image3.at(static_cast<int>(p.x), static_cast<int>(p.y)), criterion_colour(1)), 3);
}

TEST(StudyPlots, CurvesAndFrontierCarryTheCells) {
  const json doc = cells_document();
  StudyPlotQuery q;
  const Chart curves = study_chart("curves", doc, q);
  // one curve per torso mass, at the first femur length: both speeds feasible except for none
  ASSERT_EQ(curves.series.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    ASSERT_EQ(curves.series[k].parts.size(), 1u);
    const auto& pts = curves.series[k].parts[0];
    ASSERT_EQ(pts.size(), 2u);
    const double m = 10 + 2.0 * static_cast<double>(k);
    EXPECT_DOUBLE_EQ(pts[0].x, 0.3);
    EXPECT_DOUBLE_EQ(pts[0].y, 1000 * m + 700 + 900);
    EXPECT_DOUBLE_EQ(pts[1].y, 1000 * m + 700 + 1200);
  }
  q.axis = "robot.links.femur.length";
  const Chart by_length = study_chart("curves", doc, q);
  ASSERT_EQ(by_length.series.size(), 2u);
  // at 10 kg the 0.45 m femur is infeasible at both speeds: an empty curve
  EXPECT_TRUE(by_length.series[1].parts.empty());

  // frontier over the femur length at 10 kg: 0.4 m/s for 0.35 m, nothing for 0.45 m
  const Chart f = study_chart("frontier", doc, q);
  ASSERT_EQ(f.series.size(), 1u);
  ASSERT_EQ(f.series[0].parts.size(), 1u);
  ASSERT_EQ(f.series[0].parts[0].size(), 1u);
  EXPECT_DOUBLE_EQ(f.series[0].parts[0][0].x, 0.35);
  EXPECT_DOUBLE_EQ(f.series[0].parts[0][0].y, 0.4);
  // over the mass at 0.35 m: 0.4 m/s everywhere
  q.axis.clear();
  const Chart fm = study_chart("frontier", doc, q);
  ASSERT_EQ(fm.series[0].parts[0].size(), 3u);
  for (const Vec2& v : fm.series[0].parts[0]) EXPECT_DOUBLE_EQ(v.y, 0.4);

  // drawn: the marker of the 12 kg curve at 0.4 m/s is in that curve's colour
  RenderOptions o;
  const PlotAxes axes = study_plot_axes("curves", doc, StudyPlotQuery{}, o);
  const Image image = decode_png(render_study_plot_png("curves", doc, StudyPlotQuery{}, o));
  const Vec2 p = axes.to_pixel({0.4, 12000 + 700 + 1200});
  EXPECT_LE(distance(image.at(static_cast<int>(p.x), static_cast<int>(p.y)), curves.series[1].colour), 10);
}

TEST(StudyPlots, BadQueriesNameTheirField) {
  const json doc = cells_document();
  const auto field_of = [&](const std::string& name, StudyPlotQuery q) {
    try {
      study_chart(name, doc, q);
    } catch (const FieldError& e) {
      return e.field();
    }
    return std::string("accepted");
  };
  StudyPlotQuery q;
  q.x = "robot.gravity";
  EXPECT_EQ(field_of("heatmap", q), "x");
  q = {};
  q.speed = 0.35;
  EXPECT_EQ(field_of("heatmap", q), "speed");
  q = {};
  q.y = "robot.links.torso.mass";
  EXPECT_EQ(field_of("heatmap", q), "y");
  EXPECT_EQ(field_of("pie", {}), "plot");
  EXPECT_EQ(field_of("heatmap", {}), "accepted");
  EXPECT_EQ(field_of("frontier", {}), "accepted");
  // a study of one axis has no heatmap: it needs a second
  json one_axis = doc;
  one_axis["axes"].erase(1);
  try {
    study_chart("heatmap", one_axis, {});
    FAIL();
  } catch (const FieldError& e) {
    EXPECT_EQ(e.field(), "y");
  }
  try {
    study_chart("heatmap", json::object(), {});
    FAIL();
  } catch (const FieldError& e) {
    EXPECT_EQ(e.field(), "cells");
  }
}

}  // namespace
}  // namespace gaitsynth::render
