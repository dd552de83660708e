// eti compare --by condition A B --features features.csv [--resamples N] [--seed S]: the seed's tables 5.4-5.6
// for two conditions (mean ± SD per condition, bootstrap paired mean test over subjects).
#include <iostream>
#include <limits>

#include "eti/cohort/compare.hpp"
#include "eti/cohort/warnings.hpp"
#include "eti/common/atomic_file.hpp"
#include "eti/features/features_csv.hpp"
#include "registry.hpp"

namespace {
struct Options {
  std::string by = "condition", features, out;
  std::vector<std::string> levels;
  int resamples = 10000;
  std::uint64_t seed = 20261212;
};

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
  c->callback([o] {
    const auto rows = eti::features::parse_features_csv(eti::read_text_file(o->features));
    const eti::cohort::CompareOptions options{o->by, o->levels[0], o->levels[1], o->resamples, o->seed};
    const auto comparison = eti::cohort::compare_conditions(rows, options);
    const std::string table = eti::cohort::comparison_table(comparison, options);
    std::cout << table;
    if (const std::string warning = eti::cohort::comparison_warning(comparison); !warning.empty())
      std::cerr << "eti compare: warning: " << warning << "\n";
    if (!o->out.empty()) eti::write_text_atomically(o->out, table);
  });
});
}  // namespace
