// Features from real trial-log files: the synthetic trial, missing streams, bad files, CSV/JSON, batches, plots.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>

#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/features/batch.hpp"
#include "eti/features/features_csv.hpp"
#include "eti/features/plot.hpp"
#include "eti/features/synthetic_trial.hpp"
#include "eti/schema/trial_log.hpp"
#include "trial_log_fixture.hpp"

namespace eti::features {
namespace {
namespace fs = std::filesystem;
constexpr double kDegPerRad = 180.0 / std::numbers::pi;

fs::path write_valid_log(const fs::path& path, const TrialLogContent& content) {
  write_trial_log(path, content);
  const auto report = schema::validate_trial_log(path);
  for (const auto& issue : report.issues)
    if (issue.severity == schema::ValidationIssue::Severity::error) ADD_FAILURE() << issue.message;
  EXPECT_TRUE(report.ok()) << path;
  return path;
}

double first_event(const TrialLogContent& content, int kind) {
  for (const TimedEvent& e : content.events)
    if (e.kind == kind) return e.time_s;
  return NAN;
}

TEST(LogFeatures, SyntheticTrialGivesItsConstructedFeatures) {
  eti::test::TempDir dir;
  const TrialLogContent content = make_synthetic_trial({});
  const FeatureRow row = extract_features(write_valid_log(dir / "trial.h5", content));
  ASSERT_TRUE(row.log_error.empty()) << row.log_error;
  EXPECT_EQ(row.na_reasons_text(), "");
  EXPECT_EQ(row.trial_id, "T001");
  EXPECT_EQ(row.outcome, "trachea");
  EXPECT_EQ(row.features_version, "1.0");
  EXPECT_EQ(row[Feature::attempts], 2.0);
  EXPECT_EQ(row[Feature::ett_attempts], 1.0);
  EXPECT_EQ(row[Feature::blade_slips], 1.0);
  // Trial time: first in-mouth frame to the ett_placed event.
  const auto& in_mouth = content.probes_u8.at("blade_in_mouth");
  const std::size_t first_in =
      static_cast<std::size_t>(std::find(in_mouth.begin(), in_mouth.end(), 1) - in_mouth.begin());
  EXPECT_NEAR(*row[Feature::trial_time_s], first_event(content, 13) - first_in * content.dt_s, 1e-12);
  EXPECT_NEAR(*row[Feature::head_angle_deg], 0.35 * kDegPerRad, 1e-12);
  EXPECT_NEAR(*row[Feature::depth_max_cm], 7.0, 0.01);
  EXPECT_GT(*row[Feature::gum_force_max_N], 3.9);
  EXPECT_GT(*row[Feature::gum_force_max_N], *row[Feature::gum_force_mean_N]);
  EXPECT_GT(*row[Feature::pitch_peaks], 10.0);  // 0.4 Hz rocking of 6 deg over ~50 s
  EXPECT_GT(*row[Feature::pitch_rocking_deg], 0.5);
  EXPECT_LE(*row[Feature::glottic_open_max_pct], 100.0);
  EXPECT_NEAR(*row[Feature::ett_velocity_max_cm_per_s], 6.3, 0.5);
}

TEST(LogFeatures, PitchSineWithFourPeaksThroughALog) {
  eti::test::TempDir dir;
  TrialLogContent content = make_synthetic_trial({});
  auto& pitch = content.probes_f64.at("blade_pitch_rad");
  const auto& in_mouth = content.probes_u8.at("blade_in_mouth");
  const std::size_t first = static_cast<std::size_t>(std::find(in_mouth.begin(), in_mouth.end(), 1) - in_mouth.begin());
  const std::size_t last =
      static_cast<std::size_t>(in_mouth.rend() - std::find(in_mouth.rbegin(), in_mouth.rend(), 1)) - 1;
  for (std::size_t i = 0; i < pitch.size(); ++i)
    pitch[i] =
        10.0 / kDegPerRad * std::sin(2 * std::numbers::pi * 4.0 * (double(i) - first) / double(last - first + 1));
  const FeatureRow row = extract_features(write_valid_log(dir / "sine.h5", content));
  EXPECT_EQ(row[Feature::pitch_peaks], 4.0);
}

TEST(LogFeatures, MissingStreamGivesNaWithTheReason) {
  eti::test::TempDir dir;
  TrialLogContent content = make_synthetic_trial({});
  content.probes_f64.erase("gum_force_N");
  content.probes_vec3.erase("ett_tip_velocity_m_per_s");
  content.head_angle_rad.reset();
  const FeatureRow row = extract_features(write_valid_log(dir / "missing.h5", content));
  ASSERT_TRUE(row.log_error.empty());
  EXPECT_FALSE(row[Feature::gum_force_max_N]);
  EXPECT_FALSE(row[Feature::gum_force_mean_N]);
  EXPECT_EQ(row.reason(Feature::gum_force_max_N), "no probes/gum_force_N in the log");
  EXPECT_EQ(row.reason(Feature::head_angle_deg), "no frames/controls/head_angle_rad in the log");
  EXPECT_EQ(row.na_reasons_text(),
            "gum_force_max_N: no probes/gum_force_N in the log; gum_force_mean_N: no probes/gum_force_N in the log; "
            "ett_velocity_max_cm_per_s: no probes/ett_tip_velocity_m_per_s in the log; "
            "ett_velocity_mean_cm_per_s: no probes/ett_tip_velocity_m_per_s in the log; "
            "head_angle_deg: no frames/controls/head_angle_rad in the log");
  EXPECT_EQ(row[Feature::attempts], 2.0);  // the rest is unaffected
}

TEST(LogFeatures, MissingProbeFallsBackToEvents) {
  eti::test::TempDir dir;
  TrialLogContent content = make_synthetic_trial({});
  content.probes_u8.clear();  // no blade_in_mouth, ett_in_mouth, blade_on_epiglottis: events 2/3, 4/5, 11/12
  const FeatureRow with_events = extract_features(write_valid_log(dir / "events.h5", content));
  const FeatureRow with_probes = extract_features(write_valid_log(dir / "probes.h5", make_synthetic_trial({})));
  EXPECT_EQ(with_events[Feature::attempts], 2.0);
  EXPECT_EQ(with_events[Feature::ett_attempts], 1.0);
  EXPECT_EQ(with_events[Feature::blade_slips], 1.0);
  EXPECT_NEAR(*with_events[Feature::trial_time_s], *with_probes[Feature::trial_time_s], 1e-12);
  EXPECT_NEAR(*with_events[Feature::depth_max_cm], *with_probes[Feature::depth_max_cm], 1e-12);
}

TEST(LogFeatures, ProbeWithTheWrongLengthIsNaWithTheReason) {
  eti::test::TempDir dir;
  const fs::path path = write_valid_log(dir / "short.h5", make_synthetic_trial({}));
  {
    h5::Handle file = h5::open_file_write(path);
    ASSERT_GE(H5Ldelete(file.get(), "probes/insertion_depth_m", H5P_DEFAULT), 0);
    h5::write_dataset(file.get(), "probes/insertion_depth_m", std::vector<double>(10, 0.01), {10}, "m");
  }
  const FeatureRow row = extract_features(path);
  EXPECT_FALSE(row[Feature::depth_max_cm]);
  EXPECT_EQ(row.reason(Feature::depth_max_cm), "probes/insertion_depth_m has shape [10], expected 3600 frames");
}

TEST(LogFeatures, IncompleteLogUsesTheShortestRows) {
  // A killed recorder: no /outcome, and a flush cut short left some datasets a few rows longer than others.
  eti::test::TempDir dir;
  TrialLogContent content = make_synthetic_trial({});
  content.outcome_result.reset();
  const std::size_t n = content.frame_count;
  const fs::path path = dir / "killed.h5.partial";
  write_trial_log(path, content);
  auto replace = [&](const char* name, std::size_t rows) {
    h5::Handle file = h5::open_file_write(path);
    std::vector<double> values = content.probes_f64.at(name);
    values.resize(rows, values.back());
    ASSERT_GE(H5Ldelete(file.get(), (std::string("probes/") + name).c_str(), H5P_DEFAULT), 0);
    h5::write_dataset(file.get(), std::string("probes/") + name, values, {rows},
                      name == std::string("gum_force_N") ? "N" : "rad");
  };
  replace("gum_force_N", n + 4);
  replace("blade_pitch_rad", n - 3);
  const TrialStreams trial = read_trial_streams(path);
  EXPECT_EQ(trial.frame_count(), n - 3);
  EXPECT_EQ(trial.outcome, "trachea");  // from the outcome event (value 1)
  const FeatureRow row = analyze_trial(trial).row;
  EXPECT_EQ(row.na_reasons_text(), "");
  EXPECT_EQ(row[Feature::attempts], 2.0);
  // The same mismatch in a finished log is an error of those streams.
  TrialLogContent finished = make_synthetic_trial({});
  finished.probes_f64.at("gum_force_N").resize(n + 4, 0.0);
  finished.frame_count = n;
  EXPECT_THROW(write_trial_log(dir / "bad.h5", finished), Error);  // the writer refuses, so build it by hand:
  write_trial_log(dir / "finished.h5", make_synthetic_trial({}));
  {
    h5::Handle file = h5::open_file_write(dir / "finished.h5");
    ASSERT_GE(H5Ldelete(file.get(), "probes/gum_force_N", H5P_DEFAULT), 0);
    h5::write_dataset(file.get(), "probes/gum_force_N", std::vector<double>(n + 4, 1.0), {n + 4}, "N");
  }
  const FeatureRow strict = extract_features(dir / "finished.h5");
  EXPECT_EQ(strict.reason(Feature::gum_force_max_N), "probes/gum_force_N has shape [3604], expected 3600 frames");
  // A directory batch skips recordings still in progress (*.h5.partial); named explicitly they are read.
  EXPECT_EQ(collect_trial_logs({dir.path()}).size(), 1u);
  EXPECT_EQ(collect_trial_logs({path}).size(), 1u);
}

TEST(LogFeatures, BadFilesGiveARowWithTheReason) {
  eti::test::TempDir dir;
  write_text_atomically(dir / "text.h5", "this is not HDF5\n");
  const fs::path good = write_valid_log(dir / "good.h5", make_synthetic_trial({}));
  {  // truncated copy
    std::ifstream in(good, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    write_text_atomically(dir / "truncated.h5", bytes.substr(0, bytes.size() / 3));
  }
  fs::copy_file(good, dir / "future.h5");
  {
    h5::Handle file = h5::open_file_write(dir / "future.h5");
    ASSERT_GE(H5Adelete(file.get(), "schema_version"), 0);
    h5::write_attribute(file.get(), "schema_version", "2.0");
  }
  struct Case {
    std::string name, expected;
  };
  for (const Case& c :
       {Case{"text.h5", "not an HDF5 file"}, Case{"truncated.h5", "unreadable HDF5 (the file is"},
        Case{"future.h5", "trial-log schema 2.0 is newer than this tool reads"}, Case{"absent.h5", "no such file"}}) {
    const FeatureRow row = extract_features(dir / c.name);
    EXPECT_NE(row.log_error.find(c.expected), std::string::npos) << c.name << ": " << row.log_error;
    EXPECT_NE(row.log_error.find(c.name), std::string::npos) << "the reason names the file";
    EXPECT_EQ(row.trial_id, fs::path(c.name).stem().string());
    for (const auto& value : row.values) EXPECT_FALSE(value);
    EXPECT_EQ(row.na_reasons_text(), row.log_error);
  }
}

TEST(FeaturesCsv, HeaderIsTheContractAndRowsRoundTrip) {
  eti::test::TempDir dir;
  TrialLogContent content = make_synthetic_trial({});
  content.trial_id = "T,\"quoted\"";
  content.probes_f64.erase("blade_yaw_rad");
  std::vector<FeatureRow> rows = {extract_features(write_valid_log(dir / "a.h5", content)),
                                  extract_features(write_valid_log(dir / "b.h5", make_synthetic_trial({.seed = 9}))),
                                  extract_features(dir / "missing.h5")};
  const std::string csv = features_csv(rows);
  const std::string header = csv.substr(0, csv.find('\n'));
  EXPECT_EQ(header,
            "trial_id,subject_id,session_id,condition,outcome,features_version,gum_force_max_N,gum_force_mean_N,"
            "depth_max_cm,depth_mean_cm,pitch_peaks,yaw_peaks,pitch_rocking_deg,yaw_rocking_deg,attempts,"
            "trial_time_s,glottic_open_max_pct,glottic_open_mean_pct,ett_velocity_max_cm_per_s,"
            "ett_velocity_mean_cm_per_s,head_angle_deg,ett_attempts,blade_slips,na_reasons");
  EXPECT_NE(csv.find("\"T,\"\"quoted\"\"\""), std::string::npos);
  EXPECT_NE(csv.find(",NA,NA,"), std::string::npos);
  EXPECT_EQ(csv.find("nan"), std::string::npos);
  std::vector<FeatureRow> parsed = parse_features_csv(csv);
  ASSERT_EQ(parsed.size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    parsed[i].source = rows[i].source;
    EXPECT_EQ(parsed[i], rows[i]) << "row " << i;
  }
  EXPECT_EQ(parsed[0].reason(Feature::yaw_peaks), "no probes/blade_yaw_rad in the log");
  EXPECT_EQ(*parsed[1][Feature::pitch_rocking_deg], *rows[1][Feature::pitch_rocking_deg]);  // bit-exact numbers
}

TEST(FeaturesCsv, ReaderRejectsDuplicatedAndMissingColumns) {
  const std::string good = features_csv({});
  EXPECT_TRUE(parse_features_csv(good).empty());
  EXPECT_THROW(parse_features_csv("trial_id,trial_id\n"), Error);
  EXPECT_THROW(parse_features_csv("trial_id,subject_id\nT,S\n"), Error);
  std::string bad_number = good + "T,S,A,c,none,1.0";
  for (std::size_t i = 0; i < kFeatureCount; ++i) bad_number += i == 3 ? ",abc" : ",1";
  EXPECT_THROW(parse_features_csv(bad_number + ",\n"), Error);
}

TEST(FeaturesJson, NullForNaAndTheVersion) {
  eti::test::TempDir dir;
  TrialLogContent content = make_synthetic_trial({});
  content.probes_f64.erase("gum_force_N");
  const nlohmann::json json =
      nlohmann::json::parse(features_json({extract_features(write_valid_log(dir / "a.h5", content))}));
  EXPECT_EQ(json["features_version"], "1.0");
  EXPECT_EQ(json["columns"].size(), kFeatureCount);
  const auto& trial = json["trials"][0];
  EXPECT_TRUE(trial["features"]["gum_force_max_N"].is_null());
  EXPECT_EQ(trial["features"]["attempts"], 2.0);
  EXPECT_EQ(trial["na_reasons"]["gum_force_max_N"], "no probes/gum_force_N in the log");
}

TEST(Batch, BadLogDoesNotStopTheOthersAndOrderIsKept) {
  eti::test::TempDir dir;
  fs::create_directories(dir / "logs/sub");
  for (int i = 0; i < 5; ++i) {
    TrialLogContent content = make_synthetic_trial({.duration_s = 20.0, .seed = static_cast<std::uint64_t>(i + 1)});
    content.trial_id = "T" + std::to_string(i);
    write_valid_log(dir / ("logs/sub/t" + std::to_string(i) + ".h5"), content);
  }
  write_text_atomically(dir / "logs/broken.h5", "garbage");
  write_text_atomically(dir / "logs/notes.txt", "ignored: not *.h5");
  const auto logs = collect_trial_logs({dir / "logs"});
  ASSERT_EQ(logs.size(), 6u);
  EXPECT_EQ(logs[0].filename(), "broken.h5");
  std::size_t calls = 0, last_finished = 0;
  const auto rows = extract_batch(logs, {}, {.threads = 2, .progress = [&](std::size_t finished, std::size_t total) {
                                               ++calls;
                                               last_finished = finished;
                                               EXPECT_EQ(total, 6u);
                                             }});
  EXPECT_EQ(calls, 6u);
  EXPECT_EQ(last_finished, 6u);
  EXPECT_NE(rows[0].log_error.find("not an HDF5 file"), std::string::npos);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(rows[i + 1].trial_id, "T" + std::to_string(i));
    EXPECT_EQ(rows[i + 1][Feature::attempts], 2.0);
    EXPECT_EQ(rows[i + 1], extract_features(logs[i + 1]));  // threads give the serial result
  }
  fs::create_directories(dir / "empty");
  EXPECT_THROW(collect_trial_logs({dir / "empty"}), Error);
  EXPECT_EQ(collect_trial_logs({dir / "nothing.h5"}).size(), 1u);  // kept: its row will say "no such file"
}

TEST(Plots, WritesTwoPngFilesOfTheStatedSize) {
  eti::test::TempDir dir;
  const fs::path log = write_valid_log(dir / "trial.h5", make_synthetic_trial({}));
  const auto written = write_trial_plots(log, dir / "plots");
  ASSERT_EQ(written.size(), 2u);
  EXPECT_EQ(written[0], dir / "plots/trial_angles.png");
  EXPECT_EQ(written[1], dir / "plots/trial_depth_force.png");
  for (const fs::path& png : written) {
    std::ifstream in(png, std::ios::binary);
    std::string head(24, '\0');
    in.read(head.data(), 24);
    EXPECT_EQ(head.substr(1, 3), "PNG");
    auto be32 = [&](int at) {
      return (unsigned(static_cast<unsigned char>(head[at])) << 24) |
             (unsigned(static_cast<unsigned char>(head[at + 1])) << 16) |
             (unsigned(static_cast<unsigned char>(head[at + 2])) << 8) |
             unsigned(static_cast<unsigned char>(head[at + 3]));
    };
    EXPECT_EQ(be32(16), 1100u);
    EXPECT_EQ(be32(20), 700u);
    EXPECT_GT(fs::file_size(png), 20000u);  // curves, text and grid, not a blank image
  }
  EXPECT_THROW(write_trial_plots(dir / "absent.h5", dir / "plots"), Error);
}
// Frees the font caches that text rendering in the plot tests leaves behind, so LeakSanitizer reports only ours.
class PlotCachesEnvironment : public ::testing::Environment {
 public:
  void TearDown() override { release_plot_caches(); }
};
// GoogleTest takes ownership of the environment.
const auto* const kPlotCaches = ::testing::AddGlobalTestEnvironment(new PlotCachesEnvironment);
}  // namespace
}  // namespace eti::features
