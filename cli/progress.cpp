#include "progress.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace eti::cli {
namespace {
constexpr double kMinInterval_s = 0.25;

// Whole counts as integers, trial seconds to a tenth.
std::string amount(double v) { return std::floor(v) == v ? fmt::format("{:.0f}", v) : fmt::format("{:.1f}", v); }

std::string duration_text(double s) {
  if (s < 60) return fmt::format("{:.0f} s", s);
  return fmt::format("{:.0f} min {:02.0f} s", std::floor(s / 60), s - 60 * std::floor(s / 60));
}
}  // namespace

Progress::Progress(std::string command, std::string unit, double total, bool forced)
    : command_(std::move(command)),
      unit_(std::move(unit)),
      total_(total),
      enabled_(forced || isatty(STDERR_FILENO) == 1),
      terminal_(isatty(STDERR_FILENO) == 1),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

Progress::~Progress() {
  if (!finished_ && enabled_ && terminal_) std::fputs("\n", stderr);  // leave the line (an error follows)
}

void Progress::update(double done) {
  last_done_ = done;
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (std::chrono::duration<double>(now - last_print_).count() < kMinInterval_s) return;
  last_print_ = now;
  print(done);
}

void Progress::finish() {
  if (!enabled_ || finished_) return;
  finished_ = true;
  const double done = total_ > 0 ? total_ : last_done_;
  if (terminal_ || done != last_printed_) print(done);  // whole lines: the last one is not repeated
  if (terminal_) std::fputs("\n", stderr);
}

void Progress::print(double done) {
  last_printed_ = done;
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::string line = fmt::format("{}: {}", command_, amount(done));
  if (total_ > 0) {
    line += fmt::format("/{} {} ({:.0f}%)", amount(total_), unit_, 100.0 * done / total_);
  } else {
    line += " " + unit_;
  }
  line += ", " + duration_text(elapsed_s) + " elapsed";
  if (total_ > 0 && done > 0 && done < total_)
    line += ", " + duration_text(elapsed_s * (total_ - done) / done) + " left";
  if (terminal_)
    std::fprintf(stderr, "\r%s   ", line.c_str());
  else
    std::fprintf(stderr, "%s\n", line.c_str());
  std::fflush(stderr);
}
}  // namespace eti::cli
