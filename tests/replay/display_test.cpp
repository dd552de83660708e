// Whether a window can open, checked before HighGUI's Qt would abort the process: DISPLAY unset, malformed, or
// naming a local X server that does not answer is refused with the reason and the alternatives; a listening socket
// is accepted.
#include "eti/replay/display.hpp"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>

#include "eti/common/error.hpp"

namespace eti {
namespace {
// Sets or unsets an environment variable for one test and puts the old value back.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value != nullptr)
      ::setenv(name, value, 1);
    else
      ::unsetenv(name);
  }
  ~ScopedEnv() {
    if (old_)
      ::setenv(name_, old_->c_str(), 1);
    else
      ::unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

// A listening socket in the abstract namespace where an X server of display `n` would listen.
class FakeXServer {
 public:
  explicit FakeXServer(int n) : fd_(::socket(AF_UNIX, SOCK_STREAM, 0)) {
    const std::string path = "/tmp/.X11-unix/X" + std::to_string(n);
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    std::memcpy(address.sun_path + 1, path.data(), path.size());
    const auto length = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + 1 + path.size());
    listening_ =
        fd_ >= 0 && ::bind(fd_, reinterpret_cast<const sockaddr*>(&address), length) == 0 && ::listen(fd_, 4) == 0;
  }
  ~FakeXServer() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool listening() const { return listening_; }

 private:
  int fd_;
  bool listening_ = false;
};

TEST(Display, NoDisplayIsRefusedWithTheAlternatives) {
  const ScopedEnv platform("QT_QPA_PLATFORM", nullptr);
  const ScopedEnv display("DISPLAY", nullptr);
  EXPECT_EQ(render::missing_display(), std::optional<std::string>("DISPLAY is not set"));
  try {
    render::require_display("eti view", "--keys or --script run it without a window");
    FAIL() << "no display must be refused";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "eti view needs a display (DISPLAY is not set); --keys or --script run it without a window");
  }
}

TEST(Display, ADisplayWithoutAServerOrMalformedIsRefused) {
  const ScopedEnv platform("QT_QPA_PLATFORM", nullptr);
  {
    const ScopedEnv display("DISPLAY", ":54321");
    EXPECT_EQ(render::missing_display(), std::optional<std::string>("no X server answers on DISPLAY :54321"));
  }
  {
    const ScopedEnv display("DISPLAY", "nonsense");
    EXPECT_EQ(render::missing_display(), std::optional<std::string>("DISPLAY 'nonsense' is not HOST:N"));
  }
  {
    const ScopedEnv display("DISPLAY", ":7x");
    EXPECT_EQ(render::missing_display(), std::optional<std::string>("DISPLAY ':7x' is not HOST:N"));
  }
}

TEST(Display, AnAnsweringServerOrAnotherPlatformIsAccepted) {
  const FakeXServer server(54322);
  ASSERT_TRUE(server.listening());
  {
    const ScopedEnv platform("QT_QPA_PLATFORM", nullptr);
    const ScopedEnv display("DISPLAY", ":54322.0");
    EXPECT_EQ(render::missing_display(), std::nullopt);
    EXPECT_NO_THROW(render::require_display("eti view", ""));
  }
  {
    const ScopedEnv platform("QT_QPA_PLATFORM", "offscreen");
    const ScopedEnv display("DISPLAY", nullptr);
    EXPECT_EQ(render::missing_display(), std::nullopt);
  }
  {
    const ScopedEnv platform("QT_QPA_PLATFORM", nullptr);
    const ScopedEnv display("DISPLAY", "otherhost:0");
    EXPECT_EQ(render::missing_display(), std::nullopt) << "a remote server is Qt's to reach";
  }
}
}  // namespace
}  // namespace eti
