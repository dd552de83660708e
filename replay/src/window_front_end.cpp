// The HighGUI window front end of the replay viewer (OpenCV 4.6 on Debian is built with Qt 5): key presses from the
// X server (x_keyboard.hpp; HighGUI's own keys until the window is found there, or without X), the left mouse
// button from HighGUI's callback (called for every event while waitKeyEx processes them).
#include <chrono>
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>

#include "eti/common/error.hpp"
#include "eti/replay/replay_viewer.hpp"
#include "x_keyboard.hpp"

namespace eti::render {
namespace {
class WindowFrontEnd : public FrontEnd {
 public:
  WindowFrontEnd(std::string title, double max_wall_s, std::vector<std::vector<std::string>>* shown_texts)
      : title_(std::move(title)),
        max_wall_s_(max_wall_s),
        shown_texts_(shown_texts),
        start_(std::chrono::steady_clock::now()) {
    // GUI_NORMAL: no toolbar and no status bar (Qt's pixel read-out), and the wheel and the right button do not zoom.
    cv::namedWindow(title_, cv::WINDOW_AUTOSIZE | cv::WINDOW_GUI_NORMAL);
    cv::setMouseCallback(title_, &WindowFrontEnd::on_mouse, this);
    keyboard_.emplace();  // after the GUI's own X connection (Qt initialises Xlib threading first)
  }
  ~WindowFrontEnd() override { cv::destroyWindow(title_); }
  void show(const ShownFrame& frame) override {
    const cv::Mat rgba(frame.image.height, frame.image.width, CV_8UC4,
                       const_cast<std::uint8_t*>(frame.image.rgba.data()));
    cv::cvtColor(rgba, bgr_, cv::COLOR_RGBA2BGR);
    cv::imshow(title_, bgr_);
    shown_ = true;
    if (shown_texts_ != nullptr) shown_texts_->push_back(frame.texts);
  }
  std::vector<InputEvent> events(int wait_ms) override {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (elapsed > max_wall_s_) return {InputEvent::closing()};
    if (shown_ && cv::getWindowProperty(title_, cv::WND_PROP_VISIBLE) <= 0) return {InputEvent::closing()};
    const bool from_x = keyboard_->attached();
    const std::vector<int> highgui = drain_highgui_keys(wait_ms);  // also runs the mouse callback
    std::vector<InputEvent> out;
    for (int key : from_x ? keyboard_->pressed() : highgui) out.push_back(InputEvent::of_key(key));
    if (!from_x && shown_) keyboard_->attach(title_);  // from the next turn on, every press
    out.insert(out.end(), mouse_.begin(), mouse_.end());
    mouse_.clear();
    return out;
  }

 private:
  static void on_mouse(int event, int x, int y, int flags, void* self) {
    auto& window = *static_cast<WindowFrontEnd*>(self);
    using Kind = InputEvent::Kind;
    if (event == cv::EVENT_LBUTTONDOWN)
      window.mouse_.push_back(InputEvent::pointer(Kind::press, x, y));
    else if (event == cv::EVENT_LBUTTONUP)
      window.mouse_.push_back(InputEvent::pointer(Kind::release, x, y));
    else if (event == cv::EVENT_MOUSEMOVE && (flags & cv::EVENT_FLAG_LBUTTON))
      window.mouse_.push_back(InputEvent::pointer(Kind::drag, x, y));
  }

  std::string title_;
  double max_wall_s_;
  std::vector<std::vector<std::string>>* shown_texts_;
  std::chrono::steady_clock::time_point start_;
  std::optional<XKeyboard> keyboard_;
  std::vector<InputEvent> mouse_;
  cv::Mat bgr_;
  bool shown_ = false;
};
}  // namespace

std::unique_ptr<FrontEnd> make_window_front_end(const std::string& title, double max_wall_s,
                                                std::vector<std::vector<std::string>>* shown_texts) {
  return std::make_unique<WindowFrontEnd>(title, max_wall_s, shown_texts);
}
}  // namespace eti::render
