#include "eti/replay/display.hpp"

#include <fmt/format.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <charconv>
#include <cstdlib>
#include <cstring>

#include "eti/common/error.hpp"

namespace eti::render {
namespace {
// An X server's local socket: the file /tmp/.X11-unix/X<n>, or the same name in the abstract namespace.
bool local_x_server_answers(int display_number) {
  const std::string path = fmt::format("/tmp/.X11-unix/X{}", display_number);
  for (const bool abstract : {false, true}) {
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return false;
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    const std::size_t offset = abstract ? 1 : 0;  // sun_path[0] == 0: abstract
    std::memcpy(address.sun_path + offset, path.data(), std::min(path.size(), sizeof(address.sun_path) - 1 - offset));
    const auto length = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + offset + path.size());
    const bool connected = ::connect(fd, reinterpret_cast<const sockaddr*>(&address), length) == 0;
    ::close(fd);
    if (connected) return true;
  }
  return false;
}
}  // namespace

std::optional<std::string> missing_display() {
  if (const char* platform = std::getenv("QT_QPA_PLATFORM"); platform != nullptr && *platform != '\0') return {};
  const char* display = std::getenv("DISPLAY");
  if (display == nullptr || *display == '\0') return std::string("DISPLAY is not set");
  const std::string_view text(display);
  const std::size_t colon = text.rfind(':');
  if (colon == std::string_view::npos) return fmt::format("DISPLAY '{}' is not HOST:N", text);
  const std::string_view host = text.substr(0, colon);
  if (!host.empty() && host != "unix") return {};  // a remote server: Qt will say whether it answers
  const std::string_view rest = text.substr(colon + 1);
  int number = -1;
  const auto [end, error] = std::from_chars(rest.data(), rest.data() + rest.size(), number);
  if (error != std::errc() || number < 0 || (end != rest.data() + rest.size() && *end != '.'))
    return fmt::format("DISPLAY '{}' is not HOST:N", text);
  if (!local_x_server_answers(number)) return fmt::format("no X server answers on DISPLAY {}", text);
  return {};
}

void require_display(std::string_view command, std::string_view alternatives) {
  if (const std::optional<std::string> why = missing_display())
    throw Error(fmt::format("{} needs a display ({}); {}", command, *why, alternatives));
}
}  // namespace eti::render
