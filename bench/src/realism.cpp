#include "eti/bench/realism.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "eti/common/error.hpp"
#include "eti/schema/trial_log.hpp"

namespace eti::bench {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::array<std::string_view, 3> kPresetOrder = {"expert", "intermediate", "novice"};

const nlohmann::json& member(const nlohmann::json& object, const char* key, const std::string& where) {
  if (!object.is_object() || !object.contains(key)) throw eti::Error(fmt::format("{}: missing '{}'", where, key));
  return object.at(key);
}

std::string string_member(const nlohmann::json& object, const char* key, const std::string& where) {
  const nlohmann::json& value = member(object, key, where);
  if (!value.is_string() || value.get<std::string>().empty())
    throw eti::Error(fmt::format("{}: '{}' must be a nonempty string", where, key));
  return value.get<std::string>();
}

double number_member(const nlohmann::json& object, const char* key, const std::string& where) {
  const nlohmann::json& value = member(object, key, where);
  if (!value.is_number() || !std::isfinite(value.get<double>()))
    throw eti::Error(fmt::format("{}: '{}' must be a finite number", where, key));
  return value.get<double>();
}

SeedRow parse_row(const nlohmann::json& json, const SeedTable& table, const std::string& where) {
  SeedRow row;
  row.parameter = string_member(json, "parameter", where);
  row.feature = string_member(json, "feature", where);
  row.unit = string_member(json, "unit", where);
  const nlohmann::json& line = member(json, "line", where);
  if (!line.is_number_integer() || line.get<int>() <= 0)
    throw eti::Error(fmt::format("{}: 'line' must be a positive line number of the seed text", where));
  row.line = line.get<int>();
  for (const auto& condition : table.conditions) {
    const std::string& id = condition.first;
    const std::string at = fmt::format("{}, condition {}", where, id);
    const nlohmann::json& value = member(json, id.c_str(), where);
    SeedValue v{number_member(value, "mean", at), number_member(value, "sd", at)};
    if (v.sd < 0) throw eti::Error(fmt::format("{}: 'sd' must not be negative", at));
    row.conditions[id] = v;
  }
  return row;
}

std::optional<std::size_t> preset_rank(std::string_view preset) {
  for (std::size_t k = 0; k < kPresetOrder.size(); ++k)
    if (kPresetOrder[k] == preset) return k;
  return std::nullopt;
}

Sample feature_sample(const PresetTrials& preset, const std::string& feature) {
  std::vector<double> values;
  for (const RealismTrial& trial : preset.trials) {
    const auto found = trial.features.find(feature);
    if (found != trial.features.end() && found->second && std::isfinite(*found->second))
      values.push_back(*found->second);
  }
  return summarise(values);
}

RealismRow compare_row(const SeedRow& seed, const std::string& condition, const std::vector<PresetTrials>& presets) {
  RealismRow row;
  row.seed = seed;
  row.seed_value = seed.conditions.at(condition);
  for (const PresetTrials& preset : presets) row.presets[preset.preset] = feature_sample(preset, seed.feature);
  if (const auto expert = row.presets.find("expert"); expert != row.presets.end()) row.expert = expert->second;
  if (!row.expert.mean) return row;
  const double difference = *row.expert.mean - row.seed_value.mean;
  if (row.seed_value.sd > 0)
    row.z = difference / row.seed_value.sd;
  else
    row.z = difference == 0 ? 0.0 : std::copysign(std::numeric_limits<double>::infinity(), difference);
  row.z_pass = std::abs(*row.z) <= kZBand;
  if (row.seed_value.sd > 0 && row.expert.sd) {
    row.spread = *row.expert.sd / row.seed_value.sd;
    row.spread_pass = *row.spread >= kSpreadLow && *row.spread <= kSpreadHigh;
  }
  return row;
}

double mean_of(const RealismReport& report, const std::string& feature, const std::string& preset) {
  for (const RealismRow& row : report.rows)
    if (row.seed.feature == feature) {
      const auto found = row.presets.find(preset);
      return found != row.presets.end() && found->second.mean ? *found->second.mean : kNaN;
    }
  return kNaN;
}

double trachea_share(const PresetSummary& summary) {
  if (summary.trials == 0) return kNaN;
  const auto found = summary.outcomes.find("trachea");
  return found == summary.outcomes.end() ? 0.0 : static_cast<double>(found->second) / summary.trials;
}

enum class Direction { increasing, decreasing, not_above_expert };

OrderingCheck ordering(std::string what, std::vector<std::pair<std::string, double>> values, Direction direction) {
  OrderingCheck check{std::move(what), std::move(values), true};
  for (std::size_t k = 1; k < check.values.size(); ++k) {
    const double previous = check.values[k - 1].second, value = check.values[k].second;
    const double expert = check.values.front().second;
    if (direction == Direction::increasing) check.holds = check.holds && value > previous;
    if (direction == Direction::decreasing) check.holds = check.holds && value < previous;
    if (direction == Direction::not_above_expert) check.holds = check.holds && value <= expert;
  }
  for (const auto& entry : check.values) check.holds = check.holds && std::isfinite(entry.second);
  return check;
}

std::vector<OrderingCheck> gradient(const RealismReport& report) {
  std::vector<OrderingCheck> checks;
  if (report.presets.size() < 2) return checks;
  const auto feature_check = [&](const std::string& what, const std::string& feature, Direction direction) {
    std::vector<std::pair<std::string, double>> values;
    for (const PresetSummary& p : report.presets) values.emplace_back(p.preset, mean_of(report, feature, p.preset));
    checks.push_back(ordering(fmt::format("{} (`{}`)", what, feature), std::move(values), direction));
  };
  feature_check("more gum force", "gum_force_mean_N", Direction::increasing);
  feature_check("more pitch repositions", "pitch_peaks", Direction::increasing);
  feature_check("more yaw repositions", "yaw_peaks", Direction::increasing);
  feature_check("longer", "trial_time_s", Direction::increasing);
  feature_check("more attempts", "attempts", Direction::increasing);
  feature_check("lower mean glottic opening", "glottic_open_mean_pct", Direction::decreasing);
  feature_check("max glottic opening never above the expert's", "glottic_open_max_pct", Direction::not_above_expert);
  std::vector<std::pair<std::string, double>> trachea;
  for (const PresetSummary& p : report.presets) trachea.emplace_back(p.preset, trachea_share(p));
  checks.push_back(ordering("fewer tubes in the trachea (share of trials)", std::move(trachea), Direction::decreasing));
  return checks;
}

PresetSummary summarise_preset(const PresetTrials& preset) {
  PresetSummary summary;
  summary.preset = preset.preset;
  summary.trials = static_cast<int>(preset.trials.size());
  for (const char* outcome : {"trachea", "esophagus", "none", "aborted"}) summary.outcomes[outcome] = 0;
  for (const RealismTrial& trial : preset.trials) {
    ++summary.outcomes[trial.outcome];
    if (trial.score)
      ++summary.scores[*trial.score];
    else
      ++summary.unscored;
  }
  return summary;
}
}  // namespace

SeedTable parse_seed_table(std::string_view json_text, const std::string& source) {
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(json_text);
  } catch (const nlohmann::json::parse_error& e) {
    throw eti::Error(fmt::format("{}: not JSON ({})", source, e.what()));
  }
  SeedTable table;
  table.source = string_member(json, "source", source);
  table.table = string_member(json, "table", source);
  table.table_line = static_cast<int>(number_member(json, "table_line", source));
  const nlohmann::json& conditions = member(json, "conditions", source);
  if (!conditions.is_object() || conditions.empty())
    throw eti::Error(fmt::format("{}: 'conditions' must be an object of condition ids", source));
  for (const auto& item : conditions.items())
    table.conditions[item.key()] = string_member(conditions, item.key().c_str(), source);
  const nlohmann::json& rows = member(json, "rows", source);
  if (!rows.is_array() || rows.empty()) throw eti::Error(fmt::format("{}: 'rows' must be a nonempty array", source));
  for (std::size_t k = 0; k < rows.size(); ++k) {
    SeedRow row = parse_row(rows[k], table, fmt::format("{}: rows[{}]", source, k));
    for (const SeedRow& earlier : table.rows)
      if (earlier.feature == row.feature)
        throw eti::Error(fmt::format("{}: rows[{}]: feature '{}' is listed twice", source, k, row.feature));
    table.rows.push_back(std::move(row));
  }
  return table;
}

const SeedTable& seed_table_5_5() {
  static const SeedTable table =
      parse_seed_table(eti::schema::embedded_text("seed-table-5.5.json"), "bench/realism/seed-table-5.5.json");
  return table;
}

std::string seed_condition(std::string_view scene) {
  if (scene == "term-default" || scene == "term-coarse") return "2";
  if (scene == "preterm-difficult") return "3";
  throw eti::Error(fmt::format(
      "scene '{}' stands for no condition of the seed's table (term-default, term-coarse, preterm-difficult)", scene));
}

Sample summarise(const std::vector<double>& values) {
  Sample sample;
  sample.n = static_cast<int>(values.size());
  if (values.empty()) return sample;
  double sum = 0.0;
  for (double v : values) sum += v;
  const double mean = sum / sample.n;
  sample.mean = mean;
  if (sample.n < 2) return sample;
  double squares = 0.0;
  for (double v : values) squares += (v - mean) * (v - mean);
  sample.sd = std::sqrt(squares / (sample.n - 1));
  return sample;
}

int RealismReport::z_passes() const {
  return static_cast<int>(std::count_if(rows.begin(), rows.end(), [](const RealismRow& r) { return r.z_pass; }));
}
int RealismReport::spread_passes() const {
  return static_cast<int>(
      std::count_if(rows.begin(), rows.end(), [](const RealismRow& r) { return r.spread_pass.value_or(false); }));
}
int RealismReport::spreads_judged() const {
  return static_cast<int>(
      std::count_if(rows.begin(), rows.end(), [](const RealismRow& r) { return r.spread_pass.has_value(); }));
}
int RealismReport::orderings_holding() const {
  return static_cast<int>(
      std::count_if(orderings.begin(), orderings.end(), [](const OrderingCheck& c) { return c.holds; }));
}

RealismReport realism(const SeedTable& seed, const std::string& scene, const std::vector<PresetTrials>& presets) {
  std::vector<PresetTrials> ordered = presets;
  for (const PresetTrials& p : ordered)
    if (!preset_rank(p.preset))
      throw eti::Error(fmt::format("unknown preset '{}' (expert, intermediate, novice)", p.preset));
  std::stable_sort(ordered.begin(), ordered.end(), [](const PresetTrials& a, const PresetTrials& b) {
    return *preset_rank(a.preset) < *preset_rank(b.preset);
  });
  RealismReport report;
  report.scene = scene;
  report.condition = seed_condition(scene);
  if (!seed.conditions.contains(report.condition))
    throw eti::Error(fmt::format("the seed table has no condition ({})", report.condition));
  report.condition_text = seed.conditions.at(report.condition);
  for (const SeedRow& row : seed.rows) report.rows.push_back(compare_row(row, report.condition, ordered));
  for (const PresetTrials& p : ordered) report.presets.push_back(summarise_preset(p));
  report.orderings = gradient(report);
  return report;
}
}  // namespace eti::bench
