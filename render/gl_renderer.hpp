// Draws a DrawList into an RGBA image with one GL context: one shader program, one vertex buffer,
// an offscreen framebuffer and a glyph atlas, all owned here. Not thread-safe: each thread owns
// its renderers (render.cpp keeps them thread_local).
#pragma once

#include <memory>
#include <string>

#include "render/draw_list.hpp"
#include "render/gl_context.hpp"
#include "render/render.hpp"
#include "render/text.hpp"

namespace gaitsynth::render {

class GlRenderer {
 public:
  // Takes the context, resolves the GL entry points and builds the program; throws
  // std::runtime_error naming what is missing.
  explicit GlRenderer(std::unique_ptr<GlContext> context);
  ~GlRenderer();
  GlRenderer(const GlRenderer&) = delete;
  GlRenderer& operator=(const GlRenderer&) = delete;

  Image render(const DrawList& list, Font& font);
  std::string description();  // "GL_RENDERER, GL_VERSION"

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gaitsynth::render
