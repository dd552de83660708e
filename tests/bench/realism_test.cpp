// eti::bench::realism on a hand-made seed table and features set: mean, sample SD, z, spread ratio and their pass
// bands, NA handling, outcome and score counts, the skill gradient, the markdown; the shipped table 5.5 against the
// seed text it cites and the features columns it names; the table file's errors.
#include "eti/bench/realism.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"

namespace eti::bench {
namespace {
const char* kTable = R"json({
  "source": "seed.txt", "table": "5.5", "table_line": 9,
  "conditions": {"2": "term", "3": "preterm"},
  "rows": [
    {"parameter": "Force on gum (mean)", "line": 10, "feature": "gum_force_mean_N", "unit": "N",
     "2": {"mean": 2.0, "sd": 0.5}, "3": {"mean": 1.0, "sd": 1.0}},
    {"parameter": "Attempts", "line": 11, "feature": "attempts", "unit": "1",
     "2": {"mean": 1.0, "sd": 0.0}, "3": {"mean": 2.0, "sd": 0.5}},
    {"parameter": "Time", "line": 12, "feature": "trial_time_s", "unit": "s",
     "2": {"mean": 30.0, "sd": 10.0}, "3": {"mean": 60.0, "sd": 20.0}}
  ]})json";

RealismTrial trial(std::string outcome, std::optional<double> gum, double attempts, double time,
                   std::optional<int> score) {
  return {"t", std::move(outcome), {{"gum_force_mean_N", gum}, {"attempts", attempts}, {"trial_time_s", time}}, score};
}

// Given in the order novice, expert, intermediate: realism orders them best first.
std::vector<PresetTrials> hand_made() {
  return {
      {"novice", {trial("none", 4.0, 3, 80, 1), trial("aborted", std::nullopt, 3, 80, std::nullopt)}},
      {"expert", {trial("trachea", 2.0, 1, 10, 3), trial("trachea", 2.5, 1, 20, 3), trial("trachea", 3.0, 2, 60, 2)}},
      {"intermediate", {trial("trachea", 3.0, 2, 40, 2), trial("esophagus", 3.0, 2, 50, 1)}},
  };
}

const RealismRow& row_of(const RealismReport& report, const std::string& feature) {
  for (const RealismRow& row : report.rows)
    if (row.seed.feature == feature) return row;
  throw std::runtime_error("no row " + feature);
}

TEST(BenchRealism, SampleMeanAndSdOverTheValuesPresent) {
  const Sample three = summarise({10, 20, 60});
  EXPECT_EQ(three.n, 3);
  EXPECT_DOUBLE_EQ(*three.mean, 30.0);
  EXPECT_DOUBLE_EQ(*three.sd, std::sqrt(700.0));  // (400 + 100 + 900) / (3 - 1)
  const Sample one = summarise({4.0});
  EXPECT_DOUBLE_EQ(*one.mean, 4.0);
  EXPECT_FALSE(one.sd);
  EXPECT_FALSE(summarise({}).mean);
}

TEST(BenchRealism, ZAndSpreadOfTheExpertAgainstTheSceneColumn) {
  const SeedTable seed = parse_seed_table(kTable, "hand-made");
  const RealismReport report = realism(seed, "term-default", hand_made());
  EXPECT_EQ(report.condition, "2");
  ASSERT_EQ(report.rows.size(), 3U);
  const RealismRow& gum = row_of(report, "gum_force_mean_N");  // 2.5 ± 0.5 against 2.0 ± 0.5
  EXPECT_DOUBLE_EQ(*gum.expert.mean, 2.5);
  EXPECT_DOUBLE_EQ(*gum.expert.sd, 0.5);
  EXPECT_DOUBLE_EQ(*gum.z, 1.0);
  EXPECT_TRUE(gum.z_pass);  // the band's edge passes
  EXPECT_DOUBLE_EQ(*gum.spread, 1.0);
  EXPECT_TRUE(*gum.spread_pass);
  const RealismRow& time = row_of(report, "trial_time_s");  // 30 ± 26.46 against 30 ± 10
  EXPECT_DOUBLE_EQ(*time.z, 0.0);
  EXPECT_TRUE(time.z_pass);
  EXPECT_DOUBLE_EQ(*time.spread, std::sqrt(700.0) / 10.0);
  EXPECT_FALSE(*time.spread_pass);                          // 2.65 > 2
  const RealismRow& attempts = row_of(report, "attempts");  // 1.33 against 1 ± 0
  EXPECT_EQ(*attempts.z, std::numeric_limits<double>::infinity());
  EXPECT_FALSE(attempts.z_pass);
  EXPECT_FALSE(attempts.spread);  // seed SD 0: not judged
  EXPECT_FALSE(attempts.spread_pass);
  EXPECT_EQ(report.z_passes(), 2);
  EXPECT_EQ(report.spread_passes(), 1);
  EXPECT_EQ(report.spreads_judged(), 2);
}

TEST(BenchRealism, PretermSceneUsesConditionThreeAndNaIsLeftOut) {
  const RealismReport report = realism(parse_seed_table(kTable, "hand-made"), "preterm-difficult", hand_made());
  EXPECT_EQ(report.condition, "3");
  const RealismRow& time = row_of(report, "trial_time_s");
  EXPECT_DOUBLE_EQ(*time.z, (30.0 - 60.0) / 20.0);
  EXPECT_FALSE(time.z_pass);
  const Sample& novice_gum = row_of(report, "gum_force_mean_N").presets.at("novice");
  EXPECT_EQ(novice_gum.n, 1);  // the aborted trial's NA is not a value
  EXPECT_DOUBLE_EQ(*novice_gum.mean, 4.0);
}

TEST(BenchRealism, OutcomesScoresAndGradientPerPreset) {
  const RealismReport report = realism(parse_seed_table(kTable, "hand-made"), "term-coarse", hand_made());
  ASSERT_EQ(report.presets.size(), 3U);
  EXPECT_EQ(report.presets[0].preset, "expert");
  EXPECT_EQ(report.presets[1].preset, "intermediate");
  EXPECT_EQ(report.presets[2].preset, "novice");
  EXPECT_EQ(report.presets[0].outcomes.at("trachea"), 3);
  EXPECT_EQ(report.presets[1].outcomes.at("esophagus"), 1);
  EXPECT_EQ(report.presets[2].outcomes.at("aborted"), 1);
  EXPECT_EQ(report.presets[2].outcomes.at("none"), 1);
  EXPECT_EQ(report.presets[0].scores.at(3), 2);
  EXPECT_EQ(report.presets[0].scores.at(2), 1);
  EXPECT_EQ(report.presets[2].unscored, 1);
  std::map<std::string, bool> holds;
  for (const OrderingCheck& check : report.orderings) holds[check.what] = check.holds;
  EXPECT_TRUE(holds.at("more gum force (`gum_force_mean_N`)"));           // 2.5 < 3 < 4
  EXPECT_TRUE(holds.at("longer (`trial_time_s`)"));                       // 30 < 45 < 80
  EXPECT_TRUE(holds.at("more attempts (`attempts`)"));                    // 1.33 < 2 < 3
  EXPECT_TRUE(holds.at("fewer tubes in the trachea (share of trials)"));  // 1 > 0.5 > 0
  EXPECT_FALSE(holds.at("more pitch repositions (`pitch_peaks`)"));       // not in this table: no values
  EXPECT_EQ(report.orderings.size(), 8U);
  EXPECT_EQ(report.orderings_holding(), 4);
}

TEST(BenchRealism, TheGradientFailsWhenAPresetIsNotWorse) {
  std::vector<PresetTrials> presets = hand_made();
  presets[2].trials = {trial("trachea", 2.0, 1, 15, 3)};  // an intermediate faster than the expert
  const RealismReport report = realism(parse_seed_table(kTable, "hand-made"), "term-default", presets);
  for (const OrderingCheck& check : report.orderings)
    if (check.what == "longer (`trial_time_s`)") {
      EXPECT_FALSE(check.holds);
      EXPECT_DOUBLE_EQ(check.values[1].second, 15.0);
    }
}

TEST(BenchRealism, MarkdownRowsSayTheNumbers) {
  const SeedTable seed = parse_seed_table(kTable, "hand-made");
  const std::string text = realism_markdown(realism(seed, "term-default", hand_made()), seed);
  EXPECT_NE(text.find("| `gum_force_mean_N` | N | 2 ± 0.5 (10) | 2.5 ± 0.5 | 3 | +1.00 | pass | 1 | pass | 3 | 4 |"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("| `attempts` | 1 | 1 ± 0 (11) | 1.33 ± 0.577 | 3 | +inf | miss | – | not judged | 2 | 3 |"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("| `trial_time_s` | s | 30 ± 10 (12) | 30 ± 26.5 | 3 | +0.00 | pass | 2.65 | miss | 45 | 80 |"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("| expert | 3 | 3 | 0 | 0 | 0 | 0 | 1 | 2 | 0 |"), std::string::npos) << text;
  EXPECT_NE(text.find("| novice | 2 | 0 | 0 | 1 | 1 | 1 | 0 | 0 | 1 |"), std::string::npos) << text;
  EXPECT_NE(text.find("| longer (`trial_time_s`) | 30 | 45 | 80 | ✓ |"), std::string::npos) << text;
  EXPECT_NE(text.find("Expert: 2 of 3 rows within 1 seed SD; 1 of 2 judged spreads within 0.5-2x."), std::string::npos)
      << text;
}

TEST(BenchRealism, ShippedTableMatchesTheSeedTextAndTheFeatureColumns) {
  const SeedTable& table = seed_table_5_5();
  EXPECT_EQ(table.table, "5.5");
  ASSERT_EQ(table.rows.size(), 16U);
  const auto columns = nlohmann::json::parse(read_text_file(ETI_SOURCE_DIR "/data-schema/features-v1.json"));
  for (const SeedRow& row : table.rows) {
    bool declared = false;
    for (const auto& column : columns.at("columns")) declared = declared || column.at("name") == row.feature;
    EXPECT_TRUE(declared) << row.feature;
  }
  EXPECT_EQ(table.rows[8].feature, "attempts");
  EXPECT_EQ(table.rows[8].conditions.at("2").sd, 0.0);
  std::ifstream seed(ETI_SOURCE_DIR "/../shared/seed/000_730abbb6dfb0dac3.txt");
  if (!seed) GTEST_SKIP() << "the seed text is not beside the repository";
  std::vector<std::string> lines;
  for (std::string line; std::getline(seed, line);) lines.push_back(line);
  ASSERT_GE(lines.size(), 863U);
  EXPECT_EQ(lines[static_cast<std::size_t>(table.table_line) - 1].rfind("Table 5.5:", 0), 0U);
  for (const SeedRow& row : table.rows) {  // "<name>\t<mean>±<sd>\t<mean>±<sd>\t<p>"
    std::istringstream fields(lines[static_cast<std::size_t>(row.line) - 1]);
    std::string name, two, three;
    std::getline(fields, name, '\t');
    std::getline(fields, two, '\t');
    std::getline(fields, three, '\t');
    const auto value = [](const std::string& text) {
      const std::size_t at = text.find("±");
      return SeedValue{std::stod(text.substr(0, at)), std::stod(text.substr(at + std::string("±").size()))};
    };
    EXPECT_EQ(value(two).mean, row.conditions.at("2").mean) << row.line;
    EXPECT_EQ(value(two).sd, row.conditions.at("2").sd) << row.line;
    EXPECT_EQ(value(three).mean, row.conditions.at("3").mean) << row.line;
    EXPECT_EQ(value(three).sd, row.conditions.at("3").sd) << row.line;
  }
}

TEST(BenchRealism, ScenesStandForTheirSeedCondition) {
  EXPECT_EQ(seed_condition("term-default"), "2");
  EXPECT_EQ(seed_condition("term-coarse"), "2");
  EXPECT_EQ(seed_condition("preterm-difficult"), "3");
  EXPECT_THROW(seed_condition("capsule-pusher"), eti::Error);
  EXPECT_THROW(realism(seed_table_5_5(), "term-default", {{"expertt", {}}}), eti::Error);
}

TEST(BenchRealism, ABadTableFileIsOneErrorNamingTheRow) {
  auto message = [](const std::string& text) {
    try {
      parse_seed_table(text, "t.json");
    } catch (const eti::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  nlohmann::json json = nlohmann::json::parse(kTable);
  json["rows"][1].erase("feature");
  EXPECT_EQ(message(json.dump()), "t.json: rows[1]: missing 'feature'");
  json = nlohmann::json::parse(kTable);
  json["rows"][2]["3"]["sd"] = -1;
  EXPECT_EQ(message(json.dump()), "t.json: rows[2], condition 3: 'sd' must not be negative");
  json = nlohmann::json::parse(kTable);
  json["rows"][2]["feature"] = "attempts";
  EXPECT_EQ(message(json.dump()), "t.json: rows[2]: feature 'attempts' is listed twice");
  json = nlohmann::json::parse(kTable);
  json["rows"][0]["line"] = 1.5;
  EXPECT_EQ(message(json.dump()), "t.json: rows[0]: 'line' must be a positive line number of the seed text");
  EXPECT_EQ(message("{").rfind("t.json: not JSON", 0), 0U);
}
}  // namespace
}  // namespace eti::bench
