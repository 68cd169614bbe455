#include "render/image_codec.hpp"

#include <gif_lib.h>
#include <png.h>

#include <algorithm>
#include <csetjmp>
#include <cstring>
#include <stdexcept>
#include <string>

#include "render/style.hpp"

namespace gaitsynth::render {

// --- PNG ------------------------------------------------------------------------------------------

namespace {

void png_write_to_vector(png_structp png, png_bytep data, png_size_t length) {
  auto* out = static_cast<std::vector<std::uint8_t>*>(png_get_io_ptr(png));
  out->insert(out->end(), data, data + length);
}

void png_flush_nothing(png_structp) {}

}  // namespace

std::vector<std::uint8_t> encode_png(const Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgba.size() != static_cast<std::size_t>(image.width) * image.height * 4)
    throw std::invalid_argument("encode_png: the image is empty or its buffer does not match its size");
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    throw std::runtime_error("libpng: out of memory");
  }
  std::vector<std::uint8_t> out;
  // the rendered images are opaque: store RGB
  std::vector<std::uint8_t> row(static_cast<std::size_t>(image.width) * 3);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw std::runtime_error("libpng: encoding failed");
  }
  png_set_write_fn(png, &out, png_write_to_vector, png_flush_nothing);
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.width), static_cast<png_uint_32>(image.height), 8,
               PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, 6);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB | PNG_FILTER_UP);
  png_write_info(png, info);
  for (int y = 0; y < image.height; ++y) {
    const std::uint8_t* src = image.rgba.data() + static_cast<std::size_t>(y) * image.width * 4;
    for (int x = 0; x < image.width; ++x) {
      row[3 * x] = src[4 * x];
      row[3 * x + 1] = src[4 * x + 1];
      row[3 * x + 2] = src[4 * x + 2];
    }
    png_write_row(png, row.data());
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

// --- the GIF palette -------------------------------------------------------------------------------

namespace {

std::array<Rgba, 256> build_palette() {
  std::vector<Rgba> colours;
  const auto add = [&](Rgba c) {
    if (colours.size() < 256 && std::find(colours.begin(), colours.end(), c) == colours.end()) colours.push_back(c);
  };
  const auto ramp = [&](Rgba from, Rgba to, int steps) {
    for (int k = 1; k < steps; ++k) add(style::mix(from, to, static_cast<double>(k) / steps));
    add(to);
  };
  add(style::kBackground);
  // every colour of the figure on the background, with its anti-aliased edge
  for (Rgba key :
       {style::kText, style::kJoint, style::kTorso, style::kLegA, style::kLegB, style::kGroundLine, style::kCom})
    ramp(style::kBackground, key, 16);
  // what is drawn over the ground
  add(style::kGroundFill);
  for (Rgba key : {style::kGroundLine, style::kLegA, style::kLegB}) ramp(style::kGroundFill, key, 16);
  // edges where parts of the figure overlap
  const std::pair<Rgba, Rgba> pairs[] = {{style::kLegA, style::kJoint},  {style::kLegB, style::kJoint},
                                         {style::kTorso, style::kJoint}, {style::kLegA, style::kLegB},
                                         {style::kLegA, style::kTorso},  {style::kLegB, style::kTorso}};
  for (const auto& [p, q] : pairs) ramp(p, q, 8);
  // a coarse cube for anything else
  for (int r = 0; r < 4; ++r)
    for (int g = 0; g < 4; ++g)
      for (int b = 0; b < 4; ++b)
        add({static_cast<std::uint8_t>(85 * r), static_cast<std::uint8_t>(85 * g), static_cast<std::uint8_t>(85 * b),
             255});
  std::array<Rgba, 256> palette{};
  for (std::size_t i = 0; i < palette.size(); ++i) palette[i] = i < colours.size() ? colours[i] : colours.back();
  return palette;
}

struct PaletteLookup {
  std::array<Rgba, 256> palette = build_palette();
  std::vector<std::uint8_t> nearest = std::vector<std::uint8_t>(32 * 32 * 32);
  PaletteLookup() {
    for (int r = 0; r < 32; ++r)
      for (int g = 0; g < 32; ++g)
        for (int b = 0; b < 32; ++b) {
          const int cr = 8 * r + 4, cg = 8 * g + 4, cb = 8 * b + 4;
          int best = 0, best_d = 1 << 30;
          for (int i = 0; i < 256; ++i) {
            const int dr = cr - palette[i].r, dg = cg - palette[i].g, db = cb - palette[i].b;
            const int d = 3 * dr * dr + 4 * dg * dg + 2 * db * db;
            if (d < best_d) best_d = d, best = i;
          }
          nearest[(r << 10) | (g << 5) | b] = static_cast<std::uint8_t>(best);
        }
  }
};

const PaletteLookup& lookup() {
  static const PaletteLookup table;  // built once, thread-safe
  return table;
}

}  // namespace

const std::array<Rgba, 256>& gif_palette() { return lookup().palette; }

std::uint8_t gif_palette_index(std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  return lookup().nearest[((r >> 3) << 10) | ((g >> 3) << 5) | (b >> 3)];
}

// --- the GIF writer ----------------------------------------------------------------------------------

struct GifWriter::Impl {
  int width, height;
  std::vector<std::uint8_t> out;
  GifFileType* gif = nullptr;
  std::vector<std::uint8_t> previous, current;
  bool first = true;

  static int write(GifFileType* file, const GifByteType* data, int length) {
    auto* self = static_cast<Impl*>(file->UserData);
    self->out.insert(self->out.end(), data, data + length);
    return length;
  }

  void fail(const char* what, int code) {
    throw std::runtime_error(std::string("giflib: ") + what + ": " +
                             (GifErrorString(code) ? GifErrorString(code) : "error"));
  }
};

GifWriter::GifWriter(int width, int height) : impl_(std::make_unique<Impl>()) {
  Impl& w = *impl_;
  w.width = width;
  w.height = height;
  int error = 0;
  w.gif = EGifOpen(&w, &Impl::write, &error);
  if (!w.gif) w.fail("EGifOpen", error);
  EGifSetGifVersion(w.gif, true);  // GIF89a: delays and the loop extension
  GifColorType colours[256];
  const auto& palette = gif_palette();
  for (int i = 0; i < 256; ++i) colours[i] = {palette[i].r, palette[i].g, palette[i].b};
  ColorMapObject* map = GifMakeMapObject(256, colours);
  const int status = EGifPutScreenDesc(w.gif, width, height, 8, 0, map);
  GifFreeMapObject(map);
  if (status != GIF_OK) w.fail("EGifPutScreenDesc", w.gif->Error);
  // NETSCAPE2.0: loop forever
  const GifByteType loop[3] = {1, 0, 0};
  if (EGifPutExtensionLeader(w.gif, APPLICATION_EXT_FUNC_CODE) != GIF_OK ||
      EGifPutExtensionBlock(w.gif, 11, "NETSCAPE2.0") != GIF_OK || EGifPutExtensionBlock(w.gif, 3, loop) != GIF_OK ||
      EGifPutExtensionTrailer(w.gif) != GIF_OK)
    w.fail("loop extension", w.gif->Error);
  w.previous.resize(static_cast<std::size_t>(width) * height);
  w.current.resize(w.previous.size());
}

GifWriter::~GifWriter() {
  if (impl_ && impl_->gif) {
    int error = 0;
    EGifCloseFile(impl_->gif, &error);
  }
}

void GifWriter::add_frame(const Image& image, int delay_cs) {
  Impl& w = *impl_;
  if (!w.gif) throw std::logic_error("GifWriter: add_frame after finish");
  if (image.width != w.width || image.height != w.height) throw std::invalid_argument("GifWriter: frame size differs");
  const std::size_t n = w.current.size();
  for (std::size_t i = 0; i < n; ++i)
    w.current[i] = gif_palette_index(image.rgba[4 * i], image.rgba[4 * i + 1], image.rgba[4 * i + 2]);

  // the rectangle that changed since the previous frame (all of the first)
  int x0 = 0, y0 = 0, x1 = w.width - 1, y1 = w.height - 1;
  if (!w.first) {
    x0 = w.width, y0 = w.height, x1 = -1, y1 = -1;
    for (int y = 0; y < w.height; ++y) {
      const std::uint8_t* a = w.current.data() + static_cast<std::size_t>(y) * w.width;
      const std::uint8_t* b = w.previous.data() + static_cast<std::size_t>(y) * w.width;
      if (std::memcmp(a, b, w.width) == 0) continue;
      int lo = 0, hi = w.width - 1;
      while (a[lo] == b[lo]) ++lo;
      while (a[hi] == b[hi]) --hi;
      x0 = std::min(x0, lo), x1 = std::max(x1, hi), y0 = std::min(y0, y), y1 = y;
    }
    if (x1 < 0) x0 = y0 = x1 = y1 = 0;  // nothing changed: one unchanged pixel
  }

  GraphicsControlBlock gcb{};
  gcb.DisposalMode = DISPOSE_DO_NOT;
  gcb.UserInputFlag = false;
  gcb.DelayTime = delay_cs;
  gcb.TransparentColor = NO_TRANSPARENT_COLOR;
  GifByteType extension[4];
  EGifGCBToExtension(&gcb, extension);
  if (EGifPutExtension(w.gif, GRAPHICS_EXT_FUNC_CODE, 4, extension) != GIF_OK) w.fail("graphics control", w.gif->Error);
  const int rw = x1 - x0 + 1, rh = y1 - y0 + 1;
  if (EGifPutImageDesc(w.gif, x0, y0, rw, rh, false, nullptr) != GIF_OK) w.fail("EGifPutImageDesc", w.gif->Error);
  for (int y = y0; y <= y1; ++y)
    if (EGifPutLine(w.gif, w.current.data() + static_cast<std::size_t>(y) * w.width + x0, rw) != GIF_OK)
      w.fail("EGifPutLine", w.gif->Error);
  std::swap(w.previous, w.current);
  w.first = false;
}

std::vector<std::uint8_t> GifWriter::finish() {
  Impl& w = *impl_;
  int error = 0;
  GifFileType* gif = w.gif;
  w.gif = nullptr;
  if (EGifCloseFile(gif, &error) != GIF_OK) w.fail("EGifCloseFile", error);
  return std::move(w.out);
}

}  // namespace gaitsynth::render
