#include "render/draw_list.hpp"

#include <algorithm>
#include <cmath>

namespace gaitsynth::render {
namespace {

Vertex prototype(float mode, Rgba colour) {
  Vertex v{};
  v.mode = mode;
  v.rgba[0] = colour.r;
  v.rgba[1] = colour.g;
  v.rgba[2] = colour.b;
  v.rgba[3] = colour.a;
  return v;
}

}  // namespace

void DrawList::quad(Vec2 c0, Vec2 c1, Vec2 c2, Vec2 c3, const Vertex& proto) {
  // two triangles c0 c1 c2, c0 c2 c3
  for (const Vec2& c : {c0, c1, c2, c0, c2, c3}) {
    Vertex v = proto;
    v.x = static_cast<float>(c.x);
    v.y = static_cast<float>(c.y);
    vertices_.push_back(v);
  }
}

void DrawList::rect(double x0, double y0, double x1, double y1, Rgba colour) {
  quad({x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}, prototype(0, colour));
}

void DrawList::triangle(Vec2 p0, Vec2 p1, Vec2 p2, Rgba colour) {
  const Vertex proto = prototype(0, colour);
  for (const Vec2& c : {p0, p1, p2}) {
    Vertex v = proto;
    v.x = static_cast<float>(c.x);
    v.y = static_cast<float>(c.y);
    vertices_.push_back(v);
  }
}

void DrawList::convex_polygon(const std::vector<Vec2>& points, Rgba colour) {
  for (std::size_t i = 1; i + 1 < points.size(); ++i) triangle(points[0], points[i], points[i + 1], colour);
}

void DrawList::segment(Vec2 a, Vec2 b, double radius, Rgba colour) {
  Vertex proto = prototype(1, colour);
  proto.ax = static_cast<float>(a.x);
  proto.ay = static_cast<float>(a.y);
  proto.bx = static_cast<float>(b.x);
  proto.by = static_cast<float>(b.y);
  proto.radius = static_cast<float>(radius);
  // a box around the capsule, one pixel wider than it for the anti-aliased edge
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double length = std::hypot(dx, dy);
  const double ux = length > 1e-9 ? dx / length : 1.0, uy = length > 1e-9 ? dy / length : 0.0;
  const double e = radius + 1.0;
  const Vec2 along{ux * e, uy * e}, across{-uy * e, ux * e};
  quad({a.x - along.x - across.x, a.y - along.y - across.y}, {b.x + along.x - across.x, b.y + along.y - across.y},
       {b.x + along.x + across.x, b.y + along.y + across.y}, {a.x - along.x + across.x, a.y - along.y + across.y},
       proto);
}

void DrawList::disc(Vec2 centre, double radius, Rgba colour) { segment(centre, centre, radius, colour); }

void DrawList::ring(Vec2 centre, double radius, double line_width, Rgba colour) {
  Vertex proto = prototype(2, colour);
  proto.ax = proto.bx = static_cast<float>(centre.x);
  proto.ay = proto.by = static_cast<float>(centre.y);
  proto.radius = static_cast<float>(radius);
  proto.width = static_cast<float>(0.5 * line_width);
  const double e = radius + 0.5 * line_width + 1.0;
  quad({centre.x - e, centre.y - e}, {centre.x + e, centre.y - e}, {centre.x + e, centre.y + e},
       {centre.x - e, centre.y + e}, proto);
}

void DrawList::polyline(const std::vector<Vec2>& points, double radius, Rgba colour, std::vector<double> dash) {
  if (points.size() == 1) {
    disc(points[0], radius, colour);
    return;
  }
  if (dash.size() != 2 || dash[0] <= 0 || dash[1] < 0) {
    for (std::size_t i = 0; i + 1 < points.size(); ++i) segment(points[i], points[i + 1], radius, colour);
    return;
  }
  // walk the polyline by arc length, drawing the "on" parts of the dash pattern
  const double period = dash[0] + dash[1];
  double phase = 0;  // position within the period at the start of the current segment
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    const Vec2 a = points[i], b = points[i + 1];
    const double length = std::hypot(b.x - a.x, b.y - a.y);
    double s = 0;
    while (s < length) {
      const bool on = phase < dash[0];
      const double left = on ? dash[0] - phase : period - phase;
      const double step = std::min(left, length - s);
      if (on) {
        const double s0 = s / length, s1 = (s + step) / length;
        segment({a.x + (b.x - a.x) * s0, a.y + (b.y - a.y) * s0}, {a.x + (b.x - a.x) * s1, a.y + (b.y - a.y) * s1},
                radius, colour);
      }
      s += step;
      phase += step;
      if (phase >= period - 1e-9) phase = 0;
    }
  }
}

}  // namespace gaitsynth::render
