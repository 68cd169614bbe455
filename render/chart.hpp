// A generic x-y chart: real axes with ticks at round values and their numbers, axis titles with
// units, a legend, a title; series as polylines (broken into parts) with optional markers, filled
// regions (the motor template), reference lines and labelled spans (the gait phases).
#pragma once

#include <string>
#include <vector>

#include "render/draw_list.hpp"
#include "render/render.hpp"
#include "render/text.hpp"

namespace gaitsynth::render {

struct ChartSeries {
  std::string label;  // markup (text.hpp); empty: not in the legend
  Rgba colour;
  std::vector<std::vector<Vec2>> parts;  // data coordinates; each part is drawn joined
  std::vector<double> dash;              // {on, off} in px, empty for solid
  double radius = 1.0;                   // px, half the line width
  bool markers = false;                  // a disc at every point
};

struct ChartRegion {
  std::string label;
  Rgba fill, outline;
  std::vector<std::vector<Vec2>> convex_pieces;  // filled, data coordinates
  std::vector<Vec2> boundary;                    // closed outline, data coordinates
};

struct ChartLine {
  bool vertical = false;  // x = value, else y = value
  double value = 0;
  std::string label;  // empty: not in the legend
  Rgba colour;
  std::vector<double> dash;
  double radius = 0.75;
  bool in_range = true;  // whether the axes must include the value
};

struct ChartSpan {
  double from = 0, to = 0;  // x, data
  std::string label;        // written at the top of the axes box when it fits
};

struct Chart {
  std::string title, x_title, y_title;
  std::vector<ChartRegion> regions;
  std::vector<ChartLine> lines;
  std::vector<ChartSeries> series;
  std::vector<ChartSpan> spans;
  std::vector<Vec2> extra_range;  // points the axes must include (e.g. y = 0)
};

// Where the axes go for this chart on a width×height image.
PlotAxes layout_chart(const Chart& chart, Font& font, int width, int height);
DrawList draw_chart(const Chart& chart, const PlotAxes& axes, Font& font, int width, int height);

// Round tick values covering [lo, hi] with about `count` intervals: steps of 1, 2 or 5 × 10^k.
std::vector<double> nice_ticks(double lo, double hi, int count);

}  // namespace gaitsynth::render
