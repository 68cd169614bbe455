// The EGL backend: Mesa's EGL_MESA_platform_surfaceless (libegl-mesa0 behind glvnd's libEGL, with
// llvmpipe from libgl1-mesa-dri when there is no GPU), a configless, surfaceless desktop GL 3.3
// core context. GL entry points come from eglGetProcAddress (EGL_KHR_get_all_proc_addresses),
// never from libGL. libEGL itself is opened at the first draw (render/shared_library.hpp); the
// headers give the types only.
#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstdio>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <string>

#include "render/gl_context.hpp"
#include "render/shared_library.hpp"

namespace gaitsynth::render {
namespace {

// The EGL entry points this backend calls, resolved once per process.
struct EglApi {
  SharedLibrary library{"libEGL.so.1", "libegl1"};
#define GAITSYNTH_EGL_FUNCTION(name) decltype(&::name) name = library.function<decltype(&::name)>(#name)
  GAITSYNTH_EGL_FUNCTION(eglQueryString);
  GAITSYNTH_EGL_FUNCTION(eglGetProcAddress);
  GAITSYNTH_EGL_FUNCTION(eglInitialize);
  GAITSYNTH_EGL_FUNCTION(eglGetError);
  GAITSYNTH_EGL_FUNCTION(eglBindAPI);
  GAITSYNTH_EGL_FUNCTION(eglCreateContext);
  GAITSYNTH_EGL_FUNCTION(eglDestroyContext);
  GAITSYNTH_EGL_FUNCTION(eglMakeCurrent);
  GAITSYNTH_EGL_FUNCTION(eglReleaseThread);
#undef GAITSYNTH_EGL_FUNCTION
};

const EglApi& egl() {
  static const EglApi api;  // a failure throws again at the next attempt (the static stays unset)
  return api;
}

std::string hex(EGLint code) {
  char text[16];
  std::snprintf(text, sizeof text, "0x%04x", static_cast<unsigned>(code));
  return text;
}

bool has_extension(const char* list, const char* name) {
  if (!list) return false;
  const std::size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += n)
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  return false;
}

// The process's one surfaceless display, initialized on first use and never terminated (other
// threads may still hold contexts on it at exit).
struct Display {
  EGLDisplay display = EGL_NO_DISPLAY;
  std::string error;
};

const Display& surfaceless_display() {
  static Display d;
  static std::once_flag once;
  std::call_once(once, [] {
    const char* client = egl().eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!has_extension(client, "EGL_MESA_platform_surfaceless")) {
      d.error = "EGL: the client does not offer EGL_MESA_platform_surfaceless (is libegl-mesa0 installed?)";
      return;
    }
    const auto get_platform_display =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(egl().eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (!get_platform_display) {
      d.error = "EGL: eglGetPlatformDisplayEXT is missing";
      return;
    }
    EGLDisplay display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    EGLint major = 0, minor = 0;
    if (display == EGL_NO_DISPLAY || !egl().eglInitialize(display, &major, &minor)) {
      d.error = "EGL: cannot initialize the surfaceless display (error " + hex(egl().eglGetError()) +
                "; is libgl1-mesa-dri installed for llvmpipe?)";
      return;
    }
    const char* extensions = egl().eglQueryString(display, EGL_EXTENSIONS);
    for (const char* needed : {"EGL_KHR_surfaceless_context", "EGL_KHR_create_context"}) {
      if (!has_extension(extensions, needed)) {
        d.error = std::string("EGL: the surfaceless display lacks ") + needed;
        return;
      }
    }
    if (!has_extension(extensions, "EGL_KHR_no_config_context") &&
        !has_extension(extensions, "EGL_MESA_configless_context")) {
      d.error = "EGL: the surfaceless display lacks EGL_KHR_no_config_context";
      return;
    }
    d.display = display;
  });
  return d;
}

class EglContext final : public GlContext {
 public:
  EglContext() {
    const Display& d = surfaceless_display();
    if (d.display == EGL_NO_DISPLAY) throw std::runtime_error(d.error);
    display_ = d.display;
    if (!egl().eglBindAPI(EGL_OPENGL_API)) throw std::runtime_error("EGL: desktop OpenGL is not available");
    const EGLint attributes[] = {
        EGL_CONTEXT_MAJOR_VERSION,           3,       EGL_CONTEXT_MINOR_VERSION, 3, EGL_CONTEXT_OPENGL_PROFILE_MASK,
        EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    context_ = egl().eglCreateContext(display_, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attributes);
    if (context_ == EGL_NO_CONTEXT)
      throw std::runtime_error("EGL: cannot create a GL 3.3 core context (error " + hex(egl().eglGetError()) + ")");
  }
  ~EglContext() override {
    egl().eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    egl().eglDestroyContext(display_, context_);
    egl().eglReleaseThread();
  }

  void make_current() override {
    egl().eglBindAPI(EGL_OPENGL_API);  // the bound API is per thread
    if (!egl().eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_))
      throw std::runtime_error("EGL: eglMakeCurrent failed (error " + hex(egl().eglGetError()) + ")");
  }
  void release() override { egl().eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT); }
  GlProc proc_address(const char* name) override { return reinterpret_cast<GlProc>(egl().eglGetProcAddress(name)); }

 private:
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
};

}  // namespace

std::unique_ptr<GlContext> make_egl_context() { return std::make_unique<EglContext>(); }

}  // namespace gaitsynth::render
