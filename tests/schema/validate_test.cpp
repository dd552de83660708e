// The validator against a valid log and against each kind of bad file.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/schema/trial_log.hpp"
#include "eti/schema/trial_log_reader.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
using schema::validate_trial_log;
using schema::ValidationIssue;

std::string joined_errors(const schema::ValidationReport& report) {
  std::string text;
  for (const auto& issue : report.issues)
    if (issue.severity == ValidationIssue::Severity::error) text += issue.message + "\n";
  return text;
}

class ValidatorTest : public ::testing::Test {
 protected:
  std::filesystem::path write_log(const test::MinimalLogOptions& options = {}) {
    const auto path = dir_ / "trial.h5";
    test::write_minimal_trial_log(path, options);
    return path;
  }
  test::TempDir dir_;
};

void replace_dataset_with(const std::filesystem::path& path, const std::string& dataset,
                          const std::vector<double>& values, const std::vector<hsize_t>& shape,
                          const std::string& units) {
  h5::Handle file = h5::open_file_write(path);
  ASSERT_GE(H5Ldelete(file.get(), dataset.c_str(), H5P_DEFAULT), 0);
  h5::write_dataset(file.get(), dataset, values, shape, units);
}

TEST_F(ValidatorTest, MinimalLogIsValid) {
  const auto report = validate_trial_log(write_log());
  EXPECT_TRUE(report.ok()) << joined_errors(report);
  EXPECT_EQ(report.schema_version, "1.2");
  EXPECT_EQ(report.frame_count, 120);
  EXPECT_TRUE(report.issues.empty());
}

TEST_F(ValidatorTest, MissingOutcomeIsOnlyAWarning) {
  test::MinimalLogOptions options;
  options.with_outcome = false;
  const auto report = validate_trial_log(write_log(options));
  EXPECT_TRUE(report.ok());
  ASSERT_EQ(report.issues.size(), 1u);
  EXPECT_NE(report.issues[0].message.find("incomplete"), std::string::npos);
}

TEST_F(ValidatorTest, MissingRequiredDatasetIsNamed) {
  const auto path = write_log();
  {
    h5::Handle file = h5::open_file_write(path);
    ASSERT_GE(H5Ldelete(file.get(), "frames/state_hash", H5P_DEFAULT), 0);
  }
  const auto report = validate_trial_log(path);
  ASSERT_FALSE(report.ok());
  EXPECT_EQ(report.error_count(), 1u);
  EXPECT_EQ(joined_errors(report), "missing dataset 'frames/state_hash'\n");
}

TEST_F(ValidatorTest, WrongDtypeIsNamed) {
  const auto path = write_log();
  {
    h5::Handle file = h5::open_file_write(path);
    ASSERT_GE(H5Ldelete(file.get(), "frames/tick", H5P_DEFAULT), 0);
    std::vector<double> ticks(120);
    for (int i = 0; i < 120; ++i) ticks[i] = i;
    h5::write_dataset(file.get(), "frames/tick", ticks, {120}, "tick");
  }
  const auto report = validate_trial_log(path);
  EXPECT_EQ(joined_errors(report), "'frames/tick' has dtype f64, expected i64\n");
}

TEST_F(ValidatorTest, NonMonotonicTimeIsNamedWithRow) {
  const auto path = write_log();
  std::vector<double> time(120);
  for (int i = 0; i < 120; ++i) time[i] = i / 60.0;
  std::swap(time[50], time[51]);
  replace_dataset_with(path, "frames/time_s", time, {120}, "s");
  const auto report = validate_trial_log(path);
  const std::string errors = joined_errors(report);
  EXPECT_NE(errors.find("'frames/time_s' is not strictly increasing at row 51"), std::string::npos) << errors;
}

TEST_F(ValidatorTest, NaNPoseIsRejected) {
  const auto path = write_log();
  std::vector<double> position(120 * 3, 0.0);
  position[3 * 17 + 1] = std::nan("");
  replace_dataset_with(path, "frames/instruments/laryngoscope/kinematic_position_m", position, {120, 3}, "m");
  const std::string errors = joined_errors(validate_trial_log(path));
  EXPECT_NE(errors.find("kinematic_position_m' row 17 holds a non-finite value"), std::string::npos) << errors;
}

TEST_F(ValidatorTest, WrongUnitsAreNamed) {
  const auto path = write_log();
  replace_dataset_with(path, "probes/insertion_depth_m", std::vector<double>(120, 0.05), {120}, "cm");
  EXPECT_EQ(joined_errors(validate_trial_log(path)), "'probes/insertion_depth_m' has units 'cm', expected 'm'\n");
}

TEST_F(ValidatorTest, FrameCountMismatchIsNamed) {
  const auto path = write_log();
  replace_dataset_with(path, "probes/gum_force_N", std::vector<double>(119, 1.0), {119}, "N");
  EXPECT_EQ(joined_errors(validate_trial_log(path)),
            "'probes/gum_force_N' has 119 along 'frames', but 'frames/tick' has 120\n");
}

TEST_F(ValidatorTest, ValueOutsideRangeIsNamed) {
  const auto path = write_log();
  std::vector<double> fraction(120, 0.5);
  fraction[3] = 1.5;
  replace_dataset_with(path, "probes/glottic_opening_frac", fraction, {120}, "1");
  EXPECT_EQ(joined_errors(validate_trial_log(path)), "'probes/glottic_opening_frac' row 3 holds 1.5, outside [0, 1]\n");
}

TEST_F(ValidatorTest, UnknownEventKindIsNamed) {
  const auto path = write_log();
  {
    h5::Handle file = h5::open_file_write(path);
    ASSERT_GE(H5Ldelete(file.get(), "events/kind", H5P_DEFAULT), 0);
    h5::write_dataset(file.get(), "events/kind", std::vector<std::int32_t>{0, 2, 99, 1}, {4}, "1");
  }
  EXPECT_EQ(joined_errors(validate_trial_log(path)), "'events/kind' row 2 holds 99, not a known event_kind\n");
}

TEST_F(ValidatorTest, NewerMajorVersionIsRejectedClearly) {
  const auto path = write_log();
  {
    h5::Handle file = h5::open_file_write(path);
    h5::write_attribute(file.get(), "schema_version", "2.0");
  }
  const auto report = validate_trial_log(path);
  EXPECT_EQ(joined_errors(report), "schema_version 2.0 is newer than this tool reads (1.x); upgrade eti\n");
  EXPECT_THROW(
      {
        try {
          schema::TrialLogReader log(path);
        } catch (const Error& e) {
          EXPECT_NE(std::string(e.what()).find("newer than this tool reads (1.x)"), std::string::npos);
          throw;
        }
      },
      Error);
}

TEST_F(ValidatorTest, NewerMinorVersionIsAcceptedWithWarning) {
  const auto path = write_log();
  {
    h5::Handle file = h5::open_file_write(path);
    h5::write_attribute(file.get(), "schema_version", "1.7");
  }
  const auto report = validate_trial_log(path);
  EXPECT_TRUE(report.ok());
  ASSERT_EQ(report.issues.size(), 1u);
  EXPECT_EQ(report.issues[0].severity, ValidationIssue::Severity::warning);
  EXPECT_NO_THROW(schema::TrialLogReader log(path));
}

TEST_F(ValidatorTest, MalformedVersionIsRejected) {
  const auto path = write_log();
  {
    h5::Handle file = h5::open_file_write(path);
    h5::write_attribute(file.get(), "schema_version", "one");
  }
  EXPECT_EQ(joined_errors(validate_trial_log(path)), "malformed schema_version 'one' (expected MAJOR.MINOR)\n");
}

TEST_F(ValidatorTest, TruncatedFileGivesOneError) {
  const auto path = write_log();
  const auto full_size = std::filesystem::file_size(path);
  for (double keep : {0.9, 0.5, 0.1}) {
    const auto truncated = dir_ / ("truncated-" + std::to_string(keep) + ".h5");
    std::filesystem::copy_file(path, truncated);
    std::filesystem::resize_file(truncated, static_cast<std::uintmax_t>(full_size * keep));
    const auto report = validate_trial_log(truncated);
    ASSERT_FALSE(report.ok()) << "kept " << keep;
    for (const auto& issue : report.issues) EXPECT_EQ(issue.message.find('\n'), std::string::npos);
  }
}

TEST_F(ValidatorTest, NonHdf5FileIsNamed) {
  const auto path = dir_ / "notes.h5";
  std::ofstream(path) << "trial_id,score\nT1,3\n";
  EXPECT_EQ(joined_errors(validate_trial_log(path)), path.string() + ": not an HDF5 file\n");
}

TEST_F(ValidatorTest, MissingFileIsNamed) {
  EXPECT_EQ(joined_errors(validate_trial_log(dir_ / "absent.h5")), (dir_ / "absent.h5").string() + ": no such file\n");
}

TEST(SchemaVersion, ParsesMajorMinor) {
  EXPECT_EQ(schema::parse_schema_version("1.0").major, 1);
  EXPECT_EQ(schema::parse_schema_version("3.12").minor, 12);
  EXPECT_THROW(schema::parse_schema_version("1"), Error);
  EXPECT_THROW(schema::parse_schema_version("1.x"), Error);
  EXPECT_THROW(schema::parse_schema_version("-1.0"), Error);
}

TEST(EmbeddedSchema, IsTheShippedFile) {
  std::ifstream shipped(std::string(ETI_SOURCE_DIR) + "/data-schema/trial-log-v1.json");
  std::string text((std::istreambuf_iterator<char>(shipped)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, schema::embedded_text("trial-log-v1.json"));
  EXPECT_EQ(nlohmann::json::parse(schema::embedded_text("trial-log-v1.json")).at("version"), "1.2");
}
}  // namespace
}  // namespace eti

namespace eti {
namespace {
TEST(SchemaDocument, GeneratedSectionMatchesSchema) {
  std::ifstream document(std::string(ETI_SOURCE_DIR) + "/data-schema/trial-log-v1.md");
  std::string text((std::istreambuf_iterator<char>(document)), std::istreambuf_iterator<char>());
  const std::string begin = "<!-- BEGIN GENERATED: eti schema --markdown -->\n";
  const std::string end = "<!-- END GENERATED -->";
  const size_t start = text.find(begin);
  const size_t stop = text.find(end);
  ASSERT_NE(start, std::string::npos);
  ASSERT_NE(stop, std::string::npos);
  EXPECT_EQ(text.substr(start + begin.size(), stop - start - begin.size()), schema::trial_log_schema_markdown())
      << "regenerate with: eti schema --markdown";
}
}  // namespace
}  // namespace eti

namespace eti {
namespace {
TEST(ValidatorIncompleteLog, LengthMismatchIsAWarningAndShortestWins) {
  test::TempDir dir;
  test::MinimalLogOptions options;
  options.with_outcome = false;
  const auto path = dir / "killed.h5";
  test::write_minimal_trial_log(path, options);
  {
    h5::Handle file = h5::open_file_write(path);
    ASSERT_GE(H5Ldelete(file.get(), "probes/gum_force_N", H5P_DEFAULT), 0);
    h5::write_dataset(file.get(), "probes/gum_force_N", std::vector<double>(119, 1.0), {119}, "N");
  }
  const auto report = schema::validate_trial_log(path);
  EXPECT_TRUE(report.ok());
  EXPECT_EQ(report.frame_count, 119);
  EXPECT_EQ(report.issues.size(), 2u);  // the mismatch and the missing outcome
}
}  // namespace
}  // namespace eti

namespace eti {
namespace {
// What the schema's ranges and slice rule refuse: values a hostile or damaged file can hold that no recorder writes.
class StrictValidatorTest : public ::testing::Test {
 protected:
  std::filesystem::path write_log() {
    const auto path = dir_ / "trial.h5";
    test::write_minimal_trial_log(path);
    return path;
  }
  test::TempDir dir_;
};

void set_meta_double(const std::filesystem::path& path, const char* name, double value) {
  h5::Handle file = h5::open_file_write(path);
  h5::Handle meta = h5::open_group(file.get(), "meta");
  ASSERT_GE(H5Adelete(meta.get(), name), 0);
  h5::write_attribute(meta.get(), name, value);
}

TEST_F(StrictValidatorTest, AFrameStepThatIsNotAPositiveNumberIsRefused) {
  for (const double dt_s : {std::nan(""), -0.01, 0.0, 5.0}) {
    const auto path = write_log();
    set_meta_double(path, "dt_s", dt_s);
    const std::string errors = joined_errors(validate_trial_log(path));
    EXPECT_NE(errors.find("meta: attribute 'dt_s' is "), std::string::npos) << dt_s << ": " << errors;
    EXPECT_NE(errors.find("outside [1e-06, 1]"), std::string::npos) << errors;
    std::filesystem::remove(path);
  }
}

TEST_F(StrictValidatorTest, NegativeTicksAreRefused) {
  const auto path = write_log();
  std::vector<double> ticks(120);
  for (int i = 0; i < 120; ++i) ticks[i] = i - 5;
  {
    h5::Handle file = h5::open_file_write(path);
    ASSERT_GE(H5Ldelete(file.get(), "frames/tick", H5P_DEFAULT), 0);
    std::vector<std::int64_t> values(ticks.begin(), ticks.end());
    h5::write_dataset(file.get(), "frames/tick", values, {120}, "tick");
  }
  const std::string errors = joined_errors(validate_trial_log(path));
  EXPECT_NE(errors.find("'frames/tick' row 0 holds -5, outside [0, "), std::string::npos) << errors;
}

TEST_F(StrictValidatorTest, ASnapshotBeyondItsBlobIsRefused) {
  const auto path = write_log();
  {
    h5::Handle file = h5::open_file_write(path);
    h5::Handle group = h5::require_group(file.get(), "snapshots");
    h5::write_attribute(group.get(), "format", "eti-trial-state-2");
    const std::uint64_t claimed = std::uint64_t{1} << 50;
    h5::write_dataset<std::int64_t>(file.get(), "snapshots/tick", {59}, {1}, "tick");
    h5::write_dataset<std::uint64_t>(file.get(), "snapshots/offset_bytes", {0}, {1}, "byte");
    h5::write_dataset<std::uint64_t>(file.get(), "snapshots/size_bytes", {claimed}, {1}, "byte");
    h5::write_dataset<std::uint64_t>(file.get(), "snapshots/state_hash", {7}, {1}, "1");
    h5::write_dataset<std::uint8_t>(file.get(), "snapshots/blob", std::vector<std::uint8_t>(64, 1), {64}, "byte");
  }
  const std::string errors = joined_errors(validate_trial_log(path));
  EXPECT_EQ(errors,
            "'snapshots/size_bytes' row 0: 1125899906842624 bytes at offset 0 do not lie inside 'snapshots/blob' (64 "
            "bytes)\n");
}
}  // namespace
}  // namespace eti
