#include "render/study_plots.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "render/sim_render.hpp"
#include "render/style.hpp"

namespace gaitsynth::render {

using json = nlohmann::json;

namespace {

struct Cell {
  std::vector<double> values;  // in the order of the axes
  double speed = 0;
  bool has_result = false, feasible = false;
  double criterion = std::nan("");
  std::string limiting;
};

struct Study {
  std::vector<std::string> fields;
  std::vector<std::vector<double>> values;
  std::vector<double> speeds;
  std::vector<Cell> cells;
};

Study read_study(const json& doc) {
  if (!doc.is_object()) throw FieldError("cells", "must be a JSON object");
  Study s;
  try {
    for (const json& a : doc.at("axes")) {
      s.fields.push_back(a.at("field").get<std::string>());
      s.values.push_back(a.at("values").get<std::vector<double>>());
    }
    s.speeds = doc.at("speeds").get<std::vector<double>>();
    for (const json& c : doc.at("cells")) {
      Cell cell;
      for (const std::string& f : s.fields) cell.values.push_back(c.at("values").at(f).get<double>());
      cell.speed = c.at("speed").get<double>();
      cell.has_result = c.contains("feasible") && c["feasible"].is_boolean();
      if (cell.has_result) {
        cell.feasible = c["feasible"].get<bool>();
        if (c.contains("criterion") && c["criterion"].is_number()) cell.criterion = c["criterion"].get<double>();
        if (c.contains("limiting_constraint") && c["limiting_constraint"].is_string())
          cell.limiting = c["limiting_constraint"].get<std::string>();
      }
      s.cells.push_back(std::move(cell));
    }
  } catch (const json::exception& e) {
    throw FieldError("cells", std::string("not a study's cells document: ") + e.what());
  }
  return s;
}

std::size_t axis_of(const Study& s, const std::string& field, std::size_t fallback, const char* query_name) {
  if (field.empty()) {
    if (fallback >= s.fields.size())
      throw FieldError(query_name, "the study has " + std::to_string(s.fields.size()) + " axes; this plot needs " +
                                       std::to_string(fallback + 1));
    return fallback;
  }
  for (std::size_t i = 0; i < s.fields.size(); ++i)
    if (s.fields[i] == field) return i;
  std::string known;
  for (const std::string& f : s.fields) known += (known.empty() ? "" : ", ") + f;
  throw FieldError(query_name, "\"" + field.substr(0, 80) + "\" is not an axis of this study (" + known + ")");
}

// The other axes at their first value.
bool at_first_values(const Study& s, const Cell& c, const std::vector<std::size_t>& free_axes) {
  for (std::size_t d = 0; d < s.fields.size(); ++d)
    if (std::find(free_axes.begin(), free_axes.end(), d) == free_axes.end() && c.values[d] != s.values[d].front()) return false;
  return true;
}

// Edges of the cells along one axis: midway between neighbouring values.
std::vector<double> edges(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  std::vector<double> e;
  const double half = v.size() > 1 ? 0.5 * (v[1] - v[0]) : std::max(0.05 * std::abs(v[0]), 0.5);
  e.push_back(v.front() - half);
  for (std::size_t i = 1; i < v.size(); ++i) e.push_back(0.5 * (v[i - 1] + v[i]));
  const double last = v.size() > 1 ? 0.5 * (v[v.size() - 1] - v[v.size() - 2]) : half;
  e.push_back(v.back() + last);
  return e;
}

// Field and constraint names as text: the label markup (text.hpp) would make "_x" a subscript;
// "_{_}" draws the underscore itself.
std::string plain(const std::string& text) {
  std::string out;
  for (char c : text) out += c == '_' ? std::string("_{_}") : std::string(1, c);
  return out;
}

std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", v);
  return text;
}

Chart heatmap(const Study& s, const StudyPlotQuery& q) {
  const std::size_t ax = axis_of(s, q.x, 0, "x"), ay = axis_of(s, q.y, 1, "y");
  if (ax == ay) throw FieldError("y", "must be another axis than x");
  const double speed = q.speed.value_or(s.speeds.front());
  if (std::find(s.speeds.begin(), s.speeds.end(), speed) == s.speeds.end())
    throw FieldError("speed", number(speed) + " m/s is not a speed of this study");
  std::vector<const Cell*> shown;
  double lo = INFINITY, hi = -INFINITY;
  std::set<std::string> constraints;
  for (const Cell& c : s.cells) {
    if (c.speed != speed || !at_first_values(s, c, {ax, ay})) continue;
    shown.push_back(&c);
    if (c.has_result && c.feasible && std::isfinite(c.criterion)) lo = std::min(lo, c.criterion), hi = std::max(hi, c.criterion);
    if (c.has_result && !c.feasible) constraints.insert(c.limiting.empty() ? "undefined" : c.limiting);
  }
  const std::vector<std::string> names(constraints.begin(), constraints.end());
  const std::vector<double> ex = edges(s.values[ax]), ey = edges(s.values[ay]);
  std::vector<double> xs = s.values[ax], ys = s.values[ay];
  std::sort(xs.begin(), xs.end());
  std::sort(ys.begin(), ys.end());
  Chart chart;
  chart.title = "C_{Γ} at " + number(speed) + " m/s";
  chart.x_title = plain(s.fields[ax]);
  chart.y_title = plain(s.fields[ay]);
  ChartSeries crosses;
  crosses.colour = style::kAxis;
  crosses.radius = 1.0;
  for (const Cell* c : shown) {
    const std::size_t i = static_cast<std::size_t>(std::lower_bound(xs.begin(), xs.end(), c->values[ax]) - xs.begin());
    const std::size_t j = static_cast<std::size_t>(std::lower_bound(ys.begin(), ys.end(), c->values[ay]) - ys.begin());
    const double x0 = ex[i], x1 = ex[i + 1], y0 = ey[j], y1 = ey[j + 1];
    ChartRegion r;
    if (!c->has_result) {
      r.fill = kNoResultColour;
    } else if (c->feasible) {
      r.fill = criterion_colour(hi > lo ? (c->criterion - lo) / (hi - lo) : 0.5);
    } else {
      const std::string n = c->limiting.empty() ? "undefined" : c->limiting;
      r.fill = constraint_colour(static_cast<std::size_t>(std::find(names.begin(), names.end(), n) - names.begin()));
      // a cross over the cell, inset so that it does not touch its neighbours
      const double dx = 0.3 * (x1 - x0), dy = 0.3 * (y1 - y0);
      crosses.parts.push_back({{x0 + dx, y0 + dy}, {x1 - dx, y1 - dy}});
      crosses.parts.push_back({{x0 + dx, y1 - dy}, {x1 - dx, y0 + dy}});
    }
    r.outline = r.fill;
    r.convex_pieces.push_back({{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}});
    chart.regions.push_back(std::move(r));
  }
  chart.extra_range = {{ex.front(), ey.front()}, {ex.back(), ey.back()}};
  // the legend: the colour scale's ends and each limiting constraint
  if (std::isfinite(lo)) {
    chart.regions.push_back({"C_{Γ} " + number(lo), criterion_colour(0), criterion_colour(0), {}, {}});
    chart.regions.push_back({"C_{Γ} " + number(hi), criterion_colour(1), criterion_colour(1), {}, {}});
  }
  for (std::size_t k = 0; k < names.size(); ++k)
    chart.regions.push_back({"× " + plain(names[k]), constraint_colour(k), constraint_colour(k), {}, {}});
  if (!crosses.parts.empty()) chart.series.push_back(std::move(crosses));
  return chart;
}

Chart curves(const Study& s, const StudyPlotQuery& q) {
  const std::size_t a = axis_of(s, q.axis, 0, "axis");
  Chart chart;
  chart.title = "C_{Γ} versus speed, by " + plain(s.fields[a]);
  chart.x_title = "speed v (m/s)";
  chart.y_title = "criterion C_{Γ} (N²·m·s)";
  for (std::size_t k = 0; k < s.values[a].size(); ++k) {
    ChartSeries series;
    series.label = plain(s.fields[a]) + " = " + number(s.values[a][k]);
    series.colour = k < style::kSeries.size() ? style::kSeries[k] : style::mix(style::kSeries[k % 4], style::kAxis, 0.4);
    series.markers = true;
    series.radius = 1.1;
    std::vector<std::pair<double, double>> points;
    for (const Cell& c : s.cells)
      if (c.values[a] == s.values[a][k] && at_first_values(s, c, {a}) && c.has_result && c.feasible && std::isfinite(c.criterion))
        points.push_back({c.speed, c.criterion});
    std::sort(points.begin(), points.end());
    std::vector<Vec2> part;
    for (const auto& [v, cg] : points) part.push_back({v, cg});
    if (!part.empty()) series.parts.push_back(std::move(part));
    chart.series.push_back(std::move(series));
  }
  for (double v : s.speeds) chart.extra_range.push_back({v, std::nan("")});
  return chart;
}

Chart frontier(const Study& s, const StudyPlotQuery& q) {
  const std::size_t a = axis_of(s, q.axis, 0, "axis");
  Chart chart;
  chart.title = "Highest feasible speed, by " + plain(s.fields[a]);
  chart.x_title = plain(s.fields[a]);
  chart.y_title = "speed v (m/s)";
  ChartSeries series;
  series.label = "highest feasible speed of the study's speeds";
  series.colour = style::kSeries[0];
  series.markers = true;
  series.radius = 1.1;
  std::vector<double> xs = s.values[a];
  std::sort(xs.begin(), xs.end());
  std::vector<Vec2> part;
  for (double x : xs) {
    double best = -INFINITY;
    for (const Cell& c : s.cells)
      if (c.values[a] == x && at_first_values(s, c, {a}) && c.has_result && c.feasible) best = std::max(best, c.speed);
    if (std::isfinite(best)) {
      part.push_back({x, best});
    } else if (!part.empty()) {  // no feasible speed at all: a gap in the line
      series.parts.push_back(std::move(part));
      part.clear();
    }
    chart.extra_range.push_back({x, std::nan("")});
  }
  if (!part.empty()) series.parts.push_back(std::move(part));
  chart.series.push_back(std::move(series));
  for (double v : s.speeds) chart.extra_range.push_back({std::nan(""), v});
  return chart;
}

}  // namespace

const std::vector<std::string>& study_plot_names() {
  static const std::vector<std::string> names = {"heatmap", "curves", "frontier"};
  return names;
}

Rgba criterion_colour(double t) {
  t = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0);
  constexpr Rgba low{48, 18, 120}, mid{33, 145, 140}, high{250, 225, 40};
  return t < 0.5 ? style::mix(low, mid, 2 * t) : style::mix(mid, high, 2 * t - 1);
}

Rgba constraint_colour(std::size_t k) {
  static constexpr std::array<Rgba, 6> palette{{{214, 39, 40}, {255, 127, 14}, {227, 119, 194}, {140, 86, 75}, {188, 189, 34}, {23, 190, 207}}};
  return palette[k % palette.size()];
}

Chart study_chart(const std::string& name, const json& cells, const StudyPlotQuery& query) {
  const Study s = read_study(cells);
  if (s.speeds.empty()) throw FieldError("cells", "the study has no speeds");
  if (name == "heatmap") return heatmap(s, query);
  if (name == "curves") return curves(s, query);
  if (name == "frontier") return frontier(s, query);
  throw FieldError("plot", "\"" + name.substr(0, 40) + "\" is not a study plot (heatmap, curves, frontier)");
}

PlotAxes study_plot_axes(const std::string& name, const json& cells, const StudyPlotQuery& query, const RenderOptions& options) {
  validate(options);
  return layout_chart(study_chart(name, cells, query), thread_font(), options.width, options.height);
}

Image render_study_plot(const std::string& name, const json& cells, const StudyPlotQuery& query, const RenderOptions& options) {
  validate(options);
  const Chart chart = study_chart(name, cells, query);
  Font& font = thread_font();
  const PlotAxes axes = layout_chart(chart, font, options.width, options.height);
  return draw_image(draw_chart(chart, axes, font, options.width, options.height), options);
}

std::vector<std::uint8_t> render_study_plot_png(const std::string& name, const json& cells, const StudyPlotQuery& query,
                                                const RenderOptions& options) {
  return encode_png(render_study_plot(name, cells, query, options));
}

}  // namespace gaitsynth::render
