#pragma once
#include <filesystem>
#include <functional>
#include <string_view>

namespace eti {
/// Writes `final_path` atomically: `write` fills a temporary file beside it, which is renamed over the target
/// only when `write` returns normally. On any exception the temporary is removed and the target is untouched.
void write_file_atomically(const std::filesystem::path& final_path,
                           const std::function<void(const std::filesystem::path& temp_path)>& write);

/// As write_file_atomically, for files that are never replaced (recordings, recovered logs): the temporary takes
/// the final name only if no file has it, atomically; otherwise eti::Error and the existing file is untouched.
/// Temporaries of either kind left by a killed process are removed by the next write of the same name.
void write_new_file_atomically(const std::filesystem::path& final_path,
                               const std::function<void(const std::filesystem::path& temp_path)>& write);

/// Convenience: writes the whole text atomically.
void write_text_atomically(const std::filesystem::path& final_path, std::string_view text);

/// Reads a whole text file; throws eti::Error naming the path when it cannot be read.
std::string read_text_file(const std::filesystem::path& path);
}  // namespace eti
