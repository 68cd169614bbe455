#include "render/gl_renderer.hpp"

#include <GL/glcorearb.h>

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <stdexcept>
#include <unordered_map>
#include <vector>

namespace gaitsynth::render {
namespace {

// Every GL entry point the renderer uses, resolved from the context (never linked).
// clang-format off
#define GAITSYNTH_GL_FUNCTIONS(X)                                                                       \
  X(PFNGLGETSTRINGPROC, GetString) X(PFNGLGETERRORPROC, GetError) X(PFNGLGETINTEGERVPROC, GetIntegerv)  \
  X(PFNGLVIEWPORTPROC, Viewport) X(PFNGLCLEARCOLORPROC, ClearColor) X(PFNGLCLEARPROC, Clear)           \
  X(PFNGLENABLEPROC, Enable) X(PFNGLDISABLEPROC, Disable) X(PFNGLBLENDFUNCSEPARATEPROC, BlendFuncSeparate) \
  X(PFNGLCREATESHADERPROC, CreateShader) X(PFNGLSHADERSOURCEPROC, ShaderSource)                         \
  X(PFNGLCOMPILESHADERPROC, CompileShader) X(PFNGLGETSHADERIVPROC, GetShaderiv)                         \
  X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog) X(PFNGLDELETESHADERPROC, DeleteShader)                \
  X(PFNGLCREATEPROGRAMPROC, CreateProgram) X(PFNGLATTACHSHADERPROC, AttachShader)                       \
  X(PFNGLLINKPROGRAMPROC, LinkProgram) X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                           \
  X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog) X(PFNGLDELETEPROGRAMPROC, DeleteProgram)            \
  X(PFNGLUSEPROGRAMPROC, UseProgram) X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)                 \
  X(PFNGLUNIFORM2FPROC, Uniform2f) X(PFNGLUNIFORM1IPROC, Uniform1i)                                     \
  X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays) X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)             \
  X(PFNGLDELETEVERTEXARRAYSPROC, DeleteVertexArrays) X(PFNGLGENBUFFERSPROC, GenBuffers)                 \
  X(PFNGLBINDBUFFERPROC, BindBuffer) X(PFNGLBUFFERDATAPROC, BufferData) X(PFNGLDELETEBUFFERSPROC, DeleteBuffers) \
  X(PFNGLVERTEXATTRIBPOINTERPROC, VertexAttribPointer)                                                  \
  X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray) X(PFNGLDRAWARRAYSPROC, DrawArrays)       \
  X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers) X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer)             \
  X(PFNGLDELETEFRAMEBUFFERSPROC, DeleteFramebuffers)                                                    \
  X(PFNGLFRAMEBUFFERRENDERBUFFERPROC, FramebufferRenderbuffer)                                          \
  X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, CheckFramebufferStatus)                                            \
  X(PFNGLGENRENDERBUFFERSPROC, GenRenderbuffers) X(PFNGLBINDRENDERBUFFERPROC, BindRenderbuffer)         \
  X(PFNGLRENDERBUFFERSTORAGEPROC, RenderbufferStorage) X(PFNGLDELETERENDERBUFFERSPROC, DeleteRenderbuffers) \
  X(PFNGLREADPIXELSPROC, ReadPixels) X(PFNGLPIXELSTOREIPROC, PixelStorei)                               \
  X(PFNGLGENTEXTURESPROC, GenTextures) X(PFNGLBINDTEXTUREPROC, BindTexture)                             \
  X(PFNGLDELETETEXTURESPROC, DeleteTextures) X(PFNGLTEXIMAGE2DPROC, TexImage2D)                         \
  X(PFNGLTEXSUBIMAGE2DPROC, TexSubImage2D) X(PFNGLTEXPARAMETERIPROC, TexParameteri)                     \
  X(PFNGLACTIVETEXTUREPROC, ActiveTexture)
// clang-format on

struct GlApi {
#define GAITSYNTH_DECLARE(type, name) type name = nullptr;
  GAITSYNTH_GL_FUNCTIONS(GAITSYNTH_DECLARE)
#undef GAITSYNTH_DECLARE

  explicit GlApi(GlContext& context) {
#define GAITSYNTH_LOAD(type, name)                                 \
  name = reinterpret_cast<type>(context.proc_address("gl" #name)); \
  if (!name) throw std::runtime_error("GL entry point gl" #name " is missing");
    GAITSYNTH_GL_FUNCTIONS(GAITSYNTH_LOAD)
#undef GAITSYNTH_LOAD
  }
};

constexpr const char* kVertexShader = R"(#version 330 core
layout(location = 0) in vec2 a_position;
layout(location = 1) in vec4 a_segment;
layout(location = 2) in vec2 a_shape;
layout(location = 3) in vec2 a_texel;
layout(location = 4) in float a_mode;
layout(location = 5) in vec4 a_colour;
uniform vec2 u_size;
out vec2 v_position;
out vec2 v_texel;
flat out vec4 v_segment;
flat out vec2 v_shape;
flat out int v_mode;
flat out vec4 v_colour;
void main() {
  v_position = a_position;
  v_texel = a_texel;
  v_segment = a_segment;
  v_shape = a_shape;
  v_mode = int(a_mode + 0.5);
  v_colour = a_colour;
  gl_Position = vec4(2.0 * a_position.x / u_size.x - 1.0, 1.0 - 2.0 * a_position.y / u_size.y, 0.0, 1.0);
}
)";

// Coverage of the pixel by the primitive: 1 for solid fills, a one-pixel-wide linear ramp across
// the edge of capsules (segments, discs) and rings, the glyph bitmap for text.
constexpr const char* kFragmentShader = R"(#version 330 core
in vec2 v_position;
in vec2 v_texel;
flat in vec4 v_segment;
flat in vec2 v_shape;
flat in int v_mode;
flat in vec4 v_colour;
uniform sampler2D u_atlas;
out vec4 o_colour;
void main() {
  float coverage = 1.0;
  if (v_mode == 1) {
    vec2 a = v_segment.xy;
    vec2 ba = v_segment.zw - a;
    vec2 pa = v_position - a;
    float h = clamp(dot(pa, ba) / max(dot(ba, ba), 1e-6), 0.0, 1.0);
    coverage = clamp(v_shape.x - length(pa - ba * h) + 0.5, 0.0, 1.0);
  } else if (v_mode == 2) {
    float d = abs(length(v_position - v_segment.xy) - v_shape.x) - v_shape.y;
    coverage = clamp(0.5 - d, 0.0, 1.0);
  } else if (v_mode == 3) {
    coverage = texelFetch(u_atlas, ivec2(floor(v_texel)), 0).r;
  }
  if (coverage <= 0.0) discard;
  o_colour = vec4(v_colour.rgb, v_colour.a * coverage);
}
)";

constexpr int kAtlasSize = 2048;

struct GlyphKeyHash {
  std::size_t operator()(const GlyphKey& k) const noexcept {
    return std::hash<std::uint64_t>{}((static_cast<std::uint64_t>(k.codepoint) << 24) |
                                      (static_cast<std::uint64_t>(k.size) << 8) | k.face);
  }
};

// Makes the context current for the scope of a render, and releases it after.
class CurrentScope {
 public:
  explicit CurrentScope(GlContext& context) : context_(context) { context_.make_current(); }
  ~CurrentScope() { context_.release(); }

 private:
  GlContext& context_;
};

}  // namespace

struct GlRenderer::Impl {
  std::unique_ptr<GlContext> context;
  GlApi gl;
  GLuint program = 0, vao = 0, vbo = 0, fbo = 0, colour_buffer = 0, atlas = 0;
  GLint u_size = -1, u_atlas = -1;
  int fb_width = 0, fb_height = 0;
  GLint max_renderbuffer = 0;
  // glyph atlas: a shelf packer over a kAtlasSize² single-channel texture
  std::unordered_map<GlyphKey, std::pair<int, int>, GlyphKeyHash> atlas_slots;
  int shelf_x = 0, shelf_y = 0, shelf_h = 0;

  explicit Impl(std::unique_ptr<GlContext> c) : context(std::move(c)), gl(*context) {}

  GLuint compile(GLenum type, const char* source) {
    const GLuint shader = gl.CreateShader(type);
    gl.ShaderSource(shader, 1, &source, nullptr);
    gl.CompileShader(shader);
    GLint ok = 0;
    gl.GetShaderiv(shader, GL_COMPILE_STATUS, &ok);
    if (!ok) {
      char log[2048] = {};
      gl.GetShaderInfoLog(shader, sizeof log, nullptr, log);
      throw std::runtime_error(std::string("GL shader compilation failed: ") + log);
    }
    return shader;
  }

  void build() {
    const GLuint vs = compile(GL_VERTEX_SHADER, kVertexShader);
    const GLuint fs = compile(GL_FRAGMENT_SHADER, kFragmentShader);
    program = gl.CreateProgram();
    gl.AttachShader(program, vs);
    gl.AttachShader(program, fs);
    gl.LinkProgram(program);
    gl.DeleteShader(vs);
    gl.DeleteShader(fs);
    GLint ok = 0;
    gl.GetProgramiv(program, GL_LINK_STATUS, &ok);
    if (!ok) {
      char log[2048] = {};
      gl.GetProgramInfoLog(program, sizeof log, nullptr, log);
      throw std::runtime_error(std::string("GL program link failed: ") + log);
    }
    u_size = gl.GetUniformLocation(program, "u_size");
    u_atlas = gl.GetUniformLocation(program, "u_atlas");

    gl.GenVertexArrays(1, &vao);
    gl.BindVertexArray(vao);
    gl.GenBuffers(1, &vbo);
    gl.BindBuffer(GL_ARRAY_BUFFER, vbo);
    const auto attribute = [&](GLuint index, GLint size, GLenum type, GLboolean normalized, std::size_t offset) {
      gl.VertexAttribPointer(index, size, type, normalized, sizeof(Vertex), reinterpret_cast<const void*>(offset));
      gl.EnableVertexAttribArray(index);
    };
    attribute(0, 2, GL_FLOAT, GL_FALSE, offsetof(Vertex, x));
    attribute(1, 4, GL_FLOAT, GL_FALSE, offsetof(Vertex, ax));
    attribute(2, 2, GL_FLOAT, GL_FALSE, offsetof(Vertex, radius));
    attribute(3, 2, GL_FLOAT, GL_FALSE, offsetof(Vertex, u));
    attribute(4, 1, GL_FLOAT, GL_FALSE, offsetof(Vertex, mode));
    attribute(5, 4, GL_UNSIGNED_BYTE, GL_TRUE, offsetof(Vertex, rgba));

    gl.GenTextures(1, &atlas);
    gl.ActiveTexture(GL_TEXTURE0);
    gl.BindTexture(GL_TEXTURE_2D, atlas);
    gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
    std::vector<std::uint8_t> zeros(static_cast<std::size_t>(kAtlasSize) * kAtlasSize, 0);
    gl.TexImage2D(GL_TEXTURE_2D, 0, GL_R8, kAtlasSize, kAtlasSize, 0, GL_RED, GL_UNSIGNED_BYTE, zeros.data());
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);

    gl.GenFramebuffers(1, &fbo);
    gl.GenRenderbuffers(1, &colour_buffer);
    gl.GetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_renderbuffer);
    check("initialization");
  }

  void check(const char* what) {
    const GLenum error = gl.GetError();
    if (error != GL_NO_ERROR)
      throw std::runtime_error(std::string("GL error during ") + what + ": " + std::to_string(error));
  }

  void resize(int width, int height) {
    if (width == fb_width && height == fb_height) return;
    if (width > max_renderbuffer || height > max_renderbuffer)
      throw std::runtime_error("GL: an image of " + std::to_string(width) + "x" + std::to_string(height) +
                               " exceeds the renderbuffer limit of " + std::to_string(max_renderbuffer));
    gl.BindRenderbuffer(GL_RENDERBUFFER, colour_buffer);
    gl.RenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    gl.BindFramebuffer(GL_FRAMEBUFFER, fbo);
    gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colour_buffer);
    if (gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw std::runtime_error("GL: the offscreen framebuffer is incomplete");
    fb_width = width;
    fb_height = height;
  }

  // Places the glyph in the atlas if it is not there; false when the atlas is full.
  bool place(const GlyphKey& key, Font& font) {
    if (atlas_slots.count(key)) return true;
    const GlyphBitmap& g = font.glyph(key);
    if (g.width + 1 > kAtlasSize || g.rows + 1 > kAtlasSize) return false;
    if (shelf_x + g.width + 1 > kAtlasSize) {
      shelf_x = 0;
      shelf_y += shelf_h;
      shelf_h = 0;
    }
    if (shelf_y + g.rows + 1 > kAtlasSize) return false;
    gl.TexSubImage2D(GL_TEXTURE_2D, 0, shelf_x, shelf_y, g.width, g.rows, GL_RED, GL_UNSIGNED_BYTE, g.coverage.data());
    atlas_slots.emplace(key, std::make_pair(shelf_x, shelf_y));
    shelf_x += g.width + 1;
    shelf_h = std::max(shelf_h, g.rows + 1);
    return true;
  }

  void place_all(const std::vector<GlyphQuad>& glyphs, Font& font) {
    gl.ActiveTexture(GL_TEXTURE0);
    gl.BindTexture(GL_TEXTURE_2D, atlas);
    gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
    bool full = false;
    for (const GlyphQuad& q : glyphs)
      if (!place(q.key, font)) {
        full = true;
        break;
      }
    if (!full) return;
    // start the atlas over with only this list's glyphs
    atlas_slots.clear();
    shelf_x = shelf_y = shelf_h = 0;
    for (const GlyphQuad& q : glyphs)
      if (!place(q.key, font)) throw std::runtime_error("GL: the text of this image does not fit the glyph atlas");
  }
};

GlRenderer::GlRenderer(std::unique_ptr<GlContext> context) : impl_(std::make_unique<Impl>(std::move(context))) {
  CurrentScope current(*impl_->context);
  impl_->build();
}

GlRenderer::~GlRenderer() {
  if (!impl_) return;
  Impl& r = *impl_;
  try {
    r.context->make_current();
  } catch (const std::exception&) {
    return;  // the context goes with its objects
  }
  r.gl.DeleteTextures(1, &r.atlas);
  r.gl.DeleteRenderbuffers(1, &r.colour_buffer);
  r.gl.DeleteFramebuffers(1, &r.fbo);
  r.gl.DeleteBuffers(1, &r.vbo);
  r.gl.DeleteVertexArrays(1, &r.vao);
  r.gl.DeleteProgram(r.program);
  r.context->release();
}

std::string GlRenderer::description() {
  Impl& r = *impl_;
  CurrentScope current(*r.context);
  const auto text = [&](GLenum name) {
    const GLubyte* s = r.gl.GetString(name);
    return s ? std::string(reinterpret_cast<const char*>(s)) : std::string("?");
  };
  return text(GL_RENDERER) + ", " + text(GL_VERSION);
}

Image GlRenderer::render(const DrawList& list, Font& font) {
  Impl& r = *impl_;
  CurrentScope current(*r.context);
  const int w = list.width(), h = list.height();
  r.resize(w, h);
  r.place_all(list.glyphs(), font);

  // the geometry, then the text quads with their atlas coordinates
  std::vector<Vertex> vertices = list.vertices();
  vertices.reserve(vertices.size() + 6 * list.glyphs().size());
  for (const GlyphQuad& q : list.glyphs()) {
    const auto [tx, ty] = r.atlas_slots.at(q.key);
    Vertex proto{};
    proto.mode = 3;
    proto.rgba[0] = q.colour.r;
    proto.rgba[1] = q.colour.g;
    proto.rgba[2] = q.colour.b;
    proto.rgba[3] = q.colour.a;
    const float du[4] = {0, static_cast<float>(q.w), static_cast<float>(q.w), 0};
    const float dv[4] = {0, 0, static_cast<float>(q.h), static_cast<float>(q.h)};
    for (int corner : {0, 1, 2, 0, 2, 3}) {
      Vertex v = proto;
      v.x = q.rotated ? q.x + dv[corner] : q.x + du[corner];
      v.y = q.rotated ? q.y - du[corner] : q.y + dv[corner];
      v.u = static_cast<float>(tx) + du[corner];
      v.v = static_cast<float>(ty) + dv[corner];
      vertices.push_back(v);
    }
  }

  r.gl.BindFramebuffer(GL_FRAMEBUFFER, r.fbo);
  r.gl.Viewport(0, 0, w, h);
  r.gl.Disable(GL_DITHER);
  r.gl.Disable(GL_DEPTH_TEST);
  r.gl.Enable(GL_BLEND);
  r.gl.BlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  const Rgba bg = list.background();
  r.gl.ClearColor(bg.r / 255.0f, bg.g / 255.0f, bg.b / 255.0f, 1.0f);
  r.gl.Clear(GL_COLOR_BUFFER_BIT);
  if (!vertices.empty()) {
    r.gl.UseProgram(r.program);
    r.gl.Uniform2f(r.u_size, static_cast<float>(w), static_cast<float>(h));
    r.gl.Uniform1i(r.u_atlas, 0);
    r.gl.BindVertexArray(r.vao);
    r.gl.BindBuffer(GL_ARRAY_BUFFER, r.vbo);
    r.gl.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices.size() * sizeof(Vertex)), vertices.data(),
                    GL_STREAM_DRAW);
    r.gl.DrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(vertices.size()));
  }

  // read back, bottom-up rows, into a top-down image
  Image image;
  image.width = w;
  image.height = h;
  image.rgba.resize(static_cast<std::size_t>(w) * h * 4);
  std::vector<std::uint8_t> rows(image.rgba.size());
  r.gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
  r.gl.ReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rows.data());
  r.check("rendering");
  const std::size_t stride = static_cast<std::size_t>(w) * 4;
  for (int y = 0; y < h; ++y)
    std::memcpy(image.rgba.data() + static_cast<std::size_t>(y) * stride,
                rows.data() + static_cast<std::size_t>(h - 1 - y) * stride, stride);
  return image;
}

}  // namespace gaitsynth::render
