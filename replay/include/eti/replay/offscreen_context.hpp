#pragma once
// An OpenGL 3.3+ core-profile context with no window, from one of two back-ends behind one interface:
// OSMesa (Mesa's off-screen library; Debian 12 ships it, Mesa 25.1 removed it) or EGL on the surfaceless platform.
// Drawing goes to a framebuffer object the renderer owns, so both back-ends render the same pixels.
#include <memory>
#include <string>

#include "eti/replay/gl_functions.hpp"

namespace eti::render {

enum class GlBackend { automatic, osmesa, egl };

/// "auto", "osmesa" or "egl"; throws eti::Error on anything else.
GlBackend parse_gl_backend(const std::string& name);

class OffscreenContext {
 public:
  virtual ~OffscreenContext() = default;
  /// The loaded GL function table (valid while this context lives and is current).
  const GlFunctions& gl() const { return gl_; }
  /// "osmesa" or "egl".
  virtual std::string backend_name() const = 0;
  /// GL_VERSION and GL_RENDERER, for logs and reports.
  std::string description() const;

 protected:
  GlFunctions gl_;
};

/// Creates and makes current a context of the requested back-end; `automatic` tries EGL first, then OSMesa.
/// Throws eti::Error with the reason when no back-end works.
std::unique_ptr<OffscreenContext> create_offscreen_context(GlBackend backend);
}  // namespace eti::render
