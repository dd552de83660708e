#pragma once
// How close the synthetic operator's trials come to the seed's subjects (`eti bench realism`): per performance
// parameter of the seed's table 5.5 (16 rows; the data file bench/realism/seed-table-5.5.json names each row's line
// in the seed text and its features CSV column), the seed's mean ± SD against the expert preset's mean ± SD over
// the recorded trials, the z-distance and the spread ratio with their pass bands; the other presets' means and the
// skill gradient (novice worse than intermediate worse than expert); the outcome counts and the seed model's score
// distribution per preset.
#include <cstddef>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace eti::bench {

/// One condition column of a seed row.
struct SeedValue {
  double mean = 0.0;
  double sd = 0.0;
};

/// One row of the seed's table: the parameter as the seed names it, the line of the seed text it is on, the
/// features CSV column it maps to, the unit, and its mean ± SD per condition ("2", "3").
struct SeedRow {
  std::string parameter;
  int line = 0;
  std::string feature;
  std::string unit;
  std::map<std::string, SeedValue> conditions;
};

struct SeedTable {
  std::string source;                             // the seed text the values come from
  std::string table;                              // "5.5"
  int table_line = 0;                             // the caption's line in the seed text
  std::map<std::string, std::string> conditions;  // id -> what the column is
  std::vector<SeedRow> rows;
};

/// Parses the seed-table file; every problem is one eti::Error naming `source` and the row.
SeedTable parse_seed_table(std::string_view json_text, const std::string& source);
/// bench/realism/seed-table-5.5.json, embedded in the build.
const SeedTable& seed_table_5_5();
/// The seed condition a built-in scene stands for: term-default and term-coarse "2", preterm-difficult "3";
/// eti::Error for another scene.
std::string seed_condition(std::string_view scene);

/// One recorded trial: outcome, features by CSV column (absent or nullopt: NA), seed-model score (nullopt: not
/// scored, a feature the model needs is NA).
struct RealismTrial {
  std::string trial_id;
  std::string outcome;  // trachea | esophagus | none | aborted
  std::map<std::string, std::optional<double>> features;
  std::optional<int> score;
};

struct PresetTrials {
  std::string preset;  // expert | intermediate | novice
  std::vector<RealismTrial> trials;
};

/// Mean and sample SD (n - 1) of the values that are not NA; sd is nullopt below 2 values, mean below 1.
struct Sample {
  int n = 0;
  std::optional<double> mean, sd;
};
Sample summarise(const std::vector<double>& values);

/// The band of a comparison: |z| <= 1, spread ratio in [0.5, 2].
inline constexpr double kZBand = 1.0;
inline constexpr double kSpreadLow = 0.5, kSpreadHigh = 2.0;

struct RealismRow {
  SeedRow seed;
  SeedValue seed_value;                   // the scene's condition column
  std::map<std::string, Sample> presets;  // every preset recorded
  Sample expert;                          // the compared preset (n 0 when not recorded)
  /// (expert mean - seed mean) / seed SD; with seed SD 0: 0 when the means are equal, else +-infinity.
  std::optional<double> z;
  bool z_pass = false;
  std::optional<double> spread;  // expert SD / seed SD; nullopt when seed SD is 0 or the expert has < 2 values
  std::optional<bool> spread_pass;
};

/// One ordering of the skill gradient over the recorded presets, best first (expert, intermediate, novice).
struct OrderingCheck {
  std::string what;                                    // "more gum force (gum_force_mean_N)"
  std::vector<std::pair<std::string, double>> values;  // preset, mean (NaN: no value)
  bool holds = false;
};

struct PresetSummary {
  std::string preset;
  int trials = 0;
  std::map<std::string, int> outcomes;  // trachea, esophagus, none, aborted (and any other value seen)
  std::map<int, int> scores;            // seed-model score -> trials
  int unscored = 0;
};

struct RealismReport {
  std::string scene;
  std::string condition;  // seed condition id
  std::string condition_text;
  std::vector<RealismRow> rows;
  std::vector<PresetSummary> presets;
  std::vector<OrderingCheck> orderings;  // empty with fewer than two presets
  int z_passes() const;
  int spread_passes() const;
  int spreads_judged() const;
  int orderings_holding() const;
};

/// The comparison for one scene. Presets are reordered expert, intermediate, novice; an unknown preset name is
/// eti::Error.
RealismReport realism(const SeedTable& seed, const std::string& scene, const std::vector<PresetTrials>& presets);

/// The report as markdown: the 16-row comparison table, the outcome and score table, the orderings.
std::string realism_markdown(const RealismReport& report, const SeedTable& seed);

/// Per scene a panel, per row the seed's mean ± SD and the expert's mean ± SD as error bars (the intermediate and
/// novice means as marks) on the row's seed scale: (value - seed mean) / seed SD (rows whose seed SD is 0: one
/// unit). Written atomically.
void write_realism_svg(const std::vector<RealismReport>& reports, const std::filesystem::path& path);
}  // namespace eti::bench
