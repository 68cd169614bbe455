// A system library opened at run time (dlopen) instead of linked. The GL libraries pull in Mesa's
// llvmpipe (LLVM, z3 and more) at process start when they are linked; opened on the first draw,
// they cost nothing to the commands and servers that never draw (docs/architecture.md, "render").
#pragma once

#include <string>

namespace gaitsynth::render {

class SharedLibrary {
 public:
  // Opens `soname` (for example "libOSMesa.so.8"); throws std::runtime_error with dlerror()'s
  // reason and `package`, the Debian package that provides it, when it cannot be opened.
  SharedLibrary(const char* soname, const char* package);
  ~SharedLibrary();
  SharedLibrary(const SharedLibrary&) = delete;
  SharedLibrary& operator=(const SharedLibrary&) = delete;

  // The address of `name`; throws std::runtime_error naming the symbol and the library when absent.
  void* symbol(const char* name) const;

  // `symbol` cast to the function pointer type F.
  template <class F>
  F function(const char* name) const {
    return reinterpret_cast<F>(symbol(name));
  }

 private:
  void* handle_ = nullptr;
  std::string soname_;
};

}  // namespace gaitsynth::render
