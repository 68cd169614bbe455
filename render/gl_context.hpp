// How a GL context is made, behind one small interface, so the drawing code does not care.
//
// The drawing code never calls a gl* symbol directly: it calls through a table of entry points
// that the context itself resolves (OSMesaGetProcAddress, eglGetProcAddress). Nothing links
// libGL, so OSMesa's drawing cannot be routed to another dispatcher, and the two backends can
// live in one process (even on one thread, one at a time: a render makes its context current
// and releases it when done).
#pragma once

#include <memory>
#include <string>

namespace gaitsynth::render {

using GlProc = void (*)();

class GlContext {
 public:
  virtual ~GlContext() = default;
  // Makes the context current on the calling thread (the one that created it).
  virtual void make_current() = 0;
  virtual void release() = 0;
  // A GL entry point by name, nullptr when missing.
  virtual GlProc proc_address(const char* name) = 0;
};

// A desktop GL 3.3 core context with no usable default framebuffer: draw into an FBO.
// Both throw std::runtime_error with the reason when the context cannot be created.
std::unique_ptr<GlContext> make_osmesa_context();
std::unique_ptr<GlContext> make_egl_context();

}  // namespace gaitsynth::render
