#include "eti/replay/rating_session.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "eti/common/atomic_file.hpp"
#include "eti/common/csv.hpp"
#include "eti/common/error.hpp"
#include "eti/schema/trial_log_reader.hpp"

namespace eti::render {
namespace fs = std::filesystem;
namespace {
constexpr const char* kHeader = "rater_id,trial_id,score,scale,time_utc,comment";

std::string now_utc() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

std::vector<SessionTrial> list_trials(const fs::path& dir, bool calibration) {
  if (!fs::is_directory(dir)) throw Error(fmt::format("rate: {} is not a directory", dir.string()));
  std::vector<fs::path> logs;
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.is_regular_file() && entry.path().extension() == ".h5") logs.push_back(entry.path());
  std::sort(logs.begin(), logs.end());
  std::vector<SessionTrial> trials;
  for (const fs::path& log : logs) {
    const schema::TrialLogReader file(log);
    SessionTrial trial;
    trial.log = log;
    trial.trial_id = file.required_meta_text("trial_id");
    trial.subject_id = file.required_meta_text("subject_id");
    trial.session_id = file.required_meta_text("session_id");
    trial.calibration = calibration;
    trials.push_back(trial);
  }
  return trials;
}

std::string rated_key(bool calibration, const std::string& trial_id) {
  return std::string(calibration ? "c|" : "s|") + trial_id;
}
}  // namespace

std::string SessionTrial::display_name(bool blind) const {
  const std::string place = fmt::format("{} {} of {}", calibration ? "calibration trial" : "trial", position, total);
  if (blind) return place;
  return fmt::format("{}: {} (subject {}, session {})", place, trial_id, subject_id, session_id);
}

std::vector<GivenRating> read_ratings_csv(const fs::path& path) {
  if (!fs::exists(path)) return {};
  std::string text = read_text_file(path);
  if (text.find('\n') == std::string::npos) return {};  // empty, or a header cut short: no rating yet
  const CsvTable csv = parse_appended_csv(std::move(text), path.string());
  for (const char* name : {"rater_id", "trial_id", "score", "scale"})
    if (!csv.find_column(name)) throw Error(fmt::format("{}: not a ratings CSV (no '{}' column)", path.string(), name));
  auto get = [&](const std::vector<std::string>& row, const char* name) -> std::string {
    const auto column = csv.find_column(name);
    return column ? row[*column] : std::string();
  };
  std::vector<GivenRating> ratings;
  for (std::size_t r = 0; r < csv.rows.size(); ++r) {
    const std::vector<std::string>& row = csv.rows[r];
    GivenRating rating;
    rating.rater_id = get(row, "rater_id");
    rating.trial_id = get(row, "trial_id");
    try {
      rating.score = std::stoi(get(row, "score"));
      rating.scale = std::stoi(get(row, "scale"));
    } catch (const std::exception&) {
      throw Error(
          fmt::format("{}: row {}: score and scale must be integers", path.string(), CsvTable::record_number(r)));
    }
    rating.time_utc = get(row, "time_utc");
    rating.comment = get(row, "comment");
    ratings.push_back(rating);
  }
  return ratings;
}

std::vector<size_t> shuffled_order(size_t count, std::uint64_t seed) {
  std::vector<size_t> order(count);
  for (size_t i = 0; i < count; ++i) order[i] = i;
  std::mt19937_64 engine(seed);
  for (size_t i = count; i > 1; --i) std::swap(order[i - 1], order[engine() % i]);
  return order;
}

void append_csv_row_durably(const fs::path& path, const std::string& header, const std::string& row) {
  const bool existed = fs::exists(path);
  if (existed) {
    // A torn last line (a crash mid-write) was never a given rating: cut it before appending.
    std::ifstream in(path, std::ios::binary);
    const std::string text((std::istreambuf_iterator<char>(in)), {});
    if (!text.empty() && text.back() != '\n')
      fs::resize_file(path, text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1);
  }
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(fmt::format("cannot open {} for appending", path.string()));
  std::string text;
  if (fs::file_size(path) == 0) text = header + "\n";
  text += row + "\n";
  size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = ::write(fd, text.data() + written, text.size() - written);
    if (n <= 0) {
      ::close(fd);
      throw Error(fmt::format("cannot write {}", path.string()));
    }
    written += static_cast<size_t>(n);
  }
  const bool synced = ::fsync(fd) == 0;
  ::close(fd);
  if (!synced) throw Error(fmt::format("cannot fsync {}", path.string()));
  if (!existed) {
    const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
    const int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dir_fd >= 0) {
      ::fsync(dir_fd);
      ::close(dir_fd);
    }
  }
}

RatingSession::RatingSession(RatingSessionOptions options) : options_(std::move(options)) {
  if (options_.rater_id.empty()) throw Error("rate: --rater is required");
  if (options_.scale < 2 || options_.scale > 10)
    throw Error(fmt::format("rate: --scale {} is outside 2..10", options_.scale));
  std::vector<SessionTrial> study = list_trials(options_.cohort_dir, false);
  if (study.empty()) throw Error(fmt::format("rate: no trial logs (*.h5) in {}", options_.cohort_dir.string()));
  std::vector<SessionTrial> calibration;
  if (options_.calibration_dir) calibration = list_trials(*options_.calibration_dir, true);
  std::set<std::string> ids;
  for (const SessionTrial& trial : study)
    if (!ids.insert(trial.trial_id).second)
      throw Error(fmt::format("rate: trial id '{}' appears twice in {}", trial.trial_id, options_.cohort_dir.string()));
  if (options_.shuffle) {
    const std::vector<size_t> order = shuffled_order(study.size(), options_.seed);
    std::vector<SessionTrial> shuffled;
    for (size_t i : order) shuffled.push_back(study[i]);
    study = std::move(shuffled);
  }
  trials_ = calibration;
  trials_.insert(trials_.end(), study.begin(), study.end());
  for (size_t i = 0; i < trials_.size(); ++i) {
    trials_[i].position = static_cast<int>(i) + 1;
    trials_[i].total = static_cast<int>(trials_.size());
  }
  for (const auto& [file, calibration_file] :
       {std::pair{options_.ratings_csv, false}, std::pair{calibration_csv(), true}})
    for (const GivenRating& rating : read_ratings_csv(file))
      if (rating.rater_id == options_.rater_id) rated_.push_back(rated_key(calibration_file, rating.trial_id));
}

fs::path RatingSession::calibration_csv() const {
  const fs::path& ratings = options_.ratings_csv;
  return ratings.parent_path() / (ratings.stem().string() + ".calibration.csv");
}

bool RatingSession::is_rated(const SessionTrial& trial) const {
  return std::find(rated_.begin(), rated_.end(), rated_key(trial.calibration, trial.trial_id)) != rated_.end();
}

std::optional<SessionTrial> RatingSession::current() const {
  for (const SessionTrial& trial : trials_)
    if (!is_rated(trial)) return trial;
  return std::nullopt;
}

size_t RatingSession::rated_count() const {
  return static_cast<size_t>(
      std::count_if(trials_.begin(), trials_.end(), [&](const SessionTrial& t) { return is_rated(t); }));
}

void append_rating(const fs::path& ratings_csv, GivenRating rating) {
  if (rating.score < 1 || rating.score > rating.scale)
    throw Error(fmt::format("rating: score {} is outside 1..{}", rating.score, rating.scale));
  if (rating.rater_id.empty() || rating.trial_id.empty()) throw Error("rating: the rater id and trial id are required");
  if (rating.time_utc.empty()) rating.time_utc = now_utc();
  const std::string row = fmt::format("{},{},{},{},{},{}", csv_field(rating.rater_id), csv_field(rating.trial_id),
                                      rating.score, rating.scale, rating.time_utc, csv_field(rating.comment));
  append_csv_row_durably(ratings_csv, kHeader, row);
}

void RatingSession::rate(int score, const std::string& comment) {
  const std::optional<SessionTrial> trial = current();
  if (!trial) throw Error("rate: every trial is rated");
  if (score < 1 || score > options_.scale)
    throw Error(fmt::format("rate: score {} is outside 1..{}", score, options_.scale));
  append_rating(trial->calibration ? calibration_csv() : options_.ratings_csv,
                {options_.rater_id, trial->trial_id, score, options_.scale, "", comment});
  rated_.push_back(rated_key(trial->calibration, trial->trial_id));
}
}  // namespace eti::render
