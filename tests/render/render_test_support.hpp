// Helpers for the render tests: decode what the renderer encoded, and look at pixels.
#pragma once

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <functional>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "render/draw_list.hpp"
#include "render/render.hpp"

namespace gaitsynth::render::testing {

// PNG bytes → RGBA image, with libpng's simplified API (independent of the encoder's code).
inline Image decode_png(const std::vector<std::uint8_t>& bytes) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&image, bytes.data(), bytes.size()))
    throw std::runtime_error(std::string("not a PNG: ") + image.message);
  image.format = PNG_FORMAT_RGBA;
  Image out;
  out.width = static_cast<int>(image.width);
  out.height = static_cast<int>(image.height);
  out.rgba.resize(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, out.rgba.data(), 0, nullptr))
    throw std::runtime_error(std::string("PNG decoding failed: ") + image.message);
  return out;
}

inline int distance(std::array<std::uint8_t, 4> p, Rgba c) {
  return std::max({std::abs(p[0] - c.r), std::abs(p[1] - c.g), std::abs(p[2] - c.b)});
}

inline bool is(const Image& image, int x, int y, Rgba c, int tolerance = 3) {
  return x >= 0 && y >= 0 && x < image.width && y < image.height && distance(image.at(x, y), c) <= tolerance;
}

struct Box {
  int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;  // inclusive pixel bounds
  bool empty() const { return x1 < 0; }
};

inline Box bounding_box(const Image& image, const std::function<bool(std::array<std::uint8_t, 4>)>& selected) {
  Box b;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      if (selected(image.at(x, y))) {
        b.x0 = std::min(b.x0, x), b.x1 = std::max(b.x1, x);
        b.y0 = std::min(b.y0, y), b.y1 = std::max(b.y1, y);
      }
  return b;
}

// Distance from p to the segment ab.
inline double segment_distance(Vec2 p, Vec2 a, Vec2 b) {
  const double bx = b.x - a.x, by = b.y - a.y, px = p.x - a.x, py = p.y - a.y;
  const double len2 = bx * bx + by * by;
  const double h = len2 > 0 ? std::clamp((px * bx + py * by) / len2, 0.0, 1.0) : 0.0;
  return std::hypot(px - bx * h, py - by * h);
}

struct Difference {
  int max_channel = 0;            // largest channel difference
  double fraction_differing = 0;  // of pixels with any difference
};

inline Difference compare(const Image& a, const Image& b) {
  Difference d;
  if (a.width != b.width || a.height != b.height) return {255, 1.0};
  std::size_t differing = 0;
  for (std::size_t i = 0; i < a.rgba.size(); i += 4) {
    int m = 0;
    for (int c = 0; c < 3; ++c) m = std::max(m, std::abs(a.rgba[i + c] - b.rgba[i + c]));
    d.max_channel = std::max(d.max_channel, m);
    differing += m > 0;
  }
  d.fraction_differing = static_cast<double>(differing) / (a.rgba.size() / 4);
  return d;
}

inline std::size_t count_pixels(const Image& image, const std::function<bool(std::array<std::uint8_t, 4>)>& selected) {
  std::size_t n = 0;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) n += selected(image.at(x, y));
  return n;
}

// The FieldError thrown by f, or a test failure.
template <typename F>
FieldError field_error(F f) {
  try {
    f();
  } catch (const FieldError& e) {
    return e;
  }
  ADD_FAILURE() << "no FieldError thrown";
  return FieldError("", "");
}

}  // namespace gaitsynth::render::testing
