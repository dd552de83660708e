#include "suggestions.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <numeric>

namespace eti::cli {
namespace {
// Levenshtein distance.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  std::iota(row.begin(), row.end(), 0);
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::optional<std::string> closest(const std::string& word, const std::vector<std::string>& names) {
  constexpr std::size_t kMaxEdits = 2;
  std::optional<std::string> best;
  std::size_t best_distance = kMaxEdits + 1;
  for (const std::string& name : names)
    if (const std::size_t d = edit_distance(word, name); d < best_distance) best_distance = d, best = name;
  return best;
}

std::vector<std::string> subcommand_names(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    names.push_back(sub->get_name());
  return names;
}

std::vector<std::string> long_option_names(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::Option* option : app.get_options())
    for (const std::string& name : option->get_lnames()) names.push_back("--" + name);
  return names;
}

const CLI::App* subcommand_named(const CLI::App& app, const std::string& name) {
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    if (sub->check_name(name)) return sub;
  return nullptr;
}

bool takes_positionals(const CLI::App& app) {
  const auto options = app.get_options();
  return std::any_of(options.begin(), options.end(), [](const CLI::Option* o) { return o->get_positional(); });
}

std::string unknown_command(const std::string& path, const std::string& word, const CLI::App& app) {
  const std::string prefix = path.empty() ? "" : path + " ";
  if (const auto name = closest(word, subcommand_names(app)))
    return fmt::format("eti: error: unknown command '{}{}'; did you mean '{}{}'?", prefix, word, prefix, *name);
  return fmt::format("eti: error: unknown command '{}{}' (eti {}--help lists them)", prefix, word, prefix);
}

std::string unknown_option(const std::string& path, const std::string& option, const CLI::App& app) {
  const std::string command = path.empty() ? "eti" : "eti " + path;
  if (const auto name = closest(option, long_option_names(app)))
    return fmt::format("{}: error: unknown option '{}'; did you mean '{}'?", command, option, *name);
  return fmt::format("{}: error: unknown option '{}' ({} --help lists them)", command, option, command);
}
}  // namespace

std::optional<std::string> misspelled_word(const CLI::App& root, const std::vector<std::string>& args) {
  const CLI::App* app = &root;
  std::string path;
  bool after_value_option = false;  // the words after an option taking values may be its values
  for (const std::string& word : args) {
    if (word == "--") return std::nullopt;
    if (word.rfind("--", 0) == 0) {
      const std::string option = word.substr(0, word.find('='));
      const CLI::Option* known = app->get_option_no_throw(option);
      if (known == nullptr && option != "--help" && option != "--version") return unknown_option(path, option, *app);
      after_value_option = known != nullptr && known->get_items_expected_max() > 0 && option.size() == word.size();
      continue;
    }
    if (word.rfind('-', 0) == 0) {
      after_value_option = true;  // a short option: its value may follow
      continue;
    }
    if (const CLI::App* sub = subcommand_named(*app, word); sub != nullptr && !after_value_option) {
      app = sub;
      path += (path.empty() ? "" : " ") + word;
      continue;
    }
    if (!after_value_option && !takes_positionals(*app) && !subcommand_names(*app).empty())
      return unknown_command(path, word, *app);
  }
  return std::nullopt;
}
}  // namespace eti::cli
