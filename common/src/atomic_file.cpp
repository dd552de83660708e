#include "eti/common/atomic_file.hpp"

#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "eti/common/error.hpp"

namespace eti {
namespace fs = std::filesystem;
namespace {
fs::path directory_of(const fs::path& path) { return path.has_parent_path() ? path.parent_path() : fs::path("."); }

std::string temp_prefix(const fs::path& final_path) { return fmt::format(".{}.tmp-", final_path.filename().string()); }

// Temporaries of the same target left by a killed process (its pid no longer runs) are removed, so kills do not
// accumulate litter beside the outputs.
void remove_stale_temporaries(const fs::path& final_path) {
  const std::string prefix = temp_prefix(final_path);
  std::error_code ec;
  for (fs::directory_iterator it(directory_of(final_path), ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (!name.starts_with(prefix)) continue;
    const std::string rest = name.substr(prefix.size());
    const pid_t pid = static_cast<pid_t>(std::strtol(rest.c_str(), nullptr, 10));
    if (pid <= 0 || pid == ::getpid()) continue;
    if (::kill(pid, 0) != 0 && errno == ESRCH) {
      std::error_code ignored;
      fs::remove(it->path(), ignored);
    }
  }
}

fs::path temp_path_for(const fs::path& final_path) {
  std::random_device entropy;
  return directory_of(final_path) / fmt::format("{}{}-{:08x}", temp_prefix(final_path), ::getpid(), entropy());
}

enum class Placement { replace, never_replace };

void place(const fs::path& temp_path, const fs::path& final_path, Placement placement) {
  if (placement == Placement::replace) {
    std::error_code ec;
    fs::rename(temp_path, final_path, ec);
    if (ec) throw Error(fmt::format("cannot move {} into place: {}", final_path.string(), ec.message()));
    return;
  }
  // link() fails when the target exists: the one atomic "create this name with this content, or fail".
  if (::link(temp_path.c_str(), final_path.c_str()) != 0) {
    const int error = errno;
    if (error == EEXIST) throw Error(fmt::format("{} exists already; it is not overwritten", final_path.string()));
    throw Error(fmt::format("cannot move {} into place: {}", final_path.string(), std::strerror(error)));
  }
  std::error_code ignored;
  fs::remove(temp_path, ignored);
}

void write_through_temporary(const fs::path& final_path, const std::function<void(const fs::path&)>& write,
                             Placement placement) {
  remove_stale_temporaries(final_path);
  const fs::path temp_path = temp_path_for(final_path);
  try {
    write(temp_path);
    place(temp_path, final_path, placement);
  } catch (...) {
    std::error_code ignored;
    fs::remove(temp_path, ignored);
    throw;
  }
}
}  // namespace

void write_file_atomically(const fs::path& final_path, const std::function<void(const fs::path&)>& write) {
  write_through_temporary(final_path, write, Placement::replace);
}

void write_new_file_atomically(const fs::path& final_path, const std::function<void(const fs::path&)>& write) {
  if (fs::exists(final_path)) throw Error(fmt::format("{} exists already; it is not overwritten", final_path.string()));
  write_through_temporary(final_path, write, Placement::never_replace);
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
