// The EGL back-end on Mesa's surfaceless platform (no display, no window, no GPU needed: llvmpipe renders).
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <fmt/format.h>

#include <memory>

#include "eti/common/error.hpp"
#include "offscreen_backends.hpp"
#include "shared_library.hpp"

namespace eti::render {
namespace {
class EglContext final : public OffscreenContext {
 public:
  EglContext() : library_("libEGL.so.1") {
    if (!library_.loaded()) throw Error("EGL back-end: libEGL.so.1 is not installed (Debian: libegl1)");
    get_proc_ = library_.symbol<decltype(get_proc_)>("eglGetProcAddress");
    auto initialize = library_.symbol<decltype(&eglInitialize)>("eglInitialize");
    auto bind_api = library_.symbol<decltype(&eglBindAPI)>("eglBindAPI");
    auto choose_config = library_.symbol<decltype(&eglChooseConfig)>("eglChooseConfig");
    auto create_context = library_.symbol<decltype(&eglCreateContext)>("eglCreateContext");
    make_current_ = library_.symbol<decltype(make_current_)>("eglMakeCurrent");
    destroy_context_ = library_.symbol<decltype(destroy_context_)>("eglDestroyContext");
    terminate_ = library_.symbol<decltype(terminate_)>("eglTerminate");
    if (get_proc_ == nullptr || initialize == nullptr || create_context == nullptr || make_current_ == nullptr)
      throw Error("EGL back-end: libEGL lacks core EGL 1.4 functions");
    auto get_platform_display =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(get_proc_("eglGetPlatformDisplayEXT"));
    if (get_platform_display == nullptr) throw Error("EGL back-end: no EGL_EXT_platform_base");
    display_ = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    EGLint major = 0, minor = 0;
    if (display_ == EGL_NO_DISPLAY || initialize(display_, &major, &minor) == EGL_FALSE)
      throw Error("EGL back-end: the surfaceless platform is not available");
    bind_api(EGL_OPENGL_API);
    const EGLint config_attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLConfig config = nullptr;
    EGLint config_count = 0;
    choose_config(display_, config_attributes, &config, 1, &config_count);
    const EGLint context_attributes[] = {
        EGL_CONTEXT_MAJOR_VERSION,           3,       EGL_CONTEXT_MINOR_VERSION, 3, EGL_CONTEXT_OPENGL_PROFILE_MASK,
        EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    context_ =
        create_context(display_, config_count > 0 ? config : EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, context_attributes);
    if (context_ == EGL_NO_CONTEXT) {
      terminate_(display_);
      throw Error("EGL back-end: cannot create a 3.3 core-profile context");
    }
    if (make_current_(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_) == EGL_FALSE) {
      destroy_context_(display_, context_);
      terminate_(display_);
      throw Error("EGL back-end: cannot make a surfaceless context current");
    }
    gl_ = load_gl_functions(
        [](const char* name, void* self) -> void* {
          return reinterpret_cast<void*>(static_cast<EglContext*>(self)->get_proc_(name));
        },
        this);
  }
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;
  ~EglContext() override {
    make_current_(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    destroy_context_(display_, context_);
    terminate_(display_);
  }
  std::string backend_name() const override { return "egl"; }

 private:
  SharedLibrary library_;
  __eglMustCastToProperFunctionPointerType (*get_proc_)(const char*) = nullptr;
  EGLBoolean (*make_current_)(EGLDisplay, EGLSurface, EGLSurface, EGLContext) = nullptr;
  EGLBoolean (*destroy_context_)(EGLDisplay, EGLContext) = nullptr;
  EGLBoolean (*terminate_)(EGLDisplay) = nullptr;
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
};
}  // namespace

std::unique_ptr<OffscreenContext> create_egl_context() { return std::make_unique<EglContext>(); }
}  // namespace eti::render
