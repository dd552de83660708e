#include "eti/common/atomic_file.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <fstream>
#include <random>
#include <sstream>

#include "eti/common/error.hpp"

namespace eti {
namespace fs = std::filesystem;

void write_file_atomically(const fs::path& final_path, const std::function<void(const fs::path&)>& write) {
  const fs::path directory = final_path.has_parent_path() ? final_path.parent_path() : fs::path(".");
  std::random_device entropy;
  const fs::path temp_path =
      directory / fmt::format(".{}.tmp-{}-{:08x}", final_path.filename().string(), ::getpid(), entropy());
  try {
    write(temp_path);
    std::error_code ec;
    fs::rename(temp_path, final_path, ec);
    if (ec) throw Error(fmt::format("cannot move {} into place: {}", final_path.string(), ec.message()));
  } catch (...) {
    std::error_code ignored;
    fs::remove(temp_path, ignored);
    throw;
  }
}

void write_text_atomically(const fs::path& final_path, std::string_view text) {
  write_file_atomically(final_path, [&](const fs::path& temp_path) {
    std::ofstream out(temp_path, std::ios::binary | std::ios::trunc);
    if (!out) throw Error(fmt::format("cannot write {}", temp_path.string()));
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.flush();
    if (!out) throw Error(fmt::format("write failed for {}", final_path.string()));
  });
}

std::string read_text_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("cannot open {}", path.string()));
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}
}  // namespace eti
