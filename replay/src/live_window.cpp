// The live recording window (HighGUI) and its keyboard, from the X server when it can be reached (x_keyboard.hpp):
// every press into the window in order (HighGUI's waitKey keeps one key per call and Qt takes the first Tab for its
// focus chain) and the held keys from the keyboard state; HighGUI's key events otherwise.
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <thread>
#include <utility>

#include "eti/replay/live_view.hpp"
#include "x_keyboard.hpp"

namespace eti::render {
namespace {
using Clock = std::chrono::steady_clock;

// The live window's key codes: ASCII with letters lowercased (Tab 9, Enter 13, Esc 27); -1 for other keys.
int live_key(int key) {
  if (key < 0 || key > 0xff) return -1;
  return key >= 'A' && key <= 'Z' ? key - 'A' + 'a' : key;
}

class HighGuiLiveWindow : public LiveWindow {
 public:
  HighGuiLiveWindow(std::string title, double max_wall_s, std::vector<std::vector<std::string>>* shown_texts)
      : title_(std::move(title)), max_wall_s_(max_wall_s), shown_texts_(shown_texts), start_(Clock::now()) {
    // GUI_NORMAL: no toolbar, and no context menu to take the right button's drags (Qt). NORMAL | KEEPRATIO: the
    // window can be resized (or scaled by the desktop) and the image, panes and panel together, is scaled to it
    // with its proportions kept; mouse positions stay in image pixels.
    cv::namedWindow(title_, cv::WINDOW_NORMAL | cv::WINDOW_KEEPRATIO | cv::WINDOW_GUI_NORMAL);
    cv::setMouseCallback(title_, &HighGuiLiveWindow::on_mouse, this);
    keyboard_.emplace();  // after the GUI's own X connection (Qt initialises Xlib threading first)
  }
  ~HighGuiLiveWindow() override {
    stop_sampling_ = true;
    if (sampler_.joinable()) sampler_.join();
    cv::destroyWindow(title_);
  }

  bool sample_keys(std::function<void(const KeySample&)> on_keys, double rate_hz) override {
    if (!keyboard_->available() || sampler_.joinable()) return false;
    sampled_ = true;
    const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate_hz));
    sampler_ = std::thread([this, on_keys = std::move(on_keys), period] {
      XKeyboard keyboard;  // its own X connection, used on this thread only
      std::vector<int> last_held;
      for (auto next = Clock::now(); !stop_sampling_; next += period) {
        std::this_thread::sleep_until(next);
        if (!keyboard.attached() && !keyboard.attach(title_)) continue;
        KeySample sample;
        for (int key : keyboard.pressed())
          if (live_key(key) >= 0) sample.pressed.push_back(live_key(key));
        sample.held = keyboard.held();
        sample.read_at = Clock::now();
        std::sort(sample.held.begin(), sample.held.end());
        if (sample.pressed.empty() && sample.held == last_held) continue;
        last_held = sample.held;
        on_keys(sample);
      }
    });
    return true;
  }

  void show(const ShownFrame& frame) override {
    const cv::Mat rgba(frame.image.height, frame.image.width, CV_8UC4,
                       const_cast<std::uint8_t*>(frame.image.rgba.data()));
    cv::cvtColor(rgba, bgr_, cv::COLOR_RGBA2BGR);
    cv::imshow(title_, bgr_);
    if (!shown_) cv::resizeWindow(title_, bgr_.cols, bgr_.rows);  // first shown at the image's own size
    shown_ = true;
    if (shown_texts_ != nullptr) shown_texts_->push_back(frame.texts);
  }

  std::vector<int> pressed_keys(int wait_ms) override {
    std::vector<int> keys;
    if (std::chrono::duration<double>(Clock::now() - start_).count() > max_wall_s_) return {27};
    if (shown_ && cv::getWindowProperty(title_, cv::WND_PROP_VISIBLE) == 0) return {27};  // closed by the user
    const bool from_x = keyboard_->attached();
    const std::vector<int> highgui = drain_highgui_keys(wait_ms);  // also runs the mouse callback
    if (sampled_) return {};                                       // the sampling thread has the keys
    for (int key : from_x ? keyboard_->pressed() : highgui) {
      const int c = live_key(key);
      if (c < 0) continue;
      keys.push_back(c);
      pressed_at_[c] = Clock::now();
    }
    if (!from_x && shown_) keyboard_->attach(title_);  // from the next call on, every press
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
  std::optional<XKeyboard> keyboard_;
  std::array<std::optional<Clock::time_point>, 256> pressed_at_{};
  cv::Mat bgr_;
  bool shown_ = false;
  MouseMotion mouse_;
  bool sampled_ = false;
  std::atomic<bool> stop_sampling_ = false;
  std::thread sampler_;
  std::optional<cv::Point> last_mouse_;
};
}  // namespace

std::unique_ptr<LiveWindow> make_live_window(const std::string& title, double max_wall_s,
                                             std::vector<std::vector<std::string>>* shown_texts) {
  return std::make_unique<HighGuiLiveWindow>(title, max_wall_s, shown_texts);
}
}  // namespace eti::render
