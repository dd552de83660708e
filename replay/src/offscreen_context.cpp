#include "eti/replay/offscreen_context.hpp"

#include <fmt/format.h>

#include "eti/common/error.hpp"
#include "offscreen_backends.hpp"

namespace eti::render {
GlBackend parse_gl_backend(const std::string& name) {
  if (name == "auto") return GlBackend::automatic;
  if (name == "osmesa") return GlBackend::osmesa;
  if (name == "egl") return GlBackend::egl;
  throw Error(fmt::format("unknown GL back-end '{}' (auto, osmesa, egl)", name));
}

std::string OffscreenContext::description() const {
  auto text = [&](GLenum which) {
    const GLubyte* value = gl_.GetString(which);
    return value != nullptr ? std::string(reinterpret_cast<const char*>(value)) : std::string("?");
  };
  return fmt::format("{}: OpenGL {} on {}", backend_name(), text(GL_VERSION), text(GL_RENDERER));
}

std::unique_ptr<OffscreenContext> create_offscreen_context(GlBackend backend) {
  switch (backend) {
    case GlBackend::osmesa:
      return create_osmesa_context();
    case GlBackend::egl:
      return create_egl_context();
    case GlBackend::automatic:
      break;
  }
  try {
    return create_egl_context();
  } catch (const Error& egl_error) {
    try {
      return create_osmesa_context();
    } catch (const Error& osmesa_error) {
      throw Error(fmt::format("no offscreen OpenGL: {}; {}", egl_error.what(), osmesa_error.what()));
    }
  }
}
}  // namespace eti::render
