// The OSMesa backend: Mesa's off-screen library (gallium llvmpipe in Debian 12's libosmesa6),
// opened at the first draw (render/shared_library.hpp); the header gives the types only.
#include <GL/osmesa.h>

#include <array>
#include <stdexcept>

#include "render/gl_context.hpp"
#include "render/shared_library.hpp"

namespace gaitsynth::render {
namespace {

// The five OSMesa entry points this backend calls, resolved once per process.
struct OsMesaApi {
  SharedLibrary library{"libOSMesa.so.8", "libosmesa6"};
  decltype(&OSMesaCreateContextAttribs) create_context_attribs =
      library.function<decltype(&OSMesaCreateContextAttribs)>("OSMesaCreateContextAttribs");
  decltype(&OSMesaDestroyContext) destroy_context =
      library.function<decltype(&OSMesaDestroyContext)>("OSMesaDestroyContext");
  decltype(&OSMesaMakeCurrent) make_current = library.function<decltype(&OSMesaMakeCurrent)>("OSMesaMakeCurrent");
  decltype(&OSMesaGetProcAddress) get_proc_address =
      library.function<decltype(&OSMesaGetProcAddress)>("OSMesaGetProcAddress");
};

const OsMesaApi& osmesa() {
  static const OsMesaApi api;  // a failure throws again at the next attempt (the static stays unset)
  return api;
}

class OsMesaContext final : public GlContext {
 public:
  OsMesaContext() : api_(osmesa()) {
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
    context_ = api_.create_context_attribs(attributes, nullptr);
    if (!context_) throw std::runtime_error("OSMesa: cannot create a GL 3.3 core context (libosmesa6)");
  }
  ~OsMesaContext() override { api_.destroy_context(context_); }

  void make_current() override {
    // the default framebuffer is a token 4x4 buffer: everything is drawn into an FBO
    if (!api_.make_current(context_, buffer_.data(), GL_UNSIGNED_BYTE, 4, 4))
      throw std::runtime_error("OSMesa: OSMesaMakeCurrent failed");
  }
  void release() override { api_.make_current(nullptr, nullptr, 0, 0, 0); }
  GlProc proc_address(const char* name) override { return reinterpret_cast<GlProc>(api_.get_proc_address(name)); }

 private:
  const OsMesaApi& api_;
  OSMesaContext context_ = nullptr;
  std::array<unsigned char, 4 * 4 * 4> buffer_{};
};

}  // namespace

std::unique_ptr<GlContext> make_osmesa_context() { return std::make_unique<OsMesaContext>(); }

}  // namespace gaitsynth::render
