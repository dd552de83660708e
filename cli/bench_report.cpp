#include "bench_report.hpp"

#include <fmt/format.h>

#include <regex>
#include <sstream>

#include "child_output.hpp"
#include "eti/common/error.hpp"

namespace eti::cli::report {
namespace {
using Captures = std::vector<std::string>;
constexpr const char* kNumber = R"(([0-9]+(?:\.[0-9]+)?))";

// A pattern with every "#" standing for a captured number.
std::string with_numbers(const std::string& pattern) {
  std::string out;
  for (const char c : pattern) out += c == '#' ? std::string(kNumber) : std::string(1, c);
  return out;
}

Captures row(const std::string& output, const std::string& pattern) {
  return line_captures(output, with_numbers(pattern));
}

BenchRun scene_run() {
  auto per_scene = [](const std::string& scene) {
    return [scene](const std::string& out) {
      const Captures one = row(out, "^" + scene + R"(\s+1\s+#)");
      const Captures two = row(out, "^" + scene + R"(\s+2\s+#)");
      return fmt::format("{} / {}", one[0], two[0]);
    };
  };
  return {"scene",
          {{"bench", "scene", "--frames", "60"}},
          {{"term-default scene with saliva, ms/frame at 1 / 2 threads", per_scene("term-default")},
           {"preterm-difficult scene with saliva, ms/frame at 1 / 2 threads", per_scene("preterm-difficult")}}};
}

// bench record's row: threads, trial s, outcome, record frames/s, x real time, CPU, flush ms/flush, flush ms/trial s,
// flush share, log MiB/min, verify frames/s, x real time.
Captures record_row(const std::string& out, int threads) {
  return row(out, fmt::format(R"(^\s*{}\s+#\s+\w+\s+#\s+#\s+#\s+#\s+#\s+#%\s+#\s+#\s+#)", threads));
}

BenchRun record_run() {
  auto speeds = [](const std::string& out) {
    const Captures one = record_row(out, 1), two = record_row(out, 2);
    return fmt::format("record {} / {}, verify {} / {}", one[2], two[2], one[9], two[9]);
  };
  auto size = [](const std::string& out) { return fmt::format("{} MiB per minute of trial", record_row(out, 1)[7]); };
  return {"record",
          {{"bench", "record", "--scene", "term-default", "--duration", "20", "--threads", "1", "2"}},
          {{"whole expert trial on term-default, x real time at 1 / 2 threads", speeds},
           {"trial log size (the whole trial state every second; shuffle + deflate)", size}}};
}

BenchRun seek_run() {
  auto seek = [](const std::string& out) {
    const Captures frames = row(out, R"(: #\s+frames;)");
    const Captures times = row(out, R"(median #\s+ms, max #\s+ms over #\s+seeks)");
    return fmt::format("median {} ms, max {} ms over {} seeks of a {}-frame trial", times[0], times[1], times[2],
                       frames[0]);
  };
  return {"seek",
          {{"record", "--scene", "term-default", "--input", "synthetic:novice", "--seed", "1", "--threads", "1", "-o",
            "{dir}trial.h5"},
           {"bench", "seek", "{dir}trial.h5", "--seeks", "20"}},
          {{"reaching any frame of a recorded novice trial (1 thread, from the nearest snapshot)", seek}}};
}

// bench threads' row: name, machine, free cores, 1-thread ms, 2-thread ms, 2t / 1t, speed-up.
Captures threads_row(const std::string& out, const std::string& name, const std::string& machine) {
  return row(out, "^" + name + R"(\s+)" + machine + R"(\s+#\s+#\s+#\s+#\s+#)");
}

BenchRun threads_run() {
  const std::vector<std::string> names{R"(cloth 64x64)", R"(dam break [0-9]+)", R"(term-default recording, [0-9.]+ s)"};
  auto column = [names](const std::string& machine, std::size_t index, const std::string& suffix) {
    return [=](const std::string& out) {
      std::vector<std::string> values;
      for (const std::string& name : names) values.push_back(threads_row(out, name, machine)[index] + suffix);
      return fmt::format("{}", fmt::join(values, " / "));
    };
  };
  return {"threads",
          {{"bench", "threads"}},
          {{"2 threads against 1, idle: cloth / dam break / term-default recording (speed-up)", column("idle", 4, "x")},
           {"2 threads / 1 thread beside one busy process per core: cloth / dam break / recording (target <= 1.1)",
            column("loaded", 3, "")}}};
}

BenchRun render_run() {
  auto fps = [](const std::string& out) {
    const Captures c = row(out, R"(^osmesa\s+split\s+#\s+#)");
    return fmt::format("{} frames/s, {} with H.264 encoding", c[0], c[1]);
  };
  return {"render",
          {{"bench", "render", "--views", "split", "--gl", "osmesa"}},
          {{"rendering the split view at 640x480 with overlays (OSMesa)", fps}}};
}

BenchRun live_run() {
  auto live = [](const std::string& out) {
    const Captures c =
        row(out, R"(shown #\s+fps over #\s+s driven; simulation #x real time.*median #\s+ms, max #\s+ms)");
    return fmt::format("{} frames/s shown at {}x real time; key to photon median {} ms, max {} ms", c[0], c[2], c[3],
                       c[4]);
  };
  return {"live",
          {{"bench", "live"}},
          {{"the live window, 640x480 split view with overlays on term-default, scripted keys (llvmpipe)", live}}};
}

BenchRun haptics_run() {
  auto loop = [](const std::string& out) {
    const Captures c = row(out, R"(^haptic loop: #\s+ticks \(#\s+Hz\), period p50 #\s+ms, p99 #\s+ms)");
    return fmt::format("{} Hz, period p99 {} ms", c[1], c[3]);
  };
  return {"haptics", {{"bench", "haptics"}}, {{"live haptic loop beside the full term-default scene", loop}}};
}

BenchRun features_run() {
  auto per_trial = [](const std::string& out) {
    return fmt::format("{} ms per trial", row(out, R"(read \+ features, 1 thread\s+#\s+ms/trial)")[0]);
  };
  return {"features", {{"bench", "features"}}, {{"reading a 60-s trial log and extracting its features", per_trial}}};
}

BenchRun scoring_run() {
  auto fit = [](const std::string& out) {
    const Captures c = row(out, R"(^\s*100000\s+#\s+#\s+#\s+#\s+#\s+#\s+#\s+\w+\s+#\s+#\s+#)");
    return fmt::format("fit {} s / {} s at 1 / 2 threads; scoring {} trials/s", c[4], c[5], c[9]);
  };
  return {"scoring",
          {{"bench", "scoring", "--trials", "100000", "--repeats", "1"}},
          {{"fitting the scoring model to 100,000 trials; applying it", fit}}};
}

BenchRun cohort_run() {
  auto cohort = [](const std::string& out) {
    const Captures one = row(out, R"(^\s*1\s+#\s+#\s+#)"), two = row(out, R"(^\s*2\s+#\s+#\s+#)");
    const Captures guarded = row(out, R"(^guarded reads: #\s+logs in #\s+s \(#\s+ms a log\))");
    return fmt::format("{} / {} s at 1 / 2 workers; guarded read {} ms a log", one[0], two[0], guarded[2]);
  };
  return {"cohort",
          {{"bench", "cohort", "--trainees", "200", "--trials-per-trainee", "5", "--repeats", "1"}},
          {{"a 1,000-trial cohort (features, scores, summaries, agreement, HTML report)", cohort}}};
}

std::string last_line(const std::string& text) {
  std::string line, last;
  std::istringstream lines(text);
  while (std::getline(lines, line))
    if (!line.empty()) last = line;
  return last;
}

std::vector<std::string> with_scratch(std::vector<std::string> args, const std::filesystem::path& scratch) {
  for (std::string& arg : args)
    if (const auto at = arg.find("{dir}"); at != std::string::npos) arg.replace(at, 5, (scratch / "").string());
  return args;
}
}  // namespace

std::vector<std::string> line_captures(const std::string& output, const std::string& pattern) {
  const std::regex expression(pattern);
  std::istringstream lines(output);
  std::string line;
  std::smatch match;
  while (std::getline(lines, line)) {
    if (!std::regex_search(line, match, expression)) continue;
    std::vector<std::string> captures;
    for (std::size_t i = 1; i < match.size(); ++i) captures.push_back(match[i].str());
    return captures;
  }
  throw Error(fmt::format("no line of the output matches /{}/", pattern));
}

const std::vector<BenchRun>& bench_runs() {
  static const std::vector<BenchRun> runs{scene_run(), record_run(),  seek_run(),     threads_run(), render_run(),
                                          live_run(),  haptics_run(), features_run(), scoring_run(), cohort_run()};
  return runs;
}

std::string command_text(const BenchRun& run) {
  std::vector<std::string> lines;
  for (const auto& command : run.commands) {
    std::string line = "eti";
    for (const std::string& arg : command) {
      std::string shown = arg;
      if (const auto at = shown.find("{dir}"); at != std::string::npos) shown.erase(at, 5);
      line += " " + shown;
    }
    lines.push_back(line);
  }
  return fmt::format("{}", fmt::join(lines, " && "));
}

std::vector<FigureRow> measure(const BenchRun& run, const std::filesystem::path& scratch) {
  ChildOutput output;
  for (const auto& command : run.commands) {
    output = run_self(with_scratch(command, scratch));
    if (output.exit_status != 0) break;
  }
  std::vector<FigureRow> rows;
  for (const FigureReader& figure : run.figures) {
    FigureRow result{figure.figure, {}, command_text(run), {}};
    if (output.exit_status != 0) {
      result.value = fmt::format("not measured: exit {}, {}", output.exit_status, last_line(output.err));
      result.ok = false;
    } else {
      try {
        result.value = figure.read(output.out);
      } catch (const Error& e) {
        result.value = fmt::format("not measured: {}", e.what());
        result.ok = false;
      }
    }
    rows.push_back(std::move(result));
  }
  return rows;
}

std::string markdown_table(const std::vector<FigureRow>& rows) {
  std::string text = "| figure | value | command | measured |\n|---|---|---|---|\n";
  for (const FigureRow& r : rows)
    text += fmt::format("| {} | {} | `{}` | {} |\n", r.figure, r.value, r.command, r.measured);
  return text;
}

std::vector<FigureRow> rows_in_section(const std::string& text) {
  const auto begin = text.find(kBeginMarker), end = text.find(kEndMarker);
  if (begin == std::string::npos || end == std::string::npos || end < begin) return {};
  std::istringstream lines(text.substr(begin, end - begin));
  const std::regex cells(R"(^\| (.+) \| (.+) \| `(.+)` \| (.+) \|$)");
  std::vector<FigureRow> rows;
  std::string line;
  std::smatch match;
  while (std::getline(lines, line))
    if (std::regex_match(line, match, cells)) rows.push_back({match[1], match[2], match[3], match[4]});
  return rows;
}

std::vector<FigureRow> merge_rows(const std::vector<FigureRow>& fresh, const std::vector<FigureRow>& old) {
  auto find = [](const std::vector<FigureRow>& rows, const std::string& figure) {
    return std::find_if(rows.begin(), rows.end(), [&](const FigureRow& row) { return row.figure == figure; });
  };
  std::vector<FigureRow> merged;
  for (const BenchRun& run : bench_runs())
    for (const FigureReader& figure : run.figures) {
      if (auto it = find(fresh, figure.figure); it != fresh.end())
        merged.push_back(*it);
      else if (auto was = find(old, figure.figure); was != old.end())
        merged.push_back(*was);
    }
  return merged;
}

std::string replace_report_section(const std::string& text, const std::string& table, const std::string& what) {
  const auto begin = text.find(kBeginMarker);
  const auto end = text.find(kEndMarker);
  if (begin == std::string::npos || end == std::string::npos || end < begin)
    throw Error(fmt::format("{}: has no '{}' ... '{}' section for the figures table", what, kBeginMarker, kEndMarker));
  const auto body = begin + std::string(kBeginMarker).size();
  return text.substr(0, body) + "\n" + table + text.substr(end);
}
}  // namespace eti::cli::report
