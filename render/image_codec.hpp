// Image encoding: PNG with libpng, animated GIF with giflib.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "render/draw_list.hpp"
#include "render/render.hpp"

namespace gaitsynth::render {

// The GIF's one fixed palette (a global colour table, the same for every frame and every
// animation): the style's colours, each with a 15-step ramp toward the background for the
// anti-aliased edges, then a coarse colour cube for everything else.
const std::array<Rgba, 256>& gif_palette();
// The palette index nearest to a colour (a 32³ lookup table built once).
std::uint8_t gif_palette_index(std::uint8_t r, std::uint8_t g, std::uint8_t b);

// Writes a looping animated GIF (GIF89a, NETSCAPE2.0 loop extension, loop forever) frame by
// frame: each frame after the first stores only the rectangle that changed.
class GifWriter {
 public:
  GifWriter(int width, int height);
  ~GifWriter();
  GifWriter(const GifWriter&) = delete;
  GifWriter& operator=(const GifWriter&) = delete;

  void add_frame(const Image& image, int delay_cs);  // delay in 1/100 s
  std::vector<std::uint8_t> finish();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gaitsynth::render
