#include "eti/common/file_claim.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <utility>

namespace eti {
namespace {
// Open-file-description locks: unlike classic POSIX locks they are not dropped when the process closes another
// descriptor of the same file (HDF5 opens the file itself), and they do not conflict with HDF5's own flock().
bool lock_whole_file(int fd, short type, int command) {
  struct flock lock {};
  lock.l_type = type;
  lock.l_whence = SEEK_SET;
  return ::fcntl(fd, command, &lock) == 0;
}
}  // namespace

FileClaim FileClaim::create(const std::filesystem::path& path, Refusal& refusal) {
  refusal = Refusal::none;
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) {
    if (errno != EEXIST) return FileClaim();
    refusal = is_claimed(path) ? Refusal::exists_live : Refusal::exists_abandoned;
    return FileClaim();
  }
  if (!lock_whole_file(fd, F_WRLCK, F_OFD_SETLK)) {
    ::close(fd);
    refusal = Refusal::exists_live;
    return FileClaim();
  }
  return FileClaim(fd);
}

FileClaim::FileClaim(FileClaim&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}

FileClaim& FileClaim::operator=(FileClaim&& other) noexcept {
  if (this != &other) {
    release();
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

FileClaim::~FileClaim() { release(); }

void FileClaim::release() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

bool is_claimed(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  struct flock probe {};
  probe.l_type = F_WRLCK;
  probe.l_whence = SEEK_SET;
  const bool claimed = ::fcntl(fd, F_OFD_GETLK, &probe) == 0 && probe.l_type != F_UNLCK;
  ::close(fd);
  return claimed;
}
}  // namespace eti
