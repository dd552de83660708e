#pragma once
// An exclusive claim on a file being written (a recording's `.partial`): the file is created only if no file has
// its name, and an open-file-description lock is held on it while the claim lives, so that a second writer fails
// at once and a reader can tell a file being written now from one a killed writer left.
#include <filesystem>

namespace eti {

class FileClaim {
 public:
  enum class Refusal { none, exists_live, exists_abandoned };
  FileClaim() = default;
  /// Creates `path` (O_EXCL) and locks it. On refusal the claim is empty and `refusal` says why.
  static FileClaim create(const std::filesystem::path& path, Refusal& refusal);
  FileClaim(const FileClaim&) = delete;
  FileClaim& operator=(const FileClaim&) = delete;
  FileClaim(FileClaim&& other) noexcept;
  FileClaim& operator=(FileClaim&& other) noexcept;
  ~FileClaim();
  bool held() const { return fd_ >= 0; }
  /// Ends the claim (the lock goes with the descriptor); the file stays.
  void release();

 private:
  explicit FileClaim(int fd) : fd_(fd) {}
  int fd_ = -1;
};

/// True when a live process holds a FileClaim on `path`.
bool is_claimed(const std::filesystem::path& path);
}  // namespace eti
