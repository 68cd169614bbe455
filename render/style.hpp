// Colours and proportions of everything drawn, defined once: the figure, the plots and the GIF
// palette (which is built from these colours) all read them here, and so do the tests.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>

#include "render/draw_list.hpp"

namespace gaitsynth::render::style {

// --- stick figure ---
constexpr Rgba kBackground{255, 255, 255};
constexpr Rgba kLegA{31, 119, 180};  // blue
constexpr Rgba kLegB{230, 110, 20};  // orange
constexpr Rgba kTorso{85, 85, 85};
constexpr Rgba kJoint{25, 25, 25};
constexpr Rgba kGroundFill{236, 231, 222};
constexpr Rgba kGroundLine{110, 100, 90};
constexpr Rgba kCom{150, 40, 160};  // purple
constexpr Rgba kText{20, 20, 20};

constexpr Rgba leg_colour(std::size_t leg) { return leg == 0 ? kLegA : kLegB; }

// Mixes p toward q by t in [0, 1].
constexpr Rgba mix(Rgba p, Rgba q, double t) {
  const auto m = [t](std::uint8_t a, std::uint8_t b) { return static_cast<std::uint8_t>(a + (b - a) * t + 0.5); };
  return {m(p.r, q.r), m(p.g, q.g), m(p.b, q.b), 255};
}

// Sizes of the figure in px, from the camera scale (px per m).
constexpr double link_radius(double scale) { return std::max(1.5, 0.014 * scale); }
constexpr double joint_radius(double scale) { return 1.45 * link_radius(scale); }

// Text size in px for an image of this size.
inline int font_size(int width, int height) {
  return std::clamp(static_cast<int>(std::lround(std::min(width * 0.75, 1.0 * height) / 480.0 * 13.0)), 8, 40);
}

// --- plots ---
constexpr Rgba kAxis{40, 40, 40};
constexpr Rgba kGrid{228, 228, 228};
constexpr Rgba kTemplateFill{252, 234, 232};
constexpr Rgba kTemplateLine{178, 34, 34};  // firebrick: the motor template and the minimum force
constexpr Rgba kPhaseLine{150, 150, 150};
constexpr std::array<Rgba, 4> kSeries{{{31, 119, 180}, {230, 110, 20}, {44, 160, 44}, {148, 103, 189}}};

}  // namespace gaitsynth::render::style
