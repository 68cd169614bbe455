#include "render/chart.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "render/style.hpp"

namespace gaitsynth::render {
namespace {

struct Bounds {
  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -std::numeric_limits<double>::infinity();
  double y_lo = std::numeric_limits<double>::infinity(), y_hi = -std::numeric_limits<double>::infinity();
  // non-finite values (a point that only constrains one axis) are left out
  void add_x(double x) {
    if (std::isfinite(x)) x_lo = std::min(x_lo, x), x_hi = std::max(x_hi, x);
  }
  void add_y(double y) {
    if (std::isfinite(y)) y_lo = std::min(y_lo, y), y_hi = std::max(y_hi, y);
  }
  void add(Vec2 p) {
    add_x(p.x);
    add_y(p.y);
  }
};

Bounds data_bounds(const Chart& chart) {
  Bounds b;
  for (const ChartSeries& s : chart.series)
    for (const auto& part : s.parts)
      for (const Vec2& p : part) b.add(p);
  for (const ChartRegion& r : chart.regions)
    for (const Vec2& p : r.boundary) b.add(p);
  for (const ChartLine& l : chart.lines)
    if (l.in_range) (l.vertical ? b.add_x(l.value) : b.add_y(l.value));
  for (const Vec2& p : chart.extra_range) b.add(p);
  // empty charts and flat data still get a usable range
  const auto settle = [](double& lo, double& hi) {
    if (!std::isfinite(lo) || !std::isfinite(hi)) {
      lo = 0;
      hi = 1;
    }
    if (hi - lo < 1e-12 * std::max(1.0, std::abs(lo))) {
      const double e = std::max(0.5, 0.1 * std::abs(lo));
      lo -= e;
      hi += e;
    }
    const double pad = 0.04 * (hi - lo);
    lo -= pad;
    hi += pad;
  };
  settle(b.x_lo, b.x_hi);
  settle(b.y_lo, b.y_hi);
  return b;
}

// "−1.5": the tick's number with as many decimals as its step needs, and a true minus sign
std::string tick_label(double value, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  if (std::abs(value) < 1e-9 * step) value = 0;
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, std::abs(value));
  return (value < 0 ? std::string("\u2212") : std::string()) + text;
}

double step_of(const std::vector<double>& ticks) {
  return ticks.size() > 1 ? ticks[1] - ticks[0] : ticks.empty() || ticks[0] == 0 ? 1.0 : std::abs(ticks[0]);
}

// One legend entry: a sample of the line (or a swatch of the region) and its label.
struct LegendEntry {
  std::string label;
  Rgba colour, fill;
  std::vector<double> dash;
  double radius = 1;
  bool region = false, marker = false;
  int width = 0;  // px, sample and label
};

struct Metrics {
  int size, small, title_size, pad, tick, sample, gap, row;
  double line;  // data line widths scale with the text
};

Metrics metrics(int width, int height) {
  Metrics m;
  m.size = style::font_size(width, height);
  m.small = std::max(7, static_cast<int>(std::lround(0.9 * m.size)));
  m.title_size = static_cast<int>(std::lround(1.2 * m.size));
  m.pad = static_cast<int>(std::lround(0.7 * m.size));
  m.tick = std::max(3, static_cast<int>(std::lround(0.4 * m.size)));
  m.sample = static_cast<int>(std::lround(2.2 * m.size));
  m.gap = static_cast<int>(std::lround(0.4 * m.size));
  m.row = static_cast<int>(std::lround(1.45 * m.size));
  m.line = m.size / 13.0;
  return m;
}

double snap(double px) { return std::floor(px) + 0.5; }

std::vector<double> scaled(std::vector<double> dash, double factor) {
  for (double& d : dash) d *= factor;
  return dash;
}

// The title's size: as large as the style says, smaller when it would not fit the width.
int title_size(const Chart& chart, Font& font, int width, const Metrics& m) {
  int size = m.title_size;
  while (size > 7 && layout_text(font, chart.title, size, 1).width > width - 2 * m.pad) --size;
  return size;
}

std::vector<LegendEntry> legend_entries(const Chart& chart, Font& font, const Metrics& m) {
  std::vector<LegendEntry> entries;
  for (const ChartRegion& r : chart.regions)
    if (!r.label.empty()) entries.push_back({r.label, r.outline, r.fill, {}, 1.0, true, false});
  for (const ChartSeries& s : chart.series)
    if (!s.label.empty()) entries.push_back({s.label, s.colour, s.colour, s.dash, s.radius, false, s.markers});
  for (const ChartLine& l : chart.lines)
    if (!l.label.empty()) entries.push_back({l.label, l.colour, l.colour, l.dash, l.radius, false, false});
  for (LegendEntry& e : entries) e.width = m.sample + m.gap + layout_text(font, e.label, m.small).width;
  return entries;
}

// Rows of legend entries that fit the width.
std::vector<std::vector<std::size_t>> legend_rows(const std::vector<LegendEntry>& entries, int available,
                                                  const Metrics& m) {
  std::vector<std::vector<std::size_t>> rows;
  int used = 0;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const int w = entries[i].width + (rows.empty() || rows.back().empty() ? 0 : 2 * m.gap + m.size);
    if (rows.empty() || used + w > available) {
      rows.push_back({i});
      used = entries[i].width;
    } else {
      rows.back().push_back(i);
      used += w;
    }
  }
  return rows;
}

int legend_row_width(const std::vector<LegendEntry>& entries, const std::vector<std::size_t>& row, const Metrics& m) {
  int w = 0;
  for (std::size_t k = 0; k < row.size(); ++k) w += entries[row[k]].width + (k ? 2 * m.gap + m.size : 0);
  return w;
}

int top_margin(const Chart& chart, Font& font, int width, const Metrics& m) {
  int top = m.pad;
  const int ts = title_size(chart, font, width, m);
  if (!chart.title.empty()) top += font.ascent(ts, 1) + font.descent(ts, 1) + m.pad / 2;
  const auto rows = legend_rows(legend_entries(chart, font, m), width - 2 * m.pad, m);
  top += static_cast<int>(rows.size()) * m.row + m.pad / 2;
  return top;
}

}  // namespace

std::vector<double> nice_ticks(double lo, double hi, int count) {
  if (!(hi > lo)) hi = lo + 1;
  count = std::max(1, count);
  const double raw = (hi - lo) / count;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / magnitude;
  const double step = (f < 1.5 ? 1.0 : f < 3.0 ? 2.0 : f < 7.0 ? 5.0 : 10.0) * magnitude;
  // the multiples of the step inside [lo, hi]
  const long first = static_cast<long>(std::ceil(lo / step - 1e-9));
  const long last = static_cast<long>(std::floor(hi / step + 1e-9));
  std::vector<double> ticks;
  for (long k = first; k <= last; ++k) ticks.push_back(k * step);
  if (ticks.size() < 2 && count < 64) return nice_ticks(lo, hi, 2 * count);  // at least two labelled ticks
  return ticks;
}

PlotAxes layout_chart(const Chart& chart, Font& font, int width, int height) {
  const Metrics m = metrics(width, height);
  const Bounds b = data_bounds(chart);
  const int line_h = font.ascent(m.size) + font.descent(m.size);
  const int small_h = font.ascent(m.small) + font.descent(m.small);
  const double top = top_margin(chart, font, width, m);
  const double bottom_margin = m.tick + m.pad / 3 + small_h + m.pad / 2 + (chart.x_title.empty() ? 0 : line_h) + m.pad;

  PlotAxes axes;
  double left = m.pad + line_h + 4 * m.size;  // a first guess, refined below from the tick labels
  double right_margin = m.pad + m.size;
  for (int pass = 0; pass < 2; ++pass) {
    const double box_w = std::max(10.0, width - right_margin - left);
    const double box_h = std::max(10.0, height - bottom_margin - top);
    axes.x_ticks = nice_ticks(b.x_lo, b.x_hi, std::clamp(static_cast<int>(box_w / (5.5 * m.size)), 2, 10));
    axes.y_ticks = nice_ticks(b.y_lo, b.y_hi, std::clamp(static_cast<int>(box_h / (3.2 * m.size)), 2, 10));
    int label_w = 0;
    for (double y : axes.y_ticks)
      label_w = std::max(label_w, layout_text(font, tick_label(y, step_of(axes.y_ticks)), m.small).width);
    left = m.pad + (chart.y_title.empty() ? 0 : line_h + m.pad / 2) + label_w + m.tick + m.pad / 3;
    const int last_w = layout_text(font, tick_label(axes.x_ticks.back(), step_of(axes.x_ticks)), m.small).width;
    right_margin = std::max<double>(m.pad, last_w / 2 + 2);
  }
  axes.x_min = b.x_lo;
  axes.x_max = b.x_hi;
  axes.y_min = b.y_lo;
  axes.y_max = b.y_hi;
  axes.left = snap(left);
  axes.right = snap(width - right_margin - 1);
  axes.top = snap(top);
  axes.bottom = snap(height - bottom_margin - 1);
  return axes;
}

DrawList draw_chart(const Chart& chart, const PlotAxes& axes, Font& font, int width, int height) {
  const Metrics m = metrics(width, height);
  DrawList list(width, height, style::kBackground);
  const auto px = [&](Vec2 p) { return axes.to_pixel(p); };
  const auto map = [&](const std::vector<Vec2>& points) {
    std::vector<Vec2> out;
    out.reserve(points.size());
    for (const Vec2& p : points) out.push_back(px(p));
    return out;
  };

  // grid at the ticks
  for (double x : axes.x_ticks) {
    const double p = snap(px({x, 0}).x);
    if (p > axes.left + 1 && p < axes.right - 1) list.segment({p, axes.top}, {p, axes.bottom}, 0.5, style::kGrid);
  }
  for (double y : axes.y_ticks) {
    const double p = snap(px({0, y}).y);
    if (p > axes.top + 1 && p < axes.bottom - 1) list.segment({axes.left, p}, {axes.right, p}, 0.5, style::kGrid);
  }

  for (const ChartRegion& r : chart.regions) {
    for (const auto& piece : r.convex_pieces) list.convex_polygon(map(piece), r.fill);
    std::vector<Vec2> boundary = map(r.boundary);
    if (!boundary.empty()) boundary.push_back(boundary.front());
    list.polyline(boundary, std::max(1.0, m.line), r.outline);
  }

  for (const ChartSpan& span : chart.spans) {
    const double x0 = px({span.from, 0}).x, x1 = px({span.to, 0}).x;
    const TextLine text = layout_text(font, span.label, m.small);
    if (text.width + 4 < x1 - x0)
      draw_text(list, font, span.label, {0.5 * (x0 + x1), axes.top + m.pad / 2}, m.small, style::kPhaseLine,
                Anchor::centre, VAnchor::top);
  }

  for (const ChartLine& l : chart.lines) {
    if (l.vertical) {
      const double p = px({l.value, 0}).x;
      list.polyline({{p, axes.top}, {p, axes.bottom}}, l.radius * m.line, l.colour, scaled(l.dash, m.line));
    } else {
      const double p = px({0, l.value}).y;
      list.polyline({{axes.left, p}, {axes.right, p}}, l.radius * m.line, l.colour, scaled(l.dash, m.line));
    }
  }

  for (const ChartSeries& s : chart.series) {
    for (const auto& part : s.parts) {
      const std::vector<Vec2> points = map(part);
      list.polyline(points, s.radius * m.line, s.colour, scaled(s.dash, m.line));
      if (s.markers)
        for (const Vec2& p : points) list.disc(p, (2.6 * s.radius + 1.0) * m.line, s.colour);
    }
  }

  // the frame, ticks and numbers
  list.segment({axes.left, axes.top}, {axes.right, axes.top}, 0.5, style::kAxis);
  list.segment({axes.left, axes.bottom}, {axes.right, axes.bottom}, 0.5, style::kAxis);
  list.segment({axes.left, axes.top}, {axes.left, axes.bottom}, 0.5, style::kAxis);
  list.segment({axes.right, axes.top}, {axes.right, axes.bottom}, 0.5, style::kAxis);
  const double x_step = step_of(axes.x_ticks), y_step = step_of(axes.y_ticks);
  for (double x : axes.x_ticks) {
    const double p = snap(px({x, 0}).x);
    list.segment({p, axes.bottom}, {p, axes.bottom + m.tick}, 0.5, style::kAxis);
    draw_text(list, font, tick_label(x, x_step), {p, axes.bottom + m.tick + m.pad / 3}, m.small, style::kText,
              Anchor::centre, VAnchor::top);
  }
  int label_w = 0;
  for (double y : axes.y_ticks) {
    const double p = snap(px({0, y}).y);
    list.segment({axes.left - m.tick, p}, {axes.left, p}, 0.5, style::kAxis);
    const std::string label = tick_label(y, y_step);
    label_w = std::max(label_w, layout_text(font, label, m.small).width);
    draw_text(list, font, label, {axes.left - m.tick - m.pad / 3, p}, m.small, style::kText, Anchor::right,
              VAnchor::middle);
  }

  // titles
  const int small_h = font.ascent(m.small) + font.descent(m.small);
  if (!chart.x_title.empty())
    draw_text(list, font, chart.x_title,
              {0.5 * (axes.left + axes.right), axes.bottom + m.tick + m.pad / 3 + small_h + m.pad / 2}, m.size,
              style::kText, Anchor::centre, VAnchor::top);
  if (!chart.y_title.empty())
    draw_text(list, font, chart.y_title,
              {axes.left - m.tick - m.pad / 3 - label_w - m.pad / 2, 0.5 * (axes.top + axes.bottom)}, m.size,
              style::kText, Anchor::centre, VAnchor::bottom, 0, true);
  double y = m.pad;
  if (!chart.title.empty()) {
    const int ts = title_size(chart, font, width, m);
    draw_text(list, font, chart.title, {0.5 * width, y}, ts, style::kText, Anchor::centre, VAnchor::top, 1);
    y += font.ascent(ts, 1) + font.descent(ts, 1) + m.pad / 2;
  }

  // legend rows, centred
  const std::vector<LegendEntry> entries = legend_entries(chart, font, m);
  for (const auto& row : legend_rows(entries, width - 2 * m.pad, m)) {
    double x = 0.5 * (width - legend_row_width(entries, row, m));
    const double mid = y + 0.5 * m.row;
    for (std::size_t i : row) {
      const LegendEntry& e = entries[i];
      if (e.region) {
        list.rect(x, mid - 0.4 * m.size, x + m.sample, mid + 0.4 * m.size, e.fill);
        list.polyline({{x, mid - 0.4 * m.size},
                       {x + m.sample, mid - 0.4 * m.size},
                       {x + m.sample, mid + 0.4 * m.size},
                       {x, mid + 0.4 * m.size},
                       {x, mid - 0.4 * m.size}},
                      1.0, e.colour);
      } else {
        list.polyline({{x, mid}, {x + m.sample, mid}}, std::max(1.0, e.radius) * m.line, e.colour,
                      scaled(e.dash, m.line));
        if (e.marker) list.disc({x + 0.5 * m.sample, mid}, (2.6 * e.radius + 1.0) * m.line, e.colour);
      }
      draw_text(list, font, e.label, {x + m.sample + m.gap, mid}, m.small, style::kText, Anchor::left, VAnchor::middle);
      x += e.width + 2 * m.gap + m.size;
    }
    y += m.row;
  }
  return list;
}

}  // namespace gaitsynth::render
