#pragma once
// A rating session (seed 5.8.2): the rater views each trial's 3D playback and gives one score on the configured
// scale. Blind mode hides subject and session identity (trials are shown as "trial K of N"); shuffle orders them
// reproducibly from a seed; a calibration set can come first. Each rating is appended to the ratings CSV
// (data-schema/ratings-v1.md) and fsync'ed the moment it is given, so a crash never loses a given rating; a resumed
// session skips what this rater has already rated. Calibration ratings go to a separate file beside it
// (<ratings stem>.calibration.csv, same columns) so that `eti fit` sees only study trials.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace eti::render {

struct RatingSessionOptions {
  std::filesystem::path cohort_dir;
  std::string rater_id;
  bool blind = false;
  bool shuffle = false;
  std::uint64_t seed = 1;
  std::optional<std::filesystem::path> calibration_dir;
  std::filesystem::path ratings_csv = "ratings.csv";
  int scale = 5;  // scores 1..scale
};

struct SessionTrial {
  std::filesystem::path log;
  std::string trial_id, subject_id, session_id;
  bool calibration = false;
  int position = 0;  // 1-based place in the session (calibration first)
  int total = 0;
  /// What the viewer shows as the trial's name: ids when not blind, only the position when blind.
  std::string display_name(bool blind) const;
};

struct GivenRating {
  std::string rater_id, trial_id;
  int score = 0;
  int scale = 0;
  std::string time_utc, comment;
};

/// Reads a ratings CSV (columns by name); a missing file is empty. A last row without its newline (a crash in the
/// middle of a write) is ignored. Throws eti::Error for a file that is not a ratings CSV.
std::vector<GivenRating> read_ratings_csv(const std::filesystem::path& path);

/// The reproducible shuffle: Fisher-Yates driven by std::mt19937_64(seed) (fully specified by the standard, so the
/// order is the same on every platform).
std::vector<size_t> shuffled_order(size_t count, std::uint64_t seed);

class RatingSession {
 public:
  /// Lists the trial logs (*.h5, by file name) and reads the ratings given so far. Throws eti::Error for a missing
  /// or empty cohort, a trial id that appears twice, a bad scale or an empty rater id.
  explicit RatingSession(RatingSessionOptions options);

  const RatingSessionOptions& options() const { return options_; }
  /// Every trial of the session in order (calibration first), rated or not.
  const std::vector<SessionTrial>& trials() const { return trials_; }
  /// The next trial this rater has not rated; empty when the session is complete.
  std::optional<SessionTrial> current() const;
  size_t rated_count() const;
  bool is_rated(const SessionTrial& trial) const;

  /// Appends the rating of the current trial (durably: written, fsync'ed) and moves on. Throws eti::Error for a
  /// score outside 1..scale or when nothing is left to rate.
  void rate(int score, const std::string& comment = "");

  std::filesystem::path calibration_csv() const;

 private:
  RatingSessionOptions options_;
  std::vector<SessionTrial> trials_;
  std::vector<std::string> rated_;  // "calibration|study" + trial id pairs rated by this rater
};

/// Appends one CSV row to `path` durably: creates the file with `header` if missing, drops a torn last line,
/// writes the row with one write(), fsyncs the file (and the directory when the file was created).
void append_csv_row_durably(const std::filesystem::path& path, const std::string& header, const std::string& row);
/// Appends one rating row (columns of data-schema/ratings-v1.md; time_utc now when empty) durably, as
/// RatingSession::rate does. Throws eti::Error for a score outside 1..scale or an empty rater or trial id.
void append_rating(const std::filesystem::path& ratings_csv, GivenRating rating);
}  // namespace eti::render
