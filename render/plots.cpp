#include "render/plots.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <fmt/format.h>

#include "render/style.hpp"

namespace gaitsynth::render {
namespace {

std::string speed_suffix(const GaitScene& scene) {
  return fmt::format(", v = {:.2f} m/s", scene.speed);
}

const char* phase_label(Support support) {
  switch (support) {
    case Support::a:
      return "SS a";
    case Support::b:
      return "SS b";
    case Support::both:
      return "DS";
  }
  return "";
}

// Time plots share the phases: a labelled span each, a dashed line at each boundary.
void add_phases(Chart& chart, const GaitScene& scene) {
  for (std::size_t i = 0; i < scene.phases.size(); ++i) {
    const GaitPhase& p = scene.phases[i];
    chart.spans.push_back({scene.samples[p.first].t, scene.samples[p.last].t, phase_label(p.support)});
    if (i > 0) {
      ChartLine line;
      line.vertical = true;
      line.value = scene.samples[p.first].t;
      line.colour = style::kPhaseLine;
      line.dash = {4, 3};
      line.radius = 0.5;
      chart.lines.push_back(line);
    }
  }
}

// One series through point(sample), a part per phase: broken at the phase boundaries, where
// forces and accelerations really jump. Phases where keep(phase) is false are left out.
template <typename Point, typename Keep>
ChartSeries phase_series(const GaitScene& scene, std::string label, Rgba colour, Point point, Keep keep) {
  ChartSeries s;
  s.label = std::move(label);
  s.colour = colour;
  s.radius = 1.1;
  for (const GaitPhase& p : scene.phases) {
    if (!keep(p)) continue;
    std::vector<Vec2> part;
    for (std::size_t k = p.first; k <= p.last; ++k) part.push_back(point(scene.samples[k]));
    s.parts.push_back(std::move(part));
  }
  return s;
}

// f(sample) versus time.
template <typename F>
ChartSeries time_series(const GaitScene& scene, std::string label, Rgba colour, F value) {
  return phase_series(scene, std::move(label), colour, [&](const GaitSample& x) { return Vec2{x.t, value(x)}; },
                      [](const GaitPhase&) { return true; });
}

// A chart against time, its phases marked.
Chart time_chart(const GaitScene& scene, const std::string& title, const char* y_title) {
  Chart chart;
  chart.title = title + speed_suffix(scene);
  chart.x_title = "time t (s)";
  chart.y_title = y_title;
  add_phases(chart, scene);
  return chart;
}

// Γmax(ω), piecewise linear through the template's points, held beyond its ends.
double template_torque(const GaitLimits& limits, double omega) {
  const auto& t = limits.torque_template;
  if (omega <= t.front()[0]) return t.front()[1];
  for (std::size_t i = 1; i < t.size(); ++i)
    if (omega <= t[i][0]) {
      const double u = (omega - t[i - 1][0]) / (t[i][0] - t[i - 1][0]);
      return t[i - 1][1] + u * (t[i][1] - t[i - 1][1]);
    }
  return t.back()[1];
}

// The template's upper-right curve from ω = 0 to ω = max_joint_rate.
std::vector<Vec2> template_curve(const GaitLimits& limits) {
  const double w_max = limits.max_joint_rate;
  std::vector<Vec2> curve{{0.0, template_torque(limits, 0.0)}};
  for (const auto& p : limits.torque_template)
    if (p[0] > 0 && p[0] < w_max) curve.push_back({p[0], p[1]});
  curve.push_back({w_max, template_torque(limits, w_max)});
  return curve;
}

}  // namespace

std::vector<Vec2> torque_template_boundary(const GaitLimits& limits) {
  const std::vector<Vec2> v = template_curve(limits);
  std::vector<Vec2> boundary;
  for (auto it = v.rbegin(); it != v.rend(); ++it) boundary.push_back({it->x, it->y});
  for (std::size_t i = 1; i < v.size(); ++i) boundary.push_back({-v[i].x, v[i].y});
  for (auto it = v.rbegin(); it != v.rend(); ++it) boundary.push_back({-it->x, -it->y});
  for (std::size_t i = 1; i < v.size(); ++i) boundary.push_back({v[i].x, -v[i].y});
  return boundary;
}

Chart torque_velocity_chart(const GaitScene& scene, const GaitLimits& limits) {
  Chart chart;
  chart.title = "Motor torque versus joint velocity" + speed_suffix(scene);
  chart.x_title = "joint velocity ω (rad/s)";
  chart.y_title = "motor torque Γ (N·m)";

  ChartRegion region;
  region.label = "motor template";
  region.fill = style::kTemplateFill;
  region.outline = style::kTemplateLine;
  const std::vector<Vec2> curve = template_curve(limits);
  for (std::size_t i = 0; i + 1 < curve.size(); ++i)
    for (const double side : {1.0, -1.0}) {
      const Vec2 p = curve[i], q = curve[i + 1];
      region.convex_pieces.push_back({{side * p.x, -p.y}, {side * q.x, -q.y}, {side * q.x, q.y}, {side * p.x, p.y}});
    }
  region.boundary = torque_template_boundary(limits);
  chart.regions.push_back(std::move(region));

  const char* labels[4] = {"a hip", "a knee", "b hip", "b knee"};
  for (std::size_t m = 0; m < 4; ++m) {
    ChartSeries s = phase_series(
        scene, labels[m], style::leg_colour(m < 2 ? kLegA : kLegB),
        [m](const GaitSample& x) { return Vec2{x.joint_rates[m], x.motor_torques[m]}; }, [](const GaitPhase&) { return true; });
    if (m % 2 == 1) s.dash = {7, 4};
    chart.series.push_back(std::move(s));
  }
  return chart;
}

Chart normal_forces_chart(const GaitScene& scene, const GaitLimits& limits) {
  Chart chart = time_chart(scene, "Normal ground reactions", "normal reaction R_y (N)");
  for (const std::size_t leg : {kLegA, kLegB})
    // only while the foot is on the ground
    chart.series.push_back(phase_series(
        scene, leg == kLegA ? "foot a" : "foot b", style::leg_colour(leg),
        [leg](const GaitSample& x) { return Vec2{x.t, x.reactions[leg].y}; },
        [&](const GaitPhase& p) { return scene.samples[p.first].on_ground(leg); }));
  ChartLine minimum;
  minimum.value = limits.min_normal_force;
  minimum.label = fmt::format("minimum normal force ({:g} N)", limits.min_normal_force);
  minimum.colour = style::kTemplateLine;
  minimum.dash = {7, 4};
  minimum.radius = 0.9;
  chart.lines.push_back(minimum);
  chart.extra_range.push_back({scene.samples.front().t, 0.0});
  return chart;
}

Chart joints_chart(const GaitScene& scene) {
  Chart chart = time_chart(scene, "Joint variables δ_1 to δ_4", "joint variable (rad)");
  const char* labels[4] = {"δ_1 knee 1", "δ_2 hip 1", "δ_3 = δ_2 − hip 2", "δ_4 knee 2"};
  for (std::size_t j = 0; j < 4; ++j)
    chart.series.push_back(
        time_series(scene, labels[j], style::kSeries[j], [j](const GaitSample& s) { return s.q[j + 1]; }));
  return chart;
}

Chart alpha_chart(const GaitScene& scene) {
  Chart chart = time_chart(scene, "Stance-leg orientation α", "α (rad)");
  chart.series.push_back(time_series(scene, "α", style::kSeries[0], [](const GaitSample& s) { return s.q[0]; }));
  return chart;
}

Chart torque_time_chart(const GaitScene& scene, const GaitLimits& limits) {
  Chart chart = time_chart(scene, "Motor torques over time", "motor torque Γ (N·m)");
  // the same colours and dashes as the torque-velocity plot: leg a blue, leg b orange, knees dashed
  const char* labels[4] = {"a hip", "a knee", "b hip", "b knee"};
  for (std::size_t m = 0; m < 4; ++m) {
    ChartSeries s = time_series(scene, labels[m], style::leg_colour(m < 2 ? kLegA : kLegB),
                                [m](const GaitSample& x) { return x.motor_torques[m]; });
    if (m % 2 == 1) s.dash = {7, 4};
    chart.series.push_back(std::move(s));
  }
  double peak = 0;
  for (const auto& p : limits.torque_template) peak = std::max(peak, p[1]);
  for (const double sign : {1.0, -1.0}) {
    ChartLine line;
    line.value = sign * peak;
    if (sign > 0) {
      line.label = fmt::format("template peak ±{:g} N·m", peak);
    }
    line.colour = style::kTemplateLine;
    line.dash = {7, 4};
    line.radius = 0.9;
    chart.lines.push_back(line);
  }
  return chart;
}

Chart criterion_speed_chart(const std::vector<SweepSeries>& sweeps) {
  Chart chart;
  chart.title = "Criterion C_Γ versus speed";
  chart.x_title = "speed v (m/s)";
  chart.y_title = "criterion C_Γ (N²·m·s)";
  for (const SweepSeries& sweep : sweeps) {
    ChartSeries s;
    s.colour = style::kSeries[sweep.coulomb_friction ? 0 : 1];
    s.radius = 1.1;
    s.markers = true;
    int infeasible = 0;
    std::vector<Vec2> part;
    for (const SweepPoint& p : sweep.points) {
      if (p.feasible) {
        part.push_back({p.speed, p.criterion});
        continue;
      }
      ++infeasible;
      if (!part.empty()) s.parts.push_back(std::move(part));
      part.clear();
    }
    if (!part.empty()) s.parts.push_back(std::move(part));
    s.label = sweep.coulomb_friction ? "with Coulomb friction" : "without Coulomb friction";
    if (infeasible > 0) s.label += " (" + std::to_string(infeasible) + " infeasible)";
    // the speeds of infeasible points still belong on the axis
    for (const SweepPoint& p : sweep.points) chart.extra_range.push_back({p.speed, std::nan("")});
    chart.series.push_back(std::move(s));
  }
  return chart;
}

}  // namespace gaitsynth::render
