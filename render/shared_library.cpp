#include "render/shared_library.hpp"

#include <dlfcn.h>

#include <stdexcept>

namespace gaitsynth::render {

SharedLibrary::SharedLibrary(const char* soname, const char* package) : soname_(soname) {
  // RTLD_LOCAL: the GL symbols stay out of the global namespace, so the two backends never
  // resolve each other's entry points.
  handle_ = dlopen(soname, RTLD_NOW | RTLD_LOCAL);
  if (!handle_) {
    const char* why = dlerror();
    throw std::runtime_error(std::string("cannot open ") + soname + " (" + (why ? why : "unknown reason") +
                             "; is the Debian package " + package + " installed?)");
  }
}

SharedLibrary::~SharedLibrary() {
  // Left open on purpose: Mesa registers exit handlers and thread-local state that must outlive
  // every context; closing it at static destruction time crashes on some drivers.
}

void* SharedLibrary::symbol(const char* name) const {
  dlerror();
  void* address = dlsym(handle_, name);
  if (!address) throw std::runtime_error(std::string(soname_) + " has no symbol " + name);
  return address;
}

}  // namespace gaitsynth::render
