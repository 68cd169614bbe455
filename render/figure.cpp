#include "render/figure.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "render/style.hpp"

namespace gaitsynth::render {
namespace {

std::string format(const char* pattern, double value) {
  char text[64];
  std::snprintf(text, sizeof text, pattern, value);
  return text;
}

const char* phase_text(Support support) {
  switch (support) {
    case Support::a:
      return "single support on leg a";
    case Support::b:
      return "single support on leg b";
    case Support::both:
      return "double support";
  }
  return "";
}

// the ground below y = 0, its line and ticks every 0.1 m (labelled every 0.5 m, below the contact wedges)
void draw_ground(DrawList& list, const FrameCamera& camera, double link_radius, int size, Font& font) {
  const double w = list.width(), h = list.height();
  list.rect(0, camera.ground_px, w, h, style::kGroundFill);
  const double x_left = camera.hip_x - camera.center_px / camera.scale;
  const double x_right = camera.hip_x + (w - camera.center_px) / camera.scale;
  const long first = static_cast<long>(std::floor(x_left * 10.0)) - 1;
  const long last = static_cast<long>(std::ceil(x_right * 10.0)) + 1;
  const double tick = 0.4 * size;
  for (long i = first; i <= last; ++i) {
    const double px = camera.to_pixel({i / 10.0, 0}).x;
    const bool major = i % 5 == 0;
    list.segment({px, camera.ground_px}, {px, camera.ground_px + (major ? 1.6 : 1.0) * tick},
                 std::max(0.5, 0.045 * size), style::kGroundLine);
    if (major) {
      const std::string label = (i < 0 ? "\u2212" : "") + format("%.1f m", std::abs(i / 10.0));
      draw_text(list, font, label, {px, camera.ground_px + std::max(1.8 * tick, 3.3 * link_radius)},
                static_cast<int>(0.85 * size), style::kGroundLine, Anchor::centre, VAnchor::top);
    }
  }
  list.segment({-2, camera.ground_px}, {w + 2, camera.ground_px}, std::max(0.75, 0.075 * size), style::kGroundLine);
}

}  // namespace

DrawList draw_figure(const GaitScene& scene, std::size_t frame, const RenderOptions& options, Font& font) {
  DrawList list(options.width, options.height, style::kBackground);
  const GaitSample& s = scene.samples.at(frame);
  const GaitPhase& phase = scene.phase_of(frame);
  const FrameCamera camera = frame_camera(scene, frame, options.width, options.height);
  const auto px = [&](Vec2 p) { return camera.to_pixel(p); };
  const double r = style::link_radius(camera.scale);
  const double rj = style::joint_radius(camera.scale);
  const int size = style::font_size(options.width, options.height);

  if (options.decorations) {
    draw_ground(list, camera, r, size, font);
    // the swing foot must stay above y_max·(1 − x²/d²), x from the stance foot (docs/method.md §11)
    if (const GaitLimits* limits = limits_of(scene, options); limits && s.support != Support::both) {
      const std::size_t stance = s.support == Support::a ? kLegA : kLegB;
      const double d = scene.step_length, y_max = limits->swing_clearance;
      std::vector<Vec2> parabola;
      for (int i = 0; i <= 48; ++i) {
        const double x = -d + 2.0 * d * i / 48.0;
        parabola.push_back(px({s.feet[stance].x + x, y_max * (1.0 - x * x / (d * d))}));
      }
      list.polyline(parabola, std::max(0.7, 0.07 * size),
                    style::mix(style::leg_colour(1 - stance), style::kBackground, 0.35), {0.6 * size, 0.4 * size});
    }
    // the centre of mass, projected on the ground
    const Vec2 com = px(s.com);
    list.polyline({com, {com.x, camera.ground_px}}, std::max(0.6, 0.05 * size),
                  style::mix(style::kCom, style::kBackground, 0.5), {0.25 * size, 0.25 * size});
  }

  // leg b, then leg a, then the torso; joints on top
  for (const std::size_t leg : {kLegB, kLegA}) {
    const Rgba colour = style::leg_colour(leg);
    list.segment(px(s.hip), px(s.knees[leg]), r, colour);
    list.segment(px(s.knees[leg]), px(s.feet[leg]), r, colour);
  }
  list.segment(px(s.hip), px(s.torso_top), 1.15 * r, style::kTorso);
  for (const std::size_t leg : {kLegB, kLegA}) list.disc(px(s.knees[leg]), rj, style::kJoint);
  list.disc(px(s.hip), rj, style::kJoint);

  if (!options.decorations) return list;

  // contact: a wedge under each foot on the ground
  for (const std::size_t leg : {kLegB, kLegA}) {
    if (!s.on_ground(leg)) continue;
    const Vec2 foot = px(s.feet[leg]);
    const double g = camera.ground_px;
    list.triangle({foot.x, g + 0.5}, {foot.x - 1.8 * r, g + 3.0 * r}, {foot.x + 1.8 * r, g + 3.0 * r},
                  style::leg_colour(leg));
  }
  const Vec2 com = px(s.com);
  list.ring(com, 1.5 * r, std::max(1.2, 0.12 * size), style::kCom);
  list.disc(com, 0.55 * r, style::kCom);

  // time and phase on the left, speed and the legend on the right
  const double pad = 0.6 * size, line = 1.35 * size;
  draw_text(list, font, format("t = %.3f s", s.t), {pad, pad}, size, style::kText, Anchor::left, VAnchor::top, 1);
  draw_text(list, font, phase_text(s.support), {pad, pad + line}, size, style::kText, Anchor::left, VAnchor::top);
  draw_text(list, font, "half step " + std::to_string(phase.half_step + 1) + " of " + std::to_string(scene.half_steps),
            {pad, pad + 2 * line}, size, style::kText, Anchor::left, VAnchor::top);
  const double right = options.width - pad;
  draw_text(list, font, format("v = %.2f m/s", scene.speed) + format(", d = %.3f m", scene.step_length), {right, pad},
            size, style::kText, Anchor::right, VAnchor::top);
  double x = right;
  for (const std::size_t leg : {kLegB, kLegA}) {
    const std::string label = leg == kLegA ? "leg a" : "leg b";
    const TextLine text = layout_text(font, label, size);
    draw_text(list, font, label, {x, pad + line}, size, style::kText, Anchor::right, VAnchor::top);
    x -= text.width + 0.4 * size;
    const double y = pad + line + 0.5 * text.ascent, cap = 0.25 * size;
    list.segment({x - 1.6 * size + cap, y}, {x - cap, y}, cap, style::leg_colour(leg));
    x -= 2.4 * size;
  }
  return list;
}

}  // namespace gaitsynth::render
