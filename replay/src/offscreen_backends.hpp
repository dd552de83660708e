#pragma once
// The two back-end factories (private to the renderer).
#include <memory>

#include "eti/replay/offscreen_context.hpp"

namespace eti::render {
std::unique_ptr<OffscreenContext> create_osmesa_context();
std::unique_ptr<OffscreenContext> create_egl_context();
}  // namespace eti::render
