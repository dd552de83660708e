#pragma once
#include <string_view>

namespace eti {
/// Semantic version of the toolchain (CMake project version).
std::string_view tool_version();
/// Short git hash of the source tree at configure time, "-dirty" when it had uncommitted changes.
std::string_view git_hash();
/// Build type, compiler and sanitizer flags, as written into every log's metadata.
std::string_view build_flags();
}  // namespace eti
