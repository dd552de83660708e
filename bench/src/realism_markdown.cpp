// The markdown of `eti bench realism`: per scene the 16-row comparison with the seed's table, the outcomes and
// scores per preset and the skill gradient.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "eti/bench/realism.hpp"

namespace eti::bench {
namespace {
// Three significant digits, without a trailing exponent for everyday values.
std::string number(double value) {
  if (std::isinf(value)) return value > 0 ? "+inf" : "-inf";
  if (std::isnan(value)) return "NA";
  if (value == 0.0) return "0";
  return fmt::format("{:.3g}", value);
}

std::string mean_sd(const Sample& sample) {
  if (!sample.mean) return "NA";
  if (!sample.sd) return number(*sample.mean);
  return fmt::format("{} ± {}", number(*sample.mean), number(*sample.sd));
}

std::string mark(bool pass) { return pass ? "pass" : "miss"; }

std::string preset_mean(const RealismRow& row, const std::string& preset) {
  const auto found = row.presets.find(preset);
  if (found == row.presets.end()) return "–";
  return found->second.mean ? number(*found->second.mean) : "NA";
}

std::string comparison_table(const RealismReport& report, const SeedTable& seed) {
  std::string text = fmt::format(
      "| feature | unit | seed mean ± SD (table {}, line) | expert mean ± SD | n | z | z within ±1 | SD ratio | "
      "SD ratio in 0.5-2 | intermediate mean | novice mean |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
      seed.table);
  for (const RealismRow& row : report.rows) {
    const std::string z = row.z ? fmt::format("{:+.2f}", *row.z) : "–";
    const std::string spread = row.spread ? number(*row.spread) : "–";
    std::string spread_mark = row.spread_pass ? mark(*row.spread_pass) : "not judged";
    if (!row.spread && row.seed_value.sd > 0 && row.expert.n < 2) spread_mark = "n < 2";
    text += fmt::format("| `{}` | {} | {:g} ± {:g} ({}) | {} | {} | {} | {} | {} | {} | {} | {} |\n", row.seed.feature,
                        row.seed.unit, row.seed_value.mean, row.seed_value.sd, row.seed.line, mean_sd(row.expert),
                        row.expert.n, z, row.z ? mark(row.z_pass) : "–", spread, spread_mark,
                        preset_mean(row, "intermediate"), preset_mean(row, "novice"));
  }
  return text;
}

std::string outcome_table(const RealismReport& report) {
  std::vector<int> levels;
  for (const PresetSummary& p : report.presets)
    for (const auto& entry : p.scores)
      if (std::find(levels.begin(), levels.end(), entry.first) == levels.end()) levels.push_back(entry.first);
  for (int level : {1, 2, 3})  // the seed model's 3-point scale
    if (std::find(levels.begin(), levels.end(), level) == levels.end()) levels.push_back(level);
  std::sort(levels.begin(), levels.end());
  std::string header = "| preset | trials | trachea | esophagus | none | aborted |", rule = "|---|---|---|---|---|---|";
  for (int level : levels) header += fmt::format(" score {} |", level), rule += "---|";
  std::string text = header + " not scored |\n" + rule + "---|\n";
  for (const PresetSummary& p : report.presets) {
    text += fmt::format("| {} | {} |", p.preset, p.trials);
    for (const char* outcome : {"trachea", "esophagus", "none", "aborted"})
      text += fmt::format(" {} |", p.outcomes.at(outcome));
    for (int level : levels) {
      const auto found = p.scores.find(level);
      text += fmt::format(" {} |", found == p.scores.end() ? 0 : found->second);
    }
    text += fmt::format(" {} |\n", p.unscored);
  }
  return text;
}

std::string ordering_table(const RealismReport& report) {
  if (report.orderings.empty()) return "Orderings: fewer than two presets recorded.\n";
  std::string header = "| ordering (best first) |", rule = "|---|";
  for (const PresetSummary& p : report.presets) header += fmt::format(" {} |", p.preset), rule += "---|";
  std::string text = header + " holds |\n" + rule + "---|\n";
  for (const OrderingCheck& check : report.orderings) {
    text += fmt::format("| {} |", check.what);
    for (const auto& entry : check.values) text += fmt::format(" {} |", number(entry.second));
    text += fmt::format(" {} |\n", check.holds ? "✓" : "✗");
  }
  return text;
}
}  // namespace

std::string realism_markdown(const RealismReport& report, const SeedTable& seed) {
  std::string text =
      fmt::format("## {}: seed condition ({}), {}\n\n", report.scene, report.condition, report.condition_text);
  text += fmt::format(
      "Seed: table {} of the seed (caption on line {} of `{}`), column condition ({}); the line of each row in "
      "parentheses. Expert: mean ± sample SD over its trials (n: trials with a value); z = (expert mean - seed "
      "mean) / seed SD; SD ratio = expert SD / seed SD (not judged where the seed SD is 0).\n\n",
      seed.table, seed.table_line, seed.source, report.condition);
  text += comparison_table(report, seed);
  const bool expert = std::any_of(report.presets.begin(), report.presets.end(),
                                  [](const PresetSummary& p) { return p.preset == "expert"; });
  if (expert)
    text += fmt::format("\nExpert: {} of {} rows within 1 seed SD; {} of {} judged spreads within 0.5-2x.\n",
                        report.z_passes(), report.rows.size(), report.spread_passes(), report.spreads_judged());
  else
    text += "\nExpert: not recorded (the seed comparison is of the expert preset).\n";
  text +=
      "\nOutcomes and the seed model's scores (`models/seed-table-6.2.json`) per preset:\n\n" + outcome_table(report);
  text += "\nSkill gradient (means per preset):\n\n" + ordering_table(report);
  if (!report.orderings.empty())
    text += fmt::format("\n{} of {} orderings hold.\n", report.orderings_holding(), report.orderings.size());
  return text;
}
}  // namespace eti::bench
