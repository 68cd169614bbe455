// Text with FreeType and the DejaVu fonts of Debian's fonts-dejavu-core: glyph bitmaps (cached),
// metrics and a tiny markup for labels: "δ_1" or "C_{Γ}" for a subscript, "m^2" for a superscript.
// A Font is not thread-safe; every rendering thread owns one (render.cpp keeps it thread_local).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "render/draw_list.hpp"

namespace gaitsynth::render {

struct GlyphBitmap {
  int width = 0, rows = 0;             // px
  int left = 0, top = 0;               // bitmap offset from the pen: right, and up from the baseline
  int advance = 0;                     // px
  std::vector<std::uint8_t> coverage;  // width·rows, 0-255, rows top to bottom
};

// The font files: regular and bold DejaVu Sans.
std::string font_path(int face);

class Font {
 public:
  Font();  // throws std::runtime_error when FreeType or the font files are missing
  ~Font();
  Font(const Font&) = delete;
  Font& operator=(const Font&) = delete;

  const GlyphBitmap& glyph(const GlyphKey& key);
  int ascent(int size, int face = 0);   // px above the baseline
  int descent(int size, int face = 0);  // px below the baseline (positive)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// One line of laid-out text, relative to its pen origin on the baseline.
struct TextLine {
  struct Placed {
    GlyphKey key;
    int x = 0, y = 0;  // top-left of the bitmap, px, y down from the baseline
    int w = 0, h = 0;
  };
  std::vector<Placed> glyphs;
  int width = 0;                // advance width, px
  int ascent = 0, descent = 0;  // of the font at this size, px
};
TextLine layout_text(Font& font, std::string_view markup, int size, int face = 0);

enum class Anchor { left, centre, right };
enum class VAnchor { top, middle, baseline, bottom };

// Places a line of text: (x, y) is the anchor point. Rotated text runs upward, the anchors then
// apply along and across the text direction.
void draw_text(DrawList& list, Font& font, std::string_view markup, Vec2 at, int size, Rgba colour,
               Anchor anchor = Anchor::left, VAnchor vanchor = VAnchor::baseline, int face = 0, bool rotated = false);

}  // namespace gaitsynth::render
