#pragma once
// dlopen / dlsym with RAII (private to the renderer). Libraries are opened RTLD_NODELETE: Mesa and its LLVM
// keep global state that is not safe to unload (and leak checkers then still name the library).
#include <dlfcn.h>

#include <string>

namespace eti::render {
class SharedLibrary {
 public:
  explicit SharedLibrary(const char* name) : handle_(dlopen(name, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE)) {}
  SharedLibrary(const SharedLibrary&) = delete;
  SharedLibrary& operator=(const SharedLibrary&) = delete;
  ~SharedLibrary() {
    if (handle_ != nullptr) dlclose(handle_);
  }
  bool loaded() const { return handle_ != nullptr; }
  template <class Function>
  Function symbol(const char* name) const {
    return reinterpret_cast<Function>(dlsym(handle_, name));
  }

 private:
  void* handle_;
};
}  // namespace eti::render
