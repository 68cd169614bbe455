#include "render/text.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

// FreeType's headers are named by macros from ft2build.h
#include <ft2build.h>
#include FT_FREETYPE_H

namespace gaitsynth::render {
namespace {

constexpr const char* kFontDirectory = "/usr/share/fonts/truetype/dejavu/";
constexpr const char* kFontFiles[] = {"DejaVuSans.ttf", "DejaVuSans-Bold.ttf"};

std::uint64_t key_hash(const GlyphKey& k) {
  return (static_cast<std::uint64_t>(k.codepoint) << 24) | (static_cast<std::uint64_t>(k.size) << 8) | k.face;
}

// Decodes one UTF-8 code point at s[i], advancing i; malformed bytes read as U+FFFD.
std::uint32_t next_codepoint(std::string_view s, std::size_t& i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = byte(i);
  int extra = 0;
  std::uint32_t cp = 0;
  if (c < 0x80) {
    cp = c;
  } else if ((c >> 5) == 0x6) {
    cp = c & 0x1f;
    extra = 1;
  } else if ((c >> 4) == 0xe) {
    cp = c & 0x0f;
    extra = 2;
  } else if ((c >> 3) == 0x1e) {
    cp = c & 0x07;
    extra = 3;
  } else {
    ++i;
    return 0xfffd;
  }
  ++i;
  for (int k = 0; k < extra; ++k, ++i) {
    if (i >= s.size() || (byte(i) >> 6) != 0x2) return 0xfffd;
    cp = (cp << 6) | (byte(i) & 0x3f);
  }
  return cp;
}

}  // namespace

std::string font_path(int face) { return std::string(kFontDirectory) + kFontFiles[face == 1 ? 1 : 0]; }

struct Font::Impl {
  FT_Library library = nullptr;
  FT_Face faces[2] = {nullptr, nullptr};
  int face_size[2] = {0, 0};
  std::unordered_map<std::uint64_t, GlyphBitmap> cache;

  void set_size(int face, int size) {
    if (face_size[face] == size) return;
    if (FT_Set_Pixel_Sizes(faces[face], 0, static_cast<FT_UInt>(size)) != 0)
      throw std::runtime_error("FreeType cannot set a font size of " + std::to_string(size) + " px");
    face_size[face] = size;
  }
};

Font::Font() : impl_(std::make_unique<Impl>()) {
  if (FT_Init_FreeType(&impl_->library) != 0) throw std::runtime_error("FreeType failed to initialize");
  for (int face = 0; face < 2; ++face) {
    const std::string path = font_path(face);
    if (FT_New_Face(impl_->library, path.c_str(), 0, &impl_->faces[face]) != 0) {
      FT_Done_FreeType(impl_->library);
      throw std::runtime_error("cannot load the font " + path + " (Debian package fonts-dejavu-core)");
    }
  }
}

Font::~Font() {
  for (FT_Face face : impl_->faces)
    if (face) FT_Done_Face(face);
  FT_Done_FreeType(impl_->library);
}

const GlyphBitmap& Font::glyph(const GlyphKey& key) {
  const std::uint64_t h = key_hash(key);
  if (auto it = impl_->cache.find(h); it != impl_->cache.end()) return it->second;
  const int face_index = key.face == 1 ? 1 : 0;
  impl_->set_size(face_index, key.size);
  FT_Face face = impl_->faces[face_index];
  GlyphBitmap out;
  if (FT_Load_Char(face, key.codepoint, FT_LOAD_RENDER | FT_LOAD_TARGET_LIGHT) == 0) {
    const FT_GlyphSlot slot = face->glyph;
    const FT_Bitmap& bitmap = slot->bitmap;
    out.width = static_cast<int>(bitmap.width);
    out.rows = static_cast<int>(bitmap.rows);
    out.left = slot->bitmap_left;
    out.top = slot->bitmap_top;
    out.advance = static_cast<int>(std::lround(slot->advance.x / 64.0));
    out.coverage.resize(static_cast<std::size_t>(out.width) * out.rows);
    for (int r = 0; r < out.rows; ++r)
      for (int c = 0; c < out.width; ++c)
        out.coverage[static_cast<std::size_t>(r) * out.width + c] = bitmap.buffer[r * bitmap.pitch + c];
  }
  return impl_->cache.emplace(h, std::move(out)).first->second;
}

int Font::ascent(int size, int face) {
  impl_->set_size(face == 1 ? 1 : 0, size);
  return static_cast<int>(impl_->faces[face == 1 ? 1 : 0]->size->metrics.ascender >> 6);
}

int Font::descent(int size, int face) {
  impl_->set_size(face == 1 ? 1 : 0, size);
  return static_cast<int>(-(impl_->faces[face == 1 ? 1 : 0]->size->metrics.descender >> 6));
}

TextLine layout_text(Font& font, std::string_view markup, int size, int face) {
  TextLine line;
  line.ascent = font.ascent(size, face);
  line.descent = font.descent(size, face);
  const int small = std::max(6, static_cast<int>(std::lround(0.7 * size)));
  int pen = 0;
  std::size_t i = 0;
  while (i < markup.size()) {
    // "_x", "_{xy}", "^x", "^{xy}": a run of smaller glyphs below or above the baseline
    int glyph_size = size, shift = 0;
    std::string_view run;
    std::size_t run_end = i;
    if ((markup[i] == '_' || markup[i] == '^') && i + 1 < markup.size()) {
      glyph_size = small;
      shift =
          markup[i] == '_' ? static_cast<int>(std::lround(0.22 * size)) : -static_cast<int>(std::lround(0.38 * size));
      if (markup[i + 1] == '{') {
        const std::size_t close = markup.find('}', i + 2);
        const std::size_t stop = close == std::string_view::npos ? markup.size() : close;
        run = markup.substr(i + 2, stop - (i + 2));
        run_end = close == std::string_view::npos ? markup.size() : close + 1;
      } else {
        std::size_t k = i + 1;
        next_codepoint(markup, k);
        run = markup.substr(i + 1, k - (i + 1));
        run_end = k;
      }
    } else {
      std::size_t k = i;
      next_codepoint(markup, k);
      run = markup.substr(i, k - i);
      run_end = k;
    }
    for (std::size_t k = 0; k < run.size();) {
      const std::uint32_t cp = next_codepoint(run, k);
      const GlyphKey key{cp, static_cast<std::uint16_t>(glyph_size), static_cast<std::uint8_t>(face)};
      const GlyphBitmap& g = font.glyph(key);
      if (g.width > 0 && g.rows > 0) line.glyphs.push_back({key, pen + g.left, shift - g.top, g.width, g.rows});
      pen += g.advance;
    }
    i = run_end;
  }
  line.width = pen;
  return line;
}

void draw_text(DrawList& list, Font& font, std::string_view markup, Vec2 at, int size, Rgba colour, Anchor anchor,
               VAnchor vanchor, int face, bool rotated) {
  const TextLine line = layout_text(font, markup, size, face);
  int du = 0, dv = 0;  // offset of the pen origin from the anchor, along and across the text
  if (anchor == Anchor::centre) du = -line.width / 2;
  if (anchor == Anchor::right) du = -line.width;
  if (vanchor == VAnchor::top) dv = line.ascent;
  if (vanchor == VAnchor::middle) dv = (line.ascent - line.descent) / 2;
  if (vanchor == VAnchor::bottom) dv = -line.descent;
  const double x0 = std::round(at.x), y0 = std::round(at.y);
  for (const TextLine::Placed& g : line.glyphs) {
    const int u = du + g.x, v = dv + g.y;  // the bitmap's corner in the text frame
    GlyphQuad quad;
    quad.key = g.key;
    quad.w = g.w;
    quad.h = g.h;
    quad.rotated = rotated;
    quad.colour = colour;
    quad.x = static_cast<float>(rotated ? x0 + v : x0 + u);
    quad.y = static_cast<float>(rotated ? y0 - u : y0 + v);
    list.glyph(quad);
  }
}

}  // namespace gaitsynth::render
