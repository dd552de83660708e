#pragma once
// What the fuzz targets share: the libFuzzer entry point's declaration (the replayer calls it too), the input as
// text, a scratch file for readers that take a path, and a small features CSV that ratings and models are joined to.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace eti::fuzz {
inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// A file in /dev/shm (else the temporary directory), one per process and name, that holds the latest input;
/// removed at exit.
class ScratchFile {
 public:
  explicit ScratchFile(std::string_view name);
  ~ScratchFile();
  ScratchFile(const ScratchFile&) = delete;
  ScratchFile& operator=(const ScratchFile&) = delete;
  /// Replaces the file's content by `bytes` and returns its path.
  const std::filesystem::path& write(std::string_view bytes);

 private:
  std::filesystem::path path_;
};

/// A features CSV of four trials by two subjects (t1, t2 by s1; t3, t4 by s2) with every contract column.
std::string_view sample_features_csv();
}  // namespace eti::fuzz
