// A list of 2-D primitives in pixel coordinates (x right, y down, continuous; pixel (i, j) covers
// [i, i+1) × [j, j+1)), built on the CPU and drawn by a GlRenderer in one pass. Segments, discs
// and rings are anti-aliased analytically (a signed distance in the fragment shader), so no
// multisampling is needed and both backends rasterize the same way. Text goes over geometry.
#pragma once

#include <cstdint>
#include <vector>

#include "render/scene.hpp"

namespace gaitsynth::render {

struct Rgba {
  std::uint8_t r = 0, g = 0, b = 0, a = 255;
};
constexpr bool operator==(Rgba p, Rgba q) { return p.r == q.r && p.g == q.g && p.b == q.b && p.a == q.a; }

// One vertex of the single shader program (see gl_renderer.cpp for its interpretation).
struct Vertex {
  float x, y;            // px
  float ax, ay, bx, by;  // segment end points (px) for modes 1-2
  float radius;          // px: capsule radius (mode 1) or ring radius (mode 2)
  float width;           // px: ring half-width (mode 2)
  float u, v;            // atlas texel coordinates (mode 3)
  float mode;            // 0 solid, 1 capsule, 2 ring, 3 glyph
  std::uint8_t rgba[4];
};

// A glyph to place: which bitmap, where its top-left corner goes, and whether the text runs
// upward (rotated 90° counterclockwise, for vertical axis titles).
struct GlyphKey {
  std::uint32_t codepoint = 0;
  std::uint16_t size = 0;  // px
  std::uint8_t face = 0;   // 0 regular, 1 bold
  bool operator==(const GlyphKey&) const = default;
};
struct GlyphQuad {
  GlyphKey key;
  float x = 0, y = 0;  // px: top-left of the bitmap (for rotated text: bottom-left on screen)
  int w = 0, h = 0;    // bitmap size
  bool rotated = false;
  Rgba colour;
};

class DrawList {
 public:
  DrawList(int width, int height, Rgba background) : width_(width), height_(height), background_(background) {}

  int width() const { return width_; }
  int height() const { return height_; }
  Rgba background() const { return background_; }

  void rect(double x0, double y0, double x1, double y1, Rgba colour);  // filled, axis-aligned
  void triangle(Vec2 p0, Vec2 p1, Vec2 p2, Rgba colour);               // filled, aliased edges
  void convex_polygon(const std::vector<Vec2>& points, Rgba colour);   // filled fan
  void segment(Vec2 a, Vec2 b, double radius, Rgba colour);            // round-capped, anti-aliased
  void disc(Vec2 centre, double radius, Rgba colour);
  void ring(Vec2 centre, double radius, double line_width, Rgba colour);
  // Joined round-capped segments; dash = {on, off} lengths in px, or empty for a solid line.
  void polyline(const std::vector<Vec2>& points, double radius, Rgba colour, std::vector<double> dash = {});
  void glyph(const GlyphQuad& quad) { glyphs_.push_back(quad); }

  const std::vector<Vertex>& vertices() const { return vertices_; }
  const std::vector<GlyphQuad>& glyphs() const { return glyphs_; }

 private:
  void quad(Vec2 c0, Vec2 c1, Vec2 c2, Vec2 c3, const Vertex& prototype);

  int width_, height_;
  Rgba background_;
  std::vector<Vertex> vertices_;
  std::vector<GlyphQuad> glyphs_;
};

}  // namespace gaitsynth::render
