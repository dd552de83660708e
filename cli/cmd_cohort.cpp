// eti cohort DIR... --model M.json [--ratings R.csv ...] -o OUT/ [--shard I/N] [--workers N]
// eti cohort merge SHARD_DIR... --model M.json [--ratings R.csv ...] -o OUT/
#include <fmt/format.h>
#include <unistd.h>

#include <iostream>
#include <limits>
#include <memory>

#include "eti/cohort/cohort.hpp"
#include "eti/common/error.hpp"
#include "eti/features/plot.hpp"
#include "json_summary.hpp"
#include "progress.hpp"
#include "registry.hpp"

namespace {
struct Options {
  std::vector<std::string> inputs;
  std::string model, out, cache, shard, compare_by;
  std::vector<std::string> ratings, compare_levels, shard_dirs;
  unsigned workers = 2;
  double gum_force_limit_N = 10.0;
  int resamples = 10000;
  std::uint64_t seed = 20261212;
  bool no_report = false;
  bool progress = false;
  bool json = false;
};

eti::cohort::CohortOptions to_options(const Options& o) {
  eti::cohort::CohortOptions c;
  for (const auto& i : o.inputs) c.inputs.emplace_back(i);
  c.model = o.model;
  for (const auto& r : o.ratings) c.ratings.emplace_back(r);
  c.out = o.out;
  if (!o.cache.empty()) c.cache = o.cache;
  c.workers = std::max(1u, o.workers);
  if (!o.shard.empty()) c.shard = eti::cohort::parse_shard(o.shard);
  c.gum_force_limit_N = o.gum_force_limit_N;
  c.report = !o.no_report;
  if (!o.compare_by.empty()) {
    if (o.compare_levels.size() != 2) throw eti::Error("--compare-by needs --compare A B (two levels)");
    c.compare =
        eti::cohort::CompareOptions{o.compare_by, o.compare_levels[0], o.compare_levels[1], o.resamples, o.seed};
  }
  // One progress line over the logs (cached ones count as done); made at the first report, which knows the total.
  auto line = std::make_shared<std::unique_ptr<eti::cli::Progress>>();
  c.progress = [line, forced = o.progress](std::size_t done, std::size_t total, std::size_t) {
    if (!*line) *line = std::make_unique<eti::cli::Progress>("eti cohort", "logs", static_cast<double>(total), forced);
    (*line)->update(static_cast<double>(done));
    if (done == total) (*line)->finish();
  };
  return c;
}

// The files of data-schema/cohort-outputs-v1.md that the run left in `out`, by name.
nlohmann::ordered_json output_files(const std::string& out) {
  nlohmann::ordered_json files = nlohmann::ordered_json::object();
  for (const char* name : {"features.csv", "scores.csv", "trainees.csv", "flags.csv", "agreement.csv", "compare.txt",
                           "report.html", "run.json", "shard.json"})
    if (std::filesystem::exists(std::filesystem::path(out) / name))
      files[name] = (std::filesystem::path(out) / name).string();
  return files;
}

void print_summary(const eti::cohort::CohortSummary& s, const std::string& out, bool json) {
  for (const std::string& warning : s.warnings) std::cerr << "eti cohort: warning: " << warning << "\n";
  if (json)
    return eti::cli::print_json({{"output_path", out},
                                 {"logs", s.logs},
                                 {"cached", s.cached},
                                 {"extracted", s.extracted},
                                 {"unreadable", s.unreadable},
                                 {"scored", s.scored},
                                 {"warnings", s.warnings},
                                 {"files", output_files(out)}});
  std::cout << fmt::format("cohort: {} logs ({} from cache, {} extracted, {} unreadable), {} scored -> {}\n", s.logs,
                           s.cached, s.extracted, s.unreadable, s.scored, out);
}

void add_common(CLI::App* c, Options& o) {
  c->add_option("--model", o.model, "scoring model JSON");
  c->add_option("--ratings", o.ratings, "ratings CSV(s) (any number of raters)");
  c->add_option("-o,--output", o.out, "output folder (required)");
  c->add_option("--gum-force-limit", o.gum_force_limit_N, "flag trials with gum_force_max_N above this [N]")
      ->check(eti::cli::finite_in(0, 1000, "N"))
      ->capture_default_str();
  c->add_option("--compare-by", o.compare_by, "id column for a condition comparison in the report");
  c->add_option("--compare", o.compare_levels, "the two levels to compare (A B)")->expected(2);
  c->add_option("--resamples", o.resamples, "bootstrap resamples of the comparison")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000000));
  c->add_option("--seed", o.seed, "bootstrap seed")
      ->capture_default_str()
      ->check(eti::cli::whole_number_in(0, std::numeric_limits<long long>::max()));
  c->add_flag("--no-report", o.no_report, "skip report.html");
  c->add_flag("--progress", o.progress, "show progress on stderr also when it is not a terminal");
  eti::cli::add_json_flag(*c, o.json);
}

const eti::cli::Registration registration("cohort", [](CLI::App& root) {
  auto o = std::make_shared<Options>();
  auto m = std::make_shared<Options>();
  CLI::App* c =
      root.add_subcommand("cohort", "Features, scores, trainee summaries and an HTML report for a folder of logs");
  c->require_subcommand(0, 1);
  c->add_option("inputs", o->inputs, "folders (searched for *.h5) or trial logs");
  add_common(c, *o);
  c->add_option("--workers", o->workers, "feature worker processes")->capture_default_str()->check(CLI::Range(1u, 64u));
  c->add_option("--shard", o->shard, "only shard I of N (0-based): features.csv + shard.json for `eti cohort merge`");
  c->add_option("--cache", o->cache, "cache folder (default OUT/cache)");
  CLI::App* merge = c->add_subcommand("merge", "Merge shard folders into the outputs of one run");
  merge->add_option("shards", m->shard_dirs, "shard output folders")->required();
  add_common(merge, *m);
  merge->callback([m] {
    const auto options = to_options(*m);
    if (options.model.empty() || m->out.empty()) throw eti::Error("cohort merge: --model and -o are required");
    std::vector<std::filesystem::path> dirs(m->shard_dirs.begin(), m->shard_dirs.end());
    print_summary(eti::cohort::merge_cohort(dirs, options), m->out, m->json);
    eti::features::release_plot_caches();  // the process ends: leak checkers see only real leaks
  });
  c->callback([o, merge] {
    if (merge->parsed()) return;
    if (o->inputs.empty()) throw eti::Error("cohort: give a folder of trial logs (or `eti cohort merge`)");
    const auto options = to_options(*o);
    if (o->out.empty()) throw eti::Error("cohort: -o OUT is required");
    if (!options.shard && options.model.empty()) throw eti::Error("cohort: --model is required");
    print_summary(eti::cohort::run_cohort(options), o->out, o->json);
    eti::features::release_plot_caches();  // the process ends: leak checkers see only real leaks
  });
});
}  // namespace
