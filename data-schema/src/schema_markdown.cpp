#include <fmt/format.h>

#include <algorithm>

#include "eti/schema/trial_log.hpp"
#include "trial_log_h5.hpp"

namespace eti::schema {
namespace {
using nlohmann::json;

std::string shape_text(const json& shape) {
  std::string text = "[";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i > 0) text += ", ";
    text += shape[i].is_string() ? shape[i].get<std::string>() : std::to_string(shape[i].get<long long>());
  }
  return text + "]";
}

std::string rules_text(const json& dataset) {
  std::vector<std::string> rules;
  if (dataset.contains("monotonic"))
    rules.push_back(dataset.at("monotonic") == "increasing" ? "strictly increasing" : "non-decreasing");
  if (dataset.value("finite", false)) rules.emplace_back("finite");
  if (dataset.contains("coupling"))
    rules.push_back(fmt::format("{} coupling only", dataset.at("coupling").get<std::string>()));
  if (dataset.contains("enum")) rules.push_back("enum " + dataset.at("enum").get<std::string>());
  if (dataset.contains("range"))
    rules.push_back(
        fmt::format("in [{}, {}]", dataset.at("range")[0].get<double>(), dataset.at("range")[1].get<double>()));
  std::string text;
  for (size_t i = 0; i < rules.size(); ++i) text += (i > 0 ? ", " : "") + rules[i];
  return text;
}
}  // namespace

std::string trial_log_schema_markdown() {
  const json& schema = trial_log_schema();
  std::string out;
  out += fmt::format("Schema `{}`, version **{}**. {}\n\n", schema.at("schema").get<std::string>(),
                     schema.at("version").get<std::string>(), schema.at("version_rule").get<std::string>());
  out += "### Root attributes\n\n| attribute | dtype | required | rule |\n|---|---|---|---|\n";
  for (const json& attribute : schema.at("root_attributes"))
    out += fmt::format("| `{}` | {} | {} | {} |\n", attribute.at("name").get<std::string>(),
                       attribute.at("dtype").get<std::string>(), attribute.value("required", false) ? "yes" : "no",
                       attribute.contains("equals") ? "= `" + attribute.at("equals").get<std::string>() + "`"
                                                    : attribute.value("description", ""));
  out += "\n### Dimensions\n\n| name | scope | meaning |\n|---|---|---|\n";
  for (const auto& [name, dimension] : schema.at("dimensions").items())
    out +=
        fmt::format("| `{}` | {} | {} |\n", name, dimension.value("scope", "file"), dimension.value("description", ""));
  for (const json& group : schema.at("groups")) {
    const std::string required = group.value("required", false) ? "required" : "optional";
    out += fmt::format("\n### `/{}` ({})\n\n{}\n", group.at("path").get<std::string>(), required,
                       group.value("description", ""));
    if (group.contains("missing_message"))
      out += fmt::format("\nWhen absent: warning \"{}\".\n", group.at("missing_message").get<std::string>());
    if (group.contains("attributes")) {
      out += "\n| attribute | dtype | required | meaning |\n|---|---|---|---|\n";
      for (const json& attribute : group.at("attributes")) {
        std::string meaning = attribute.value("description", "");
        if (attribute.contains("equals")) meaning = "= `" + attribute.at("equals").get<std::string>() + "`";
        if (attribute.contains("one_of")) meaning = "one of " + attribute.at("one_of").dump();
        if (attribute.contains("range"))
          meaning += fmt::format("{}in [{}, {}]", meaning.empty() ? "" : "; ", attribute.at("range")[0].get<double>(),
                                 attribute.at("range")[1].get<double>());
        out += fmt::format("| `{}` | {} | {} | {} |\n", attribute.at("name").get<std::string>(),
                           attribute.at("dtype").get<std::string>(), attribute.value("required", false) ? "yes" : "no",
                           meaning);
      }
    }
    if (group.contains("slices")) {
      const json& slices = group.at("slices");
      out += fmt::format("\nRule: `{}` + `{}` of every row lie inside `{}` ({}).\n",
                         slices.at("offset").get<std::string>(), slices.at("size").get<std::string>(),
                         slices.at("within").get<std::string>(), slices.value("description", ""));
    }
    if (group.contains("datasets")) {
      out += "\n| dataset | dtype | shape | units | required | rules | meaning |\n|---|---|---|---|---|---|---|\n";
      for (const json& dataset : group.at("datasets"))
        out += fmt::format("| `{}` | {} | {} | `{}` | {} | {} | {} |\n", dataset.at("name").get<std::string>(),
                           dataset.at("dtype").get<std::string>(), shape_text(dataset.at("shape")),
                           dataset.at("units").get<std::string>(), dataset.value("required", false) ? "yes" : "no",
                           rules_text(dataset), dataset.value("description", ""));
    }
  }
  out += "\n### Enumerations\n";
  for (const auto& [name, table] : schema.at("enums").items()) {
    out += fmt::format("\n`{}`: ", name);
    std::vector<std::pair<int, std::string>> entries;
    for (const auto& [code, label] : table.items()) entries.emplace_back(std::stoi(code), label.get<std::string>());
    std::sort(entries.begin(), entries.end());
    for (size_t i = 0; i < entries.size(); ++i)
      out += fmt::format("{}{} = `{}`", i == 0 ? "" : ", ", entries[i].first, entries[i].second);
    out += "\n";
  }
  return out;
}
}  // namespace eti::schema
