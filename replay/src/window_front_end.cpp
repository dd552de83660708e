// The HighGUI window front end of the replay viewer (OpenCV 4.6 on Debian is built with Qt 5).
#include <chrono>
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>

#include "eti/common/error.hpp"
#include "eti/replay/replay_viewer.hpp"

namespace eti::render {
namespace {
class WindowFrontEnd : public FrontEnd {
 public:
  WindowFrontEnd(std::string title, double max_wall_s, std::vector<std::vector<std::string>>* shown_texts)
      : title_(std::move(title)),
        max_wall_s_(max_wall_s),
        shown_texts_(shown_texts),
        start_(std::chrono::steady_clock::now()) {
    cv::namedWindow(title_, cv::WINDOW_AUTOSIZE);
  }
  ~WindowFrontEnd() override { cv::destroyWindow(title_); }
  void show(const ShownFrame& frame) override {
    const cv::Mat rgba(frame.image.height, frame.image.width, CV_8UC4,
                       const_cast<std::uint8_t*>(frame.image.rgba.data()));
    cv::Mat bgr;
    cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
    cv::imshow(title_, bgr);
    if (shown_texts_ != nullptr) shown_texts_->push_back(frame.texts);
  }
  int next_key(int wait_ms) override {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (elapsed > max_wall_s_) return 'q';
    const int key = cv::waitKeyEx(std::max(1, wait_ms));
    if (key < 0) return -1;
    if (key == 0x1000004 || key == 0x1000005 || key == 0xff0d) return '\r';  // Qt / GTK Enter codes
    if (key == 0x1000000) return 27;
    if (key == 0x1000003) return 8;
    return key & 0xff;
  }

 private:
  std::string title_;
  double max_wall_s_;
  std::vector<std::vector<std::string>>* shown_texts_;
  std::chrono::steady_clock::time_point start_;
};
}  // namespace

std::unique_ptr<FrontEnd> make_window_front_end(const std::string& title, double max_wall_s,
                                                std::vector<std::vector<std::string>>* shown_texts) {
  return std::make_unique<WindowFrontEnd>(title, max_wall_s, shown_texts);
}
}  // namespace eti::render
