#include "eti/replay/gl_functions.hpp"

#include <fmt/format.h>

#include <string>

#include "eti/common/error.hpp"

namespace eti::render {
GlFunctions load_gl_functions(GetProcAddress get_proc, void* user) {
  GlFunctions gl;
#define ETI_GL_LOAD(ret, name, args)                                   \
  gl.name = reinterpret_cast<ret(*) args>(get_proc("gl" #name, user)); \
  if (gl.name == nullptr) throw Error(fmt::format("OpenGL function gl{} is not available", #name));
  ETI_GL_FUNCTIONS(ETI_GL_LOAD)
#undef ETI_GL_LOAD
  return gl;
}
}  // namespace eti::render
