#include "eti/features/features_csv.hpp"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "eti/common/csv.hpp"
#include "eti/common/error.hpp"

namespace eti::features {
namespace {
std::string number_text(const std::optional<double>& value) { return value ? fmt::format("{}", *value) : "NA"; }

std::optional<double> parse_number(const std::string& text, std::size_t record, std::string_view column) {
  bool ok = false;
  const std::optional<double> value = parse_number_or_na(text, &ok);
  if (!ok || (value && !std::isfinite(*value)))
    throw Error(fmt::format("features CSV row {}: column {}: '{}' is not a number or NA", record, column, text));
  return value;
}

// Inverse of FeatureRow::na_reasons_text: "name: reason; ..." when every item names an NA feature, else a log error.
void parse_reasons(FeatureRow& row, const std::string& text) {
  std::array<std::string, kFeatureCount> reasons{};
  std::size_t start = 0;
  bool per_feature = !text.empty();
  while (per_feature && start < text.size()) {
    std::size_t end = text.find("; ", start);
    if (end == std::string::npos) end = text.size();
    const std::string item = text.substr(start, end - start);
    const std::size_t colon = item.find(": ");
    const auto feature = colon == std::string::npos ? std::nullopt : feature_by_name(item.substr(0, colon));
    if (!feature || row[*feature]) {
      per_feature = false;
      break;
    }
    reasons[static_cast<std::size_t>(*feature)] = item.substr(colon + 2);
    start = end + 2;
  }
  if (per_feature) {
    row.na_reasons = reasons;
  } else if (!text.empty()) {
    row.log_error = text;
    for (std::size_t i = 0; i < kFeatureCount; ++i)
      if (!row.values[i]) row.na_reasons[i] = "log unreadable";
  }
}
}  // namespace

std::string features_csv(const std::vector<FeatureRow>& rows) {
  std::string out;
  for (std::string_view id : kIdColumns) out += fmt::format("{},", id);
  for (const FeatureColumn& column : kFeatureColumns) out += fmt::format("{},", column.name);
  out += "na_reasons\n";
  for (const FeatureRow& row : rows) {
    for (const std::string* id :
         {&row.trial_id, &row.subject_id, &row.session_id, &row.condition, &row.outcome, &row.features_version})
      out += csv_field(*id) + ',';
    for (const auto& value : row.values) out += number_text(value) + ',';
    out += csv_field(row.na_reasons_text()) + '\n';
  }
  return out;
}

std::vector<FeatureRow> parse_features_csv(std::string_view text) {
  const CsvTable csv = parse_csv(text, "features CSV");
  const auto index = [&](std::string_view name) { return csv.column(name); };
  std::vector<FeatureRow> rows;
  for (std::size_t r = 0; r < csv.rows.size(); ++r) {
    const std::vector<std::string>& record = csv.rows[r];
    const std::size_t number = CsvTable::record_number(r);
    FeatureRow row;
    row.trial_id = record[index("trial_id")];
    row.subject_id = record[index("subject_id")];
    row.session_id = record[index("session_id")];
    row.condition = record[index("condition")];
    row.outcome = record[index("outcome")];
    row.features_version = record[index("features_version")];
    for (std::size_t i = 0; i < kFeatureCount; ++i)
      row.values[i] = parse_number(record[index(kFeatureColumns[i].name)], number, kFeatureColumns[i].name);
    parse_reasons(row, record[index("na_reasons")]);
    rows.push_back(std::move(row));
  }
  return rows;
}

std::string features_json(const std::vector<FeatureRow>& rows) {
  nlohmann::json columns = nlohmann::json::array();
  for (const FeatureColumn& column : kFeatureColumns)
    columns.push_back({{"name", std::string(column.name)}, {"unit", std::string(column.unit)}});
  nlohmann::json trials = nlohmann::json::array();
  for (const FeatureRow& row : rows) {
    nlohmann::json features = nlohmann::json::object(), reasons = nlohmann::json::object();
    for (std::size_t i = 0; i < kFeatureCount; ++i) {
      const std::string name(kFeatureColumns[i].name);
      features[name] = row.values[i] ? nlohmann::json(*row.values[i]) : nlohmann::json(nullptr);
      if (!row.values[i]) reasons[name] = row.na_reasons[i];
    }
    nlohmann::json trial = {{"source", row.source},
                            {"trial_id", row.trial_id},
                            {"subject_id", row.subject_id},
                            {"session_id", row.session_id},
                            {"condition", row.condition},
                            {"outcome", row.outcome},
                            {"features_version", row.features_version},
                            {"features", features},
                            {"na_reasons", reasons}};
    if (!row.log_error.empty()) trial["log_error"] = row.log_error;
    trials.push_back(std::move(trial));
  }
  const nlohmann::json document = {
      {"features_version", std::string(kFeaturesVersion)}, {"columns", columns}, {"trials", trials}};
  return document.dump(2);
}
}  // namespace eti::features
