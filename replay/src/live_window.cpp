// The live recording window (HighGUI) and its keyboard: presses from HighGUI's key events, held keys from the X
// server's keyboard state (XQueryKeymap, libX11 loaded at run time so the build needs no X11 link).
#include <array>
#include <chrono>
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <utility>

#include "eti/replay/live_view.hpp"
#include "shared_library.hpp"

namespace eti::render {
namespace {
using Clock = std::chrono::steady_clock;

// The few Xlib calls, by dlsym (types as Xlib declares them: Display* is opaque, KeyCode an unsigned char).
class XKeyboardState {
 public:
  XKeyboardState() : library_("libX11.so.6") {
    if (!library_.loaded()) return;
    open_ = library_.symbol<void* (*)(const char*)>("XOpenDisplay");
    close_ = library_.symbol<int (*)(void*)>("XCloseDisplay");
    query_ = library_.symbol<int (*)(void*, char*)>("XQueryKeymap");
    to_keycode_ = library_.symbol<unsigned char (*)(void*, unsigned long)>("XKeysymToKeycode");
    if (open_ == nullptr || close_ == nullptr || query_ == nullptr || to_keycode_ == nullptr) return;
    display_ = open_(nullptr);
    if (display_ == nullptr) return;
    // Keysyms of lowercase Latin letters and the space bar are their ASCII codes.
    for (int key = 'a'; key <= 'z'; ++key)
      keys_.push_back({key, to_keycode_(display_, static_cast<unsigned long>(key))});
    keys_.push_back({' ', to_keycode_(display_, 0x20)});
  }
  ~XKeyboardState() {
    if (display_ != nullptr) close_(display_);
  }
  XKeyboardState(const XKeyboardState&) = delete;
  XKeyboardState& operator=(const XKeyboardState&) = delete;
  bool available() const { return display_ != nullptr; }
  std::vector<int> held() const {
    std::array<char, 32> bits{};
    query_(display_, bits.data());
    std::vector<int> out;
    for (const auto& [key, code] : keys_)
      if (code != 0 && (static_cast<unsigned char>(bits[code / 8]) >> (code % 8)) & 1) out.push_back(key);
    return out;
  }

 private:
  SharedLibrary library_;
  void* (*open_)(const char*) = nullptr;
  int (*close_)(void*) = nullptr;
  int (*query_)(void*, char*) = nullptr;
  unsigned char (*to_keycode_)(void*, unsigned long) = nullptr;
  void* display_ = nullptr;
  std::vector<std::pair<int, unsigned char>> keys_;
};

int ascii_of(int key) {
  if (key == 0x1000004 || key == 0x1000005 || key == 0xff0d || key == 0xff8d) return 13;  // Qt / GTK Enter
  if (key == 0x1000000 || key == 0xff1b) return 27;                                       // Esc
  if (key == 0x1000001 || key == 0xff09) return 9;                                        // Tab
  if (key > 0xff) return -1;                                                              // other special keys
  const int c = key & 0xff;
  return c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c;
}

class HighGuiLiveWindow : public LiveWindow {
 public:
  HighGuiLiveWindow(std::string title, double max_wall_s, std::vector<std::vector<std::string>>* shown_texts)
      : title_(std::move(title)), max_wall_s_(max_wall_s), shown_texts_(shown_texts), start_(Clock::now()) {
    // GUI_NORMAL: no toolbar, and no context menu to take the right button's drags (Qt).
    cv::namedWindow(title_, cv::WINDOW_AUTOSIZE | cv::WINDOW_GUI_NORMAL);
    cv::setMouseCallback(title_, &HighGuiLiveWindow::on_mouse, this);
    keyboard_.emplace();  // after the GUI's own X connection (Qt initialises Xlib threading first)
  }
  ~HighGuiLiveWindow() override { cv::destroyWindow(title_); }

  void show(const ShownFrame& frame) override {
    const cv::Mat rgba(frame.image.height, frame.image.width, CV_8UC4,
                       const_cast<std::uint8_t*>(frame.image.rgba.data()));
    cv::cvtColor(rgba, bgr_, cv::COLOR_RGBA2BGR);
    cv::imshow(title_, bgr_);
    shown_ = true;
    if (shown_texts_ != nullptr) shown_texts_->push_back(frame.texts);
  }

  std::vector<int> pressed_keys(int wait_ms) override {
    std::vector<int> keys;
    if (std::chrono::duration<double>(Clock::now() - start_).count() > max_wall_s_) return {27};
    if (shown_ && cv::getWindowProperty(title_, cv::WND_PROP_VISIBLE) == 0) return {27};  // closed by the user
    const int key = cv::waitKeyEx(std::max(1, wait_ms));
    if (key >= 0) {
      const int c = ascii_of(key);
      if (c >= 0) {
        keys.push_back(c);
        pressed_at_[c & 0xff] = Clock::now();
      }
    }
    return keys;
  }

  std::vector<int> held_keys() override {
    if (keyboard_->available()) return keyboard_->held();
    std::vector<int> out;
    const auto now = Clock::now();
    for (int key = 0; key < 256; ++key)
      if (pressed_at_[key] && now - *pressed_at_[key] < std::chrono::milliseconds(300)) out.push_back(key);
    return out;
  }

  bool reads_keyboard_state() const override { return keyboard_->available(); }

  MouseMotion mouse_motion() override { return std::exchange(mouse_, MouseMotion{}); }

 private:
  // HighGUI calls this from waitKeyEx, on this thread.
  static void on_mouse(int event, int x, int y, int flags, void* self) {
    auto& window = *static_cast<HighGuiLiveWindow*>(self);
    if (event == cv::EVENT_MOUSEWHEEL) {
      window.mouse_.wheel_notches += cv::getMouseWheelDelta(flags) / 120.0;  // 120 per notch (Qt, GTK)
      return;
    }
    if (event == cv::EVENT_MOUSEMOVE && window.last_mouse_) {
      const double dx = x - window.last_mouse_->x, dy = y - window.last_mouse_->y;
      // Shift + left drag turns as the right button does (for one-button mice and touch pads).
      const bool shift = (flags & cv::EVENT_FLAG_SHIFTKEY) != 0;
      if ((flags & cv::EVENT_FLAG_LBUTTON) && !shift) {
        window.mouse_.left_dx_px += dx;
        window.mouse_.left_dy_px += dy;
      } else if (flags & (cv::EVENT_FLAG_RBUTTON | cv::EVENT_FLAG_LBUTTON)) {
        window.mouse_.right_dx_px += dx;
        window.mouse_.right_dy_px += dy;
      }
    }
    window.last_mouse_ = cv::Point(x, y);
  }

  std::string title_;
  double max_wall_s_;
  std::vector<std::vector<std::string>>* shown_texts_;
  Clock::time_point start_;
  std::optional<XKeyboardState> keyboard_;
  std::array<std::optional<Clock::time_point>, 256> pressed_at_{};
  cv::Mat bgr_;
  bool shown_ = false;
  MouseMotion mouse_;
  std::optional<cv::Point> last_mouse_;
};
}  // namespace

std::unique_ptr<LiveWindow> make_live_window(const std::string& title, double max_wall_s,
                                             std::vector<std::vector<std::string>>* shown_texts) {
  return std::make_unique<HighGuiLiveWindow>(title, max_wall_s, shown_texts);
}
}  // namespace eti::render
