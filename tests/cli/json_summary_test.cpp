// `--json`: every command's summary is one JSON object on stdout that matches its declaration in
// data-schema/cli-summaries-v1.json (required keys, types, ranges, and no key left undeclared), so the documented
// keys and the printed ones cannot drift apart; errors stay on stderr with the usual exit status.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "eti/common/atomic_file.hpp"
#include "eti/scoring/simulate.hpp"
#include "recording_kills.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using test::run_command;
using test::shell_quote;
using ::testing::HasSubstr;

std::string eti_command(const std::string& arguments) { return shell_quote(ETI_EXECUTABLE) + " " + arguments; }
std::string path_arg(const fs::path& path) { return shell_quote(path.string()); }

const json& summaries_schema() {
  static const json schema =
      json::parse(read_text_file(fs::path(ETI_SOURCE_DIR) / "data-schema/cli-summaries-v1.json"));
  return schema;
}

bool has_type(const json& value, const std::string& type) {
  if (type == "object") return value.is_object();
  if (type == "array") return value.is_array();
  if (type == "string") return value.is_string();
  if (type == "integer") return value.is_number_integer();
  if (type == "number") return value.is_number();
  if (type == "boolean") return value.is_boolean();
  return type == "null" && value.is_null();
}

void check(const json& value, const json& schema, const std::string& at, std::vector<std::string>* problems);

void check_object(const json& value, const json& schema, const std::string& at, std::vector<std::string>* problems) {
  for (const auto& key : schema.value("required", json::array()))
    if (!value.contains(key.get<std::string>())) problems->push_back(at + ": no key '" + key.get<std::string>() + "'");
  const json properties = schema.value("properties", json::object());
  const json additional = schema.value("additionalProperties", json(true));
  for (const auto& [key, item] : value.items()) {
    if (properties.contains(key))
      check(item, properties[key], at + "." + key, problems);
    else if (additional.is_object())
      check(item, additional, at + "." + key, problems);
    else if (additional == json(false))
      problems->push_back(at + ": key '" + key + "' is not declared");
  }
}

// The JSON Schema keywords data-schema/cli-summaries-v1.json uses: $ref (into the file), anyOf, enum, type,
// const, minimum, maximum, required, properties, additionalProperties, items, minItems, maxItems.
void check(const json& value, const json& schema, const std::string& at, std::vector<std::string>* problems) {
  if (schema.contains("$ref"))
    return check(value, summaries_schema().at(json::json_pointer(schema["$ref"].get<std::string>().substr(1))), at,
                 problems);
  if (schema.contains("anyOf")) {
    bool matched = false;
    for (const json& alternative : schema["anyOf"]) {
      std::vector<std::string> found;
      check(value, alternative, at, &found);
      matched = matched || found.empty();
    }
    if (!matched) problems->push_back(at + ": " + value.dump() + " matches no alternative");
  }
  if (schema.contains("const") && value != schema["const"])
    problems->push_back(at + ": " + value.dump() + " is not " + schema["const"].dump());
  if (schema.contains("enum") && std::find(schema["enum"].begin(), schema["enum"].end(), value) == schema["enum"].end())
    problems->push_back(at + ": " + value.dump() + " is not one of " + schema["enum"].dump());
  if (schema.contains("type")) {
    const json types = schema["type"].is_array() ? schema["type"] : json::array({schema["type"]});
    bool typed = false;
    for (const json& type : types) typed = typed || has_type(value, type.get<std::string>());
    if (!typed) return problems->push_back(at + ": " + value.dump() + " is not of type " + schema["type"].dump());
  }
  if (value.is_number() && schema.contains("minimum") && value.get<double>() < schema["minimum"].get<double>())
    problems->push_back(at + ": " + value.dump() + " is below the minimum");
  if (value.is_number() && schema.contains("maximum") && value.get<double>() > schema["maximum"].get<double>())
    problems->push_back(at + ": " + value.dump() + " is above the maximum");
  if (value.is_object()) check_object(value, schema, at, problems);
  if (value.is_array()) {
    if (value.size() < schema.value("minItems", 0u) || value.size() > schema.value("maxItems", 1000000000u))
      problems->push_back(at + ": " + std::to_string(value.size()) + " items");
    if (schema.contains("items"))
      for (std::size_t k = 0; k < value.size(); ++k)
        check(value[k], schema["items"], at + "[" + std::to_string(k) + "]", problems);
  }
}

std::vector<std::string> problems_of(const json& summary, const std::string& command) {
  const json& commands = summaries_schema().at("commands");
  if (!commands.contains(command)) return {"'" + command + "' is not declared in commands"};
  std::vector<std::string> problems;
  check(summary, json{{"$ref", commands[command]}}, command, &problems);
  return problems;
}

// The commands checked below; the schema declares exactly these.
const std::set<std::string> kChecked = {
    "record",  "replay",   "features",    "features --plot",   "score",     "fit",      "cohort", "cohort merge",
    "compare", "log info", "log recover", "log export-inputs", "calibrate", "validate", "render"};

// Parses stdout (nothing but one JSON object) and checks it against the declaration of `command`.
json summary_of(const test::CommandResult& result, const std::string& command) {
  EXPECT_TRUE(kChecked.contains(command)) << command;
  json summary;
  try {
    summary = json::parse(result.stdout_text);
  } catch (const json::exception& e) {
    ADD_FAILURE() << command << ": stdout is not one JSON object (" << e.what() << "):\n" << result.stdout_text;
    return json::object();
  }
  EXPECT_TRUE(summary.is_object()) << command;
  for (const std::string& problem : problems_of(summary, command)) ADD_FAILURE() << problem;
  return summary;
}

// A half-second trial, recorded with --json by the first test that needs it (ctest runs each test on its own).
class JsonSummaries : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<test::TempDir>();
    fs::create_directories(dir_->path() / "logs");
  }
  static void TearDownTestSuite() {
    recorded_.reset();
    dir_.reset();
  }
  static fs::path dir() { return dir_->path(); }
  static const test::CommandResult& recorded() {
    if (!recorded_)
      recorded_ = std::make_unique<test::CommandResult>(
          run_command(eti_command("record --scene term-coarse --input synthetic:expert --duration 0.5 --threads 1 "
                                  "--json -o " +
                                  path_arg(trial_log()))));
    return *recorded_;
  }
  static std::string trial_log() { return (dir() / "logs" / "trial.h5").string(); }
  // The recorded trial, or "" (and a failure) when recording it failed.
  static std::string log() {
    if (recorded().exit_status != 0) {
      ADD_FAILURE() << recorded().stderr_text;
      return "";
    }
    return trial_log();
  }
  static std::unique_ptr<test::TempDir> dir_;
  static std::unique_ptr<test::CommandResult> recorded_;
};
std::unique_ptr<test::TempDir> JsonSummaries::dir_;
std::unique_ptr<test::CommandResult> JsonSummaries::recorded_;

TEST(JsonSummaryDeclarations, DeclareExactlyTheCheckedCommands) {
  std::set<std::string> declared;
  for (const auto& [command, ref] : summaries_schema().at("commands").items()) {
    declared.insert(command);
    EXPECT_NO_THROW(summaries_schema().at(json::json_pointer(ref.get<std::string>().substr(1)))) << command;
  }
  EXPECT_EQ(declared, kChecked);
}

TEST(JsonSummaryDeclarations, TheCheckFindsAMissingKeyAWrongTypeAndAnUndeclaredKey) {
  const json good = {{"log_path", "t.h5"}, {"output_path", "s.csv"}, {"samples", 3}, {"sensors", 2}};
  EXPECT_THAT(problems_of(good, "log export-inputs"), ::testing::IsEmpty());
  json bad = good;
  bad.erase("sensors");
  bad["samples"] = 2.5;
  bad["extra_key"] = 1;
  EXPECT_THAT(problems_of(bad, "log export-inputs"),
              ::testing::UnorderedElementsAre(HasSubstr("no key 'sensors'"), HasSubstr("2.5 is not of type"),
                                              HasSubstr("key 'extra_key' is not declared")));
  EXPECT_THAT(problems_of(json{{"outcome", "lung"}}, "record"),
              ::testing::Contains(HasSubstr("\"lung\" is not one of")));
}

TEST_F(JsonSummaries, RecordReplayAndLogInfo) {
  const std::string trial = log();
  ASSERT_FALSE(trial.empty());
  const json record = summary_of(recorded(), "record");
  EXPECT_EQ(record["log_path"], trial);
  EXPECT_EQ(record["frames"], 30);
  EXPECT_DOUBLE_EQ(record["duration_s"].get<double>(), 0.5);
  EXPECT_EQ(record["scene"], "term-coarse");
  EXPECT_EQ(record["log_bytes"], fs::file_size(trial));
  EXPECT_GT(record["real_time_factor"].get<double>(), 0);

  const auto replayed = run_command(eti_command("replay --verify --json " + path_arg(trial)));
  ASSERT_EQ(replayed.exit_status, 0) << replayed.stderr_text;
  const json replay = summary_of(replayed, "replay");
  EXPECT_EQ(replay["verified"], true);
  EXPECT_EQ(replay["frames_checked"], 30);
  EXPECT_TRUE(replay["first_mismatch"].is_null());

  // A missing file: its error on stderr, exit 1, and stdout still one object naming it.
  const std::string missing = (dir() / "nothere.h5").string();
  const auto info = run_command(eti_command("log info --json " + path_arg(trial) + " " + path_arg(missing)));
  EXPECT_EQ(info.exit_status, 1);
  EXPECT_THAT(info.stderr_text, HasSubstr("eti: error: " + missing));
  const json logs = summary_of(info, "log info");
  ASSERT_EQ(logs["logs"].size(), 1u);
  EXPECT_EQ(logs["logs"][0]["frames"], 30);
  EXPECT_EQ(logs["logs"][0]["log_bytes"], fs::file_size(trial));
  ASSERT_EQ(logs["failed"].size(), 1u);
  EXPECT_EQ(logs["failed"][0]["log_path"], missing);
}

TEST_F(JsonSummaries, ValidateExportInputsRecoverAndCalibrate) {
  const std::string trial = log();
  ASSERT_FALSE(trial.empty());
  const std::string scene = (fs::path(ETI_SOURCE_DIR) / "scenes" / "term-coarse.json").string();
  const auto validated = run_command(eti_command("validate --json " + path_arg(trial) + " " + path_arg(scene)));
  ASSERT_EQ(validated.exit_status, 0) << validated.stderr_text;
  const json validate = summary_of(validated, "validate");
  EXPECT_EQ(validate["failed"], 0);
  ASSERT_EQ(validate["files"].size(), 2u);
  EXPECT_EQ(validate["files"][0]["frames"], 30);
  EXPECT_EQ(validate["files"][1]["scene"], "term-coarse");

  const std::string stream = (dir() / "stream.csv").string();
  const auto exported =
      run_command(eti_command("log export-inputs --json " + path_arg(trial) + " -o " + path_arg(stream)));
  ASSERT_EQ(exported.exit_status, 0) << exported.stderr_text;
  const json inputs = summary_of(exported, "log export-inputs");
  EXPECT_EQ(inputs["samples"], 165);
  EXPECT_EQ(inputs["output_path"], stream);

  const fs::path killed_log = dir() / "killed.h5";
  const fs::path partial = killed_log.string() + ".partial";
  const auto killed = test::kill_recording(
      ETI_EXECUTABLE, "record --scene capsule-pusher --input synthetic:push --duration 60 -o " + path_arg(killed_log),
      partial, 0.3);
  ASSERT_TRUE(killed.killed);
  const auto recovered = run_command(eti_command("log recover --json " + path_arg(partial)));
  ASSERT_EQ(recovered.exit_status, 0) << recovered.stderr_text;
  const json recover = summary_of(recovered, "log recover");
  EXPECT_EQ(recover["recovered_from"], partial.string());
  EXPECT_EQ(recover["log"]["log_path"], killed_log.string());
  EXPECT_EQ(recover["log"]["outcome"], "aborted");
  EXPECT_EQ(recover["log"]["recovered"], true);

  // Device points moved by (0.1, -0.2, 0.3) m, no rotation.
  write_text_atomically(dir() / "pairs.csv",
                        "0,0,0,0.1,-0.2,0.3\n1,0,0,1.1,-0.2,0.3\n0,1,0,0.1,0.8,0.3\n0,0,1,0.1,-0.2,1.3\n");
  const auto calibrated = run_command(eti_command("calibrate --json " + path_arg(dir() / "pairs.csv")));
  ASSERT_EQ(calibrated.exit_status, 0) << calibrated.stderr_text;
  const json calibrate = summary_of(calibrated, "calibrate");
  EXPECT_EQ(calibrate["pairs"], 4);
  EXPECT_NEAR(calibrate["translation_m"][1].get<double>(), -0.2, 1e-12);
  EXPECT_NEAR(calibrate["rotation"][0][0].get<double>(), 1.0, 1e-12);
  EXPECT_LT(calibrate["rms_residual_m"].get<double>(), 1e-12);
}

TEST_F(JsonSummaries, FeaturesScoreAndCohort) {
  const std::string trial = log();
  ASSERT_FALSE(trial.empty());
  const fs::path features = dir() / "features.json";
  const auto extracted = run_command(eti_command("features --json -o " + path_arg(features) + " " + path_arg(trial)));
  ASSERT_EQ(extracted.exit_status, 0) << extracted.stderr_text;
  const json table = summary_of(extracted, "features");
  EXPECT_EQ(table["logs"], 1);
  EXPECT_EQ(table["trials"], 1);
  EXPECT_EQ(json::parse(read_text_file(features))["trials"].size(), 1u);  // the file holds the features JSON

  const auto plotted =
      run_command(eti_command("features --plot --json -o " + path_arg(dir() / "plots") + " " + path_arg(trial)));
  ASSERT_EQ(plotted.exit_status, 0) << plotted.stderr_text;
  const json plots = summary_of(plotted, "features --plot");
  ASSERT_FALSE(plots["images"].empty());
  EXPECT_TRUE(fs::exists(plots["images"][0].get<std::string>()));

  const fs::path csv = dir() / "features.csv";
  ASSERT_EQ(run_command(eti_command("features -o " + path_arg(csv) + " " + path_arg(trial))).exit_status, 0);
  const std::string model = (fs::path(ETI_SOURCE_DIR) / "models" / "seed-table-6.2.json").string();
  const auto scored = run_command(eti_command("score --json --model " + path_arg(model) + " " + path_arg(csv)));
  ASSERT_EQ(scored.exit_status, 0) << scored.stderr_text;
  const json scores = summary_of(scored, "score");  // stdout holds no CSV
  EXPECT_TRUE(scores["output_path"].is_null());
  ASSERT_EQ(scores["scores"].size(), 1u);
  // Half a second of trial: no tube placed, so the features the model needs are NA and nothing is scored.
  EXPECT_EQ(scores["scores"][0]["trial_id"], "trial");
  EXPECT_EQ(scores["scores"][0]["scored"], false);
  EXPECT_TRUE(scores["scores"][0]["score"].is_null());
  EXPECT_EQ(scores["scores"][0]["outcome"], "none");

  const fs::path out = dir() / "cohort";
  const auto cohort = run_command(eti_command("cohort --json " + path_arg(dir() / "logs") + " --model " +
                                              shell_quote(model) + " -o " + path_arg(out)));
  ASSERT_EQ(cohort.exit_status, 0) << cohort.stderr_text;
  const json summary = summary_of(cohort, "cohort");
  EXPECT_EQ(summary["logs"], 1);
  EXPECT_EQ(summary["scored"], 0);
  EXPECT_EQ(summary["files"]["report.html"], (out / "report.html").string());
  EXPECT_FALSE(summary["files"].contains("shard.json"));
  const fs::path shard = dir() / "shard0";
  ASSERT_EQ(
      run_command(eti_command("cohort " + path_arg(dir() / "logs") + " --shard 0/1 -o " + path_arg(shard))).exit_status,
      0);
  const auto merged = run_command(eti_command("cohort merge --json --no-report " + path_arg(shard) + " --model " +
                                              shell_quote(model) + " -o " + path_arg(dir() / "merged")));
  ASSERT_EQ(merged.exit_status, 0) << merged.stderr_text;
  EXPECT_EQ(summary_of(merged, "cohort merge")["logs"], 1);
}

// Writes a simulated cohort as f.csv (conditions A and B, alternating by blocks of 20 trials, so every subject has
// both) and r.csv into `dir`.
void write_simulated_cohort(const fs::path& dir) {
  const scoring::SimulatedCohort cohort = scoring::simulate_cohort(160, 20, 3, 99);
  std::istringstream in(cohort.features_csv);
  std::string features, line;
  for (int row = -1; std::getline(in, line); ++row) {
    if (const std::size_t at = line.find(",1,sim,"); row >= 0 && at != std::string::npos)
      line.replace(at, 7, (row / 20) % 2 ? ",1,B," : ",1,A,");
    features += line + "\n";
  }
  write_text_atomically(dir / "f.csv", features);
  write_text_atomically(dir / "r.csv", cohort.ratings_csv);
}

TEST_F(JsonSummaries, FitAndCompare) {
  write_simulated_cohort(dir());
  const auto fitted =
      run_command(eti_command("fit --json --features " + path_arg(dir() / "f.csv") + " --ratings " +
                              path_arg(dir() / "r.csv") + " --scale 3 -o " + path_arg(dir() / "m.json")));
  ASSERT_EQ(fitted.exit_status, 0) << fitted.stderr_text;
  const json fit = summary_of(fitted, "fit");
  EXPECT_EQ(fit["trials"], 160);
  EXPECT_EQ(fit["subjects"], 20);
  EXPECT_EQ(fit["categories"], json::array({1, 2, 3}));
  EXPECT_TRUE(fit["report_path"].is_null());
  ASSERT_GE(fit["cv_models"].size(), 2u);
  EXPECT_EQ(fit["terms"].size(), fit["cv_models"][fit["chosen_model"].get<std::size_t>()]["terms"]);
  EXPECT_EQ(json::parse(read_text_file(dir() / "m.json"))["training"]["trials"], 160);

  // The fitted model on its training trials, the CSV written to -o and the summary on stdout.
  const auto scored = run_command(eti_command("score --json --model " + path_arg(dir() / "m.json") + " -o " +
                                              path_arg(dir() / "s.csv") + " " + path_arg(dir() / "f.csv")));
  ASSERT_EQ(scored.exit_status, 0) << scored.stderr_text;
  const json scores = summary_of(scored, "score");
  EXPECT_EQ(scores["output_path"], (dir() / "s.csv").string());
  EXPECT_EQ(scores["scored"], 160);
  ASSERT_EQ(scores["scores"].size(), 160u);
  const json& first = scores["scores"][0];
  EXPECT_EQ(first["trial_id"], "T00001");
  double total = 0;
  for (const auto& [level, p] : first["probabilities"].items()) total += p.get<double>();
  EXPECT_NEAR(total, 1.0, 1e-9);
  EXPECT_TRUE(first["probabilities"].contains(std::to_string(first["score"].get<int>())));

  const auto compared = run_command(eti_command("compare --json A B --features " + path_arg(dir() / "f.csv") +
                                                " --resamples 200 -o " + path_arg(dir() / "compare.txt")));
  ASSERT_EQ(compared.exit_status, 0) << compared.stderr_text;
  const json compare = summary_of(compared, "compare");
  ASSERT_EQ(compare["comparisons"].size(), 17u);
  EXPECT_EQ(compare["comparisons"][0]["trials_a"], 80);
  EXPECT_EQ(compare["comparisons"][0]["paired_subjects"], 20);
  EXPECT_EQ(compare["output_path"], (dir() / "compare.txt").string());
  EXPECT_TRUE(fs::exists(dir() / "compare.txt"));
}

TEST_F(JsonSummaries, Render) {
  const std::string trial = log();
  ASSERT_FALSE(trial.empty());
  const fs::path frames = dir() / "frames";
  const auto rendered = run_command("ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 " +
                                    eti_command("render --json --from-log --view free --fps 10 --size 64x48 "
                                                "--overlays none " +
                                                path_arg(trial) + " -o " + path_arg(frames.string() + "/")));
  ASSERT_EQ(rendered.exit_status, 0) << rendered.stderr_text;
  const json render = summary_of(rendered, "render");
  EXPECT_EQ(render["frames"], 5);
  EXPECT_TRUE(render["contact_sheet_path"].is_null());
}

TEST_F(JsonSummaries, AnErrorIsOneLineOnStderrAndNothingOnStdout) {
  const auto failed = run_command(eti_command("replay --verify --json " + path_arg(dir() / "nothere.h5")));
  EXPECT_EQ(failed.exit_status, 1);
  EXPECT_EQ(failed.stdout_text, "");
  EXPECT_THAT(failed.stderr_text, HasSubstr("nothere.h5"));
  EXPECT_EQ(std::count(failed.stderr_text.begin(), failed.stderr_text.end(), '\n'), 1);
}
}  // namespace
}  // namespace eti
