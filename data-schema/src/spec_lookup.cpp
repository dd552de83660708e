#include <fmt/format.h>

#include "eti/common/error.hpp"
#include "eti/schema/trial_log.hpp"
#include "trial_log_h5.hpp"

namespace eti::schema {
namespace {
// True when the '/'-separated `path` matches `pattern`, where a '*' component matches any one component.
bool path_matches(std::string_view pattern, std::string_view path) {
  while (true) {
    const size_t p_end = pattern.find('/');
    const size_t q_end = path.find('/');
    const std::string_view p_part = pattern.substr(0, p_end);
    const std::string_view q_part = path.substr(0, q_end);
    if (p_part != "*" && p_part != q_part) return false;
    if (p_end == std::string_view::npos || q_end == std::string_view::npos)
      return p_end == std::string_view::npos && q_end == std::string_view::npos;
    pattern.remove_prefix(p_end + 1);
    path.remove_prefix(q_end + 1);
  }
}
}  // namespace

const nlohmann::json& group_spec(std::string_view path) {
  for (const nlohmann::json& group : trial_log_schema().at("groups"))
    if (path_matches(group.at("path").get<std::string>(), path)) return group;
  throw Error(fmt::format("the trial-log schema has no group '{}'", path));
}

const nlohmann::json& dataset_spec(std::string_view path) {
  const size_t slash = path.rfind('/');
  if (slash == std::string_view::npos) throw Error(fmt::format("the trial-log schema has no dataset '{}'", path));
  const std::string_view group_path = path.substr(0, slash);
  const std::string_view name = path.substr(slash + 1);
  for (const nlohmann::json& group : trial_log_schema().at("groups")) {
    if (!path_matches(group.at("path").get<std::string>(), group_path) || !group.contains("datasets")) continue;
    for (const nlohmann::json& dataset : group.at("datasets"))
      if (dataset.at("name").get<std::string>() == name) return dataset;
  }
  throw Error(fmt::format("the trial-log schema has no dataset '{}'", path));
}
}  // namespace eti::schema
