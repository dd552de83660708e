// The OSMesa back-end, loaded with dlopen so that machines without libOSMesa still run (with EGL).
#include <GL/osmesa.h>
#include <fmt/format.h>

#include <memory>
#include <vector>

#include "eti/common/error.hpp"
#include "offscreen_backends.hpp"
#include "shared_library.hpp"

namespace eti::render {
namespace {
class OsmesaContext final : public OffscreenContext {
 public:
  OsmesaContext() : library_("libOSMesa.so.8") {
    if (!library_.loaded()) throw Error("OSMesa back-end: libOSMesa.so.8 is not installed (Debian: libosmesa6)");
    create_ = library_.symbol<decltype(create_)>("OSMesaCreateContextAttribs");
    make_current_ = library_.symbol<decltype(make_current_)>("OSMesaMakeCurrent");
    destroy_ = library_.symbol<decltype(destroy_)>("OSMesaDestroyContext");
    get_proc_ = library_.symbol<decltype(get_proc_)>("OSMesaGetProcAddress");
    if (create_ == nullptr || make_current_ == nullptr || destroy_ == nullptr || get_proc_ == nullptr)
      throw Error("OSMesa back-end: libOSMesa lacks OSMesaCreateContextAttribs (needs Mesa 11.2 or later)");
    const int attributes[] = {OSMESA_FORMAT,
                              OSMESA_RGBA,
                              OSMESA_DEPTH_BITS,
                              24,
                              OSMESA_STENCIL_BITS,
                              8,
                              OSMESA_PROFILE,
                              OSMESA_CORE_PROFILE,
                              OSMESA_CONTEXT_MAJOR_VERSION,
                              3,
                              OSMESA_CONTEXT_MINOR_VERSION,
                              3,
                              0};
    context_ = create_(attributes, nullptr);
    if (context_ == nullptr) throw Error("OSMesa back-end: cannot create a 3.3 core-profile context");
    // The default framebuffer is a small dummy: all drawing goes to the renderer's framebuffer object.
    dummy_buffer_.resize(16 * 16 * 4);
    if (make_current_(context_, dummy_buffer_.data(), GL_UNSIGNED_BYTE, 16, 16) == 0) {
      destroy_(context_);
      throw Error("OSMesa back-end: cannot make the context current");
    }
    gl_ = load_gl_functions(
        [](const char* name, void* self) -> void* {
          return reinterpret_cast<void*>(static_cast<OsmesaContext*>(self)->get_proc_(name));
        },
        this);
  }
  OsmesaContext(const OsmesaContext&) = delete;
  OsmesaContext& operator=(const OsmesaContext&) = delete;
  ~OsmesaContext() override { destroy_(context_); }
  std::string backend_name() const override { return "osmesa"; }

 private:
  SharedLibrary library_;
  OSMesaContext (*create_)(const int*, OSMesaContext) = nullptr;
  GLboolean (*make_current_)(OSMesaContext, void*, GLenum, GLsizei, GLsizei) = nullptr;
  void (*destroy_)(OSMesaContext) = nullptr;
  OSMESAproc (*get_proc_)(const char*) = nullptr;
  OSMesaContext context_ = nullptr;
  std::vector<unsigned char> dummy_buffer_;
};
}  // namespace

std::unique_ptr<OffscreenContext> create_osmesa_context() { return std::make_unique<OsmesaContext>(); }
}  // namespace eti::render
