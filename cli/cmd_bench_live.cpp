// eti bench live: the trainee's live window measured as a trainee meets it. Runs `eti record --input interactive`
// under the current DISPLAY (or an Xvfb of its own when there is none), drives it with scripted key presses
// (xdotool through XTEST, as a keyboard would: W held, then S held, the blade forward and back) and prints the
// frames shown per second, the simulation's trial time against the wall clock, and the input-to-photon latency:
// from a key being down in the X server to the first frame shown whose blade moved (median and max over the presses).
// The log it records is replay-verified. The figures come from the window's own trace (--trace-shown): each frame's
// steady-clock time after it was handed to the window, its blade position and what composing and showing it cost.
#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <thread>

#include "child_output.hpp"
#include "eti/common/error.hpp"
#include "registry.hpp"

extern char** environ;

namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct Options {
  std::string scene = "term-default";
  std::string size = "640x480";
  std::string backend = "osmesa";
  int threads = 1;
  int presses = 6;
  double hold_s = 0.4;
  double warmup_s = 2.0;
};

double steady_now_s() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

// Starts `argv` with stdout and stderr to `log` (or /dev/null); the child's pid.
pid_t spawn_child(const std::vector<std::string>& argv, const std::string& log = "/dev/null") {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int status = posix_spawnp(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (status != 0) throw eti::Error(fmt::format("eti bench live: cannot start {}", argv[0]));
  return pid;
}

// Runs `argv` to its end; its exit status.
int run_child(const std::vector<std::string>& argv) {
  int status = 0;
  waitpid(spawn_child(argv), &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

bool display_answers() { return std::getenv("DISPLAY") != nullptr && run_child({"xdotool", "getmouselocation"}) == 0; }

// An Xvfb of our own on a display number nobody holds, when DISPLAY has no server; stopped when destroyed.
class OwnXvfb {
 public:
  OwnXvfb() {
    for (int attempt = 0; attempt < 8; ++attempt) {
      const int number = 600 + (getpid() + 37 * attempt) % 300;
      if (fs::exists(fmt::format("/tmp/.X{}-lock", number))) continue;
      display_ = fmt::format(":{}", number);
      pid_ = spawn_child({"Xvfb", display_, "-screen", "0", "1280x800x24", "-nolisten", "tcp"});
      setenv("DISPLAY", display_.c_str(), 1);
      for (int i = 0; i < 100 && !display_answers(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
      if (display_answers()) return;
      stop();
    }
    throw eti::Error("eti bench live: no display, and no Xvfb could be started (is Xvfb installed?)");
  }
  ~OwnXvfb() { stop(); }
  OwnXvfb(const OwnXvfb&) = delete;
  OwnXvfb& operator=(const OwnXvfb&) = delete;
  const std::string& display() const { return display_; }

 private:
  void stop() {
    if (pid_ <= 0) return;
    kill(pid_, SIGTERM);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }
  pid_t pid_ = -1;
  std::string display_;
};

struct ShownLine {
  double shown_s = 0, trial_s = 0;
  double blade[3] = {0, 0, 0};
  double compose_ms = 0, show_ms = 0;
};

std::vector<ShownLine> read_trace(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw eti::Error(fmt::format("eti bench live: the window wrote no trace ({})", path.string()));
  std::vector<ShownLine> lines;
  std::string text;
  while (std::getline(in, text)) {
    std::istringstream fields(text);
    ShownLine line;
    double tube[3];
    fields >> line.shown_s >> line.trial_s >> line.blade[0] >> line.blade[1] >> line.blade[2] >> tube[0] >> tube[1] >>
        tube[2] >> line.compose_ms >> line.show_ms;
    if (fields) lines.push_back(line);
  }
  return lines;
}

// A key press: when xdotool had sent it (s, steady clock: the key is down in the X server) and how long xdotool
// took to start, connect and send it.
struct Press {
  double sent_s = 0, send_ms = 0;
};

// Waits for the window, points into it (the keys go to the window under the pointer), lets it warm up, then holds
// W and S in turn `presses` times, and finishes the trial with Return.
std::vector<Press> drive(const Options& options) {
  std::string window;
  for (int i = 0; i < 600 && window.empty(); ++i) {
    FILE* pipe = popen("xdotool search --name 'eti record' 2>/dev/null | head -n1", "r");
    char buffer[64] = {0};
    if (pipe != nullptr) {
      if (fgets(buffer, sizeof buffer, pipe) != nullptr) window = buffer;
      pclose(pipe);
    }
    while (!window.empty() && std::isspace(static_cast<unsigned char>(window.back()))) window.pop_back();
    if (window.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (window.empty()) throw eti::Error("eti bench live: the eti record window did not appear within a minute");
  run_child({"xdotool", "mousemove", "--window", window, "20", "20"});
  std::this_thread::sleep_for(std::chrono::duration<double>(options.warmup_s));
  std::vector<Press> presses;
  for (int i = 0; i < options.presses; ++i) {
    const std::string key = i % 2 == 0 ? "w" : "s";
    Press press;
    const double start_s = steady_now_s();
    run_child({"xdotool", "keydown", key});
    press.sent_s = steady_now_s();
    press.send_ms = 1e3 * (press.sent_s - start_s);
    presses.push_back(press);
    std::this_thread::sleep_for(std::chrono::duration<double>(options.hold_s));
    run_child({"xdotool", "keyup", key});
    std::this_thread::sleep_for(std::chrono::duration<double>(0.6));
  }
  run_child({"xdotool", "key", "Return"});
  return presses;
}

double median(std::vector<double> values) {
  if (values.empty()) return std::nan("");
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

// Per press: from the key being down in the X server to the first frame shown after it whose blade is not where the
// last frame shown before it had it (NaN when no such frame).
std::vector<double> latencies_ms(const std::vector<ShownLine>& shown, const std::vector<Press>& presses) {
  std::vector<double> out;
  for (const Press& press : presses) {
    const ShownLine* before = nullptr;
    double latency = std::nan("");
    for (const ShownLine& line : shown) {
      if (line.shown_s <= press.sent_s) {
        before = &line;
        continue;
      }
      if (before == nullptr) break;
      const double moved = std::hypot(line.blade[0] - before->blade[0], line.blade[1] - before->blade[1],
                                      line.blade[2] - before->blade[2]);
      if (moved > 1e-7) {
        latency = 1e3 * (line.shown_s - press.sent_s);
        break;
      }
    }
    out.push_back(latency);
  }
  return out;
}

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  double one = 0, five = 0;
  in >> one >> five;
  return fmt::format("{:.2f} (1 min), {:.2f} (5 min) on {} cores", one, five, std::thread::hardware_concurrency());
}

void report(const Options& options, const std::vector<ShownLine>& shown, const std::vector<Press>& presses) {
  // The driven interval: from the first press to the last frame before Return.
  std::vector<ShownLine> window;
  for (const ShownLine& line : shown)
    if (!presses.empty() && line.shown_s >= presses.front().sent_s) window.push_back(line);
  if (window.size() < 2)
    throw eti::Error("eti bench live: fewer than two frames were shown while the keys were driven");
  const double wall_s = window.back().shown_s - window.front().shown_s;
  const double trial_s = window.back().trial_s - window.front().trial_s;
  std::vector<double> compose, show, send;
  for (const ShownLine& line : window) {
    compose.push_back(line.compose_ms);
    show.push_back(line.show_ms);
  }
  for (const Press& press : presses) send.push_back(press.send_ms);
  const std::vector<double> latency = latencies_ms(shown, presses);
  const auto missed = std::count_if(latency.begin(), latency.end(), [](double v) { return std::isnan(v); });
  std::vector<double> measured;
  for (double v : latency)
    if (!std::isnan(v)) measured.push_back(v);
  std::cout << fmt::format(
      "live window: {} shown {:.1f} fps over {:.1f} s driven; simulation {:.2f}x real time (trial {:.2f} s); "
      "input-to-photon latency median {:.0f} ms, max {:.0f} ms over {} presses{}\n",
      options.size, (window.size() - 1) / wall_s, wall_s, trial_s / wall_s, trial_s, median(measured),
      measured.empty() ? std::nan("") : *std::max_element(measured.begin(), measured.end()), measured.size(),
      missed > 0 ? fmt::format(" ({} presses moved no frame)", missed) : std::string());
  std::cout << fmt::format(
      "  where a shown frame's time goes: compose (render + read back + overlays) median {:.1f} ms, show (convert + "
      "imshow) {:.1f} ms; xdotool took {:.1f} ms (median) to send a key, not counted in the latency\n",
      median(compose), median(show), median(send));
}

void run(const Options& options) {
  std::cout << fmt::format("load average at start: {}\n", load_average());
  std::optional<OwnXvfb> xvfb;
  if (!display_answers()) {
    xvfb.emplace();
    std::cerr << fmt::format("eti bench live: no display answered; started Xvfb on {}\n", xvfb->display());
  }
  setenv("QT_QPA_PLATFORM", "xcb", 0);
  const fs::path dir = fs::temp_directory_path() / fmt::format("eti-bench-live-{}", getpid());
  fs::create_directories(dir);
  const fs::path log = dir / "live.h5", trace = dir / "shown.txt", out = dir / "record.txt";
  try {
    const pid_t record = spawn_child({"/proc/self/exe",
                                      "record",
                                      "--scene",
                                      options.scene,
                                      "--input",
                                      "interactive",
                                      "--size",
                                      options.size,
                                      "--gl",
                                      options.backend,
                                      "--threads",
                                      std::to_string(options.threads),
                                      "--max-minutes",
                                      "5",
                                      "--trace-shown",
                                      trace.string(),
                                      "--subject",
                                      "bench",
                                      "-o",
                                      log.string()},
                                     out.string());
    const std::vector<Press> presses = drive(options);
    int status = 0;
    waitpid(record, &status, 0);
    std::ifstream printed(out);
    const std::string record_text((std::istreambuf_iterator<char>(printed)), std::istreambuf_iterator<char>());
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
      throw eti::Error("eti bench live: eti record --input interactive failed:\n" + record_text);
    report(options, read_trace(trace), presses);
    const eti::cli::ChildOutput verified = eti::cli::run_self({"replay", "--verify", log.string()});
    std::cout << fmt::format("  the recorded log replays {}\n",
                             verified.exit_status == 0 && verified.out.find("identical") != std::string::npos
                                 ? "bit for bit (eti replay --verify)"
                                 : "DIFFERENTLY: " + verified.out + verified.err);
    std::cout << fmt::format("load average at end: {}\n", load_average());
  } catch (...) {
    fs::remove_all(dir);
    throw;
  }
  fs::remove_all(dir);
}

const eti::cli::Registration registration("bench live", [](CLI::App& root) {
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto options = std::make_shared<Options>();
  CLI::App* command = bench.add_subcommand(
      "live", "The interactive window under scripted keys: frames shown/s, x real time, input-to-photon latency");
  command->add_option("--scene", options->scene, "built-in scene name or scene .json file")->capture_default_str();
  command->add_option("--size", options->size, "the view's WxH")->capture_default_str();
  command->add_option("--gl", options->backend, "auto | osmesa | egl")->capture_default_str();
  command->add_option("--threads", options->threads, "simulation threads (the renderer is one more)")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  command->add_option("--presses", options->presses, "key presses to time")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  command->callback([options] { run(*options); });
});
}  // namespace
