#include "eti/schema/features_spec.hpp"

#include <nlohmann/json.hpp>

#include "eti/schema/trial_log.hpp"

namespace eti::schema {
namespace {
const nlohmann::json* column_spec(std::string_view column) {
  static const nlohmann::json spec = nlohmann::json::parse(embedded_text("features-v1.json"));
  for (const nlohmann::json& c : spec.at("columns"))
    if (c.at("name").get<std::string>() == column) return &c;
  return nullptr;
}
}  // namespace

std::string feature_label(std::string_view column) {
  const nlohmann::json* spec = column_spec(column);
  return spec ? spec->at("label").get<std::string>() : std::string(column);
}

std::string feature_unit(std::string_view column) {
  const nlohmann::json* spec = column_spec(column);
  return spec ? spec->at("unit").get<std::string>() : std::string();
}
}  // namespace eti::schema
