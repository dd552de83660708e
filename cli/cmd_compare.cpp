// eti compare --by condition A B --features features.csv [--resamples N] [--seed S]: the seed's tables 5.4-5.6
// for two conditions (mean ± SD per condition, bootstrap paired mean test over subjects).
#include <cmath>
#include <iostream>
#include <limits>

#include "eti/cohort/compare.hpp"
#include "eti/cohort/warnings.hpp"
#include "eti/common/atomic_file.hpp"
#include "eti/features/features_csv.hpp"
#include "json_summary.hpp"
#include "registry.hpp"

namespace {
struct Options {
  std::string by = "condition", features, out;
  std::vector<std::string> levels;
  int resamples = 10000;
  std::uint64_t seed = 20261212;
  bool json = false;
};

nlohmann::ordered_json compare_json(const Options& o, const std::vector<eti::cohort::FeatureComparison>& comparison,
                                    const std::string& warning) {
  using eti::cli::number_or_null;
  nlohmann::ordered_json features = nlohmann::ordered_json::array();
  for (const eti::cohort::FeatureComparison& f : comparison)
    features.push_back({{"feature", f.feature},
                        {"unit", f.unit},
                        {"trials_a", f.trials_a},
                        {"trials_b", f.trials_b},
                        {"mean_a", number_or_null(f.mean_a)},
                        {"sd_a", number_or_null(f.sd_a)},
                        {"mean_b", number_or_null(f.mean_b)},
                        {"sd_b", number_or_null(f.sd_b)},
                        {"paired_subjects", f.paired_subjects},
                        {"mean_difference", number_or_null(f.mean_difference)},
                        {"p", number_or_null(f.p.value_or(NAN))}});
  return {{"features_path", o.features},
          {"by", o.by},
          {"level_a", o.levels[0]},
          {"level_b", o.levels[1]},
          {"resamples", o.resamples},
          {"seed", o.seed},
          {"output_path", o.out.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(o.out)},
          {"comparisons", features},
          {"warning", warning.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(warning)}};
}

const eti::cli::Registration registration("compare", [](CLI::App& root) {
  auto o = std::make_shared<Options>();
  CLI::App* c =
      root.add_subcommand("compare", "Compare two conditions per feature (bootstrap paired test over subjects)");
  c->add_option("levels", o->levels, "the two levels A B")->expected(2)->required();
  c->add_option("--by", o->by, "id column: condition, session_id or outcome")->capture_default_str();
  c->add_option("--features", o->features, "features CSV (e.g. OUT/features.csv of eti cohort)")->required();
  c->add_option("--resamples", o->resamples, "bootstrap resamples")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000000));
  c->add_option("--seed", o->seed, "bootstrap seed")
      ->capture_default_str()
      ->check(eti::cli::whole_number_in(0, std::numeric_limits<long long>::max()));
  c->add_option("-o,--output", o->out, "also write the table to this file");
  eti::cli::add_json_flag(*c, o->json);
  c->callback([o] {
    const auto rows = eti::features::parse_features_csv(eti::read_text_file(o->features));
    const eti::cohort::CompareOptions options{o->by, o->levels[0], o->levels[1], o->resamples, o->seed};
    const auto comparison = eti::cohort::compare_conditions(rows, options);
    const std::string table = eti::cohort::comparison_table(comparison, options);
    const std::string warning = eti::cohort::comparison_warning(comparison);
    if (!o->json) std::cout << table;
    if (!warning.empty()) std::cerr << "eti compare: warning: " << warning << "\n";
    if (!o->out.empty()) eti::write_text_atomically(o->out, table);
    if (o->json) eti::cli::print_json(compare_json(*o, comparison, warning));
  });
});
}  // namespace
