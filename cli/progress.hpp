#pragma once
// A progress line on stderr for commands that run long (record, replay, render, features, cohort): done of total,
// the share, elapsed time and an ETA from the rate so far, at most four updates a second. On a terminal it rewrites
// one line; elsewhere it says nothing unless asked (--progress), and then writes whole lines.
#include <chrono>
#include <string>

namespace eti::cli {
class Progress {
 public:
  /// `command` names the line ("eti replay"), `unit` the things counted ("frames"); `total` 0: unknown (no share, no
  /// ETA). `forced`: also when stderr is not a terminal.
  Progress(std::string command, std::string unit, double total, bool forced);
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  ~Progress();
  void update(double done);
  /// The last line (done = total when the total is known) and the end of the line.
  void finish();

 private:
  void print(double done);
  std::string command_, unit_;
  double total_;
  bool enabled_, terminal_, finished_ = false;
  double last_done_ = 0;
  double last_printed_ = -1;  // the done of the last line printed
  std::chrono::steady_clock::time_point start_, last_print_;
};
}  // namespace eti::cli
