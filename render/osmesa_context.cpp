// The OSMesa backend: Mesa's off-screen library (gallium llvmpipe in Debian 12's libosmesa6).
#include <GL/osmesa.h>

#include <array>
#include <stdexcept>

#include "render/gl_context.hpp"

namespace gaitsynth::render {
namespace {

class OsMesaContext final : public GlContext {
 public:
  OsMesaContext() {
    const int attributes[] = {OSMESA_FORMAT,
                              OSMESA_RGBA,
                              OSMESA_DEPTH_BITS,
                              0,
                              OSMESA_STENCIL_BITS,
                              0,
                              OSMESA_ACCUM_BITS,
                              0,
                              OSMESA_PROFILE,
                              OSMESA_CORE_PROFILE,
                              OSMESA_CONTEXT_MAJOR_VERSION,
                              3,
                              OSMESA_CONTEXT_MINOR_VERSION,
                              3,
                              0};
    context_ = OSMesaCreateContextAttribs(attributes, nullptr);
    if (!context_) throw std::runtime_error("OSMesa: cannot create a GL 3.3 core context (libosmesa6)");
  }
  ~OsMesaContext() override { OSMesaDestroyContext(context_); }

  void make_current() override {
    // the default framebuffer is a token 4x4 buffer: everything is drawn into an FBO
    if (!OSMesaMakeCurrent(context_, buffer_.data(), GL_UNSIGNED_BYTE, 4, 4))
      throw std::runtime_error("OSMesa: OSMesaMakeCurrent failed");
  }
  void release() override { OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0); }
  GlProc proc_address(const char* name) override { return reinterpret_cast<GlProc>(OSMesaGetProcAddress(name)); }

 private:
  OSMesaContext context_ = nullptr;
  std::array<unsigned char, 4 * 4 * 4> buffer_{};
};

}  // namespace

std::unique_ptr<GlContext> make_osmesa_context() { return std::make_unique<OsMesaContext>(); }

}  // namespace gaitsynth::render
