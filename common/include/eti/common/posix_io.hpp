#pragma once
#include <string_view>

namespace eti {
/// Writes all of `data` to a descriptor (a pipe to a parent process), retrying short writes and interruptions;
/// false when the descriptor fails.
bool write_all(int fd, std::string_view data);
}  // namespace eti
