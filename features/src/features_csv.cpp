#include "eti/features/features_csv.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <map>

#include "eti/common/error.hpp"

namespace eti::features {
namespace {
std::string csv_field(std::string_view field) {
  if (field.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(field);
  std::string out = "\"";
  for (char c : field) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + '"';
}

std::string number_text(const std::optional<double>& value) { return value ? fmt::format("{}", *value) : "NA"; }

// RFC 4180 records: fields separated by ',', records by CRLF or LF, quotes doubled inside quoted fields.
std::vector<std::vector<std::string>> parse_records(std::string_view text) {
  std::vector<std::vector<std::string>> records;
  std::vector<std::string> record;
  std::string field;
  bool in_quotes = false, field_started = false;
  std::size_t line = 1;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_quotes) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        in_quotes = false;
      } else {
        if (c == '\n') ++line;
        field += c;
      }
    } else if (c == '"' && field.empty() && !field_started) {
      in_quotes = field_started = true;
    } else if (c == ',') {
      record.push_back(std::move(field));
      field.clear();
      field_started = false;
    } else if (c == '\n' || c == '\r') {
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      record.push_back(std::move(field));
      records.push_back(std::move(record));
      record.clear();
      field.clear();
      field_started = false;
      ++line;
    } else {
      field += c;
      field_started = true;
    }
  }
  if (in_quotes) throw Error(fmt::format("features CSV: unterminated quoted field at line {}", line));
  if (field_started || !field.empty() || !record.empty()) {
    record.push_back(std::move(field));
    records.push_back(std::move(record));
  }
  return records;
}

std::optional<double> parse_number(const std::string& text, std::size_t line, std::string_view column) {
  if (text == "NA") return std::nullopt;
  double value = 0.0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(value))
    throw Error(fmt::format("features CSV line {}: column {}: '{}' is not a number or NA", line, column, text));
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
  const auto records = parse_records(text);
  if (records.empty()) throw Error("features CSV: empty (no header)");
  std::map<std::string, std::size_t> column_of;
  for (std::size_t c = 0; c < records[0].size(); ++c)
    if (!column_of.emplace(records[0][c], c).second)
      throw Error(fmt::format("features CSV: duplicated column '{}'", records[0][c]));
  auto index = [&](std::string_view name) {
    auto it = column_of.find(std::string(name));
    if (it == column_of.end()) throw Error(fmt::format("features CSV: missing column '{}'", name));
    return it->second;
  };
  std::vector<FeatureRow> rows;
  for (std::size_t r = 1; r < records.size(); ++r) {
    const auto& record = records[r];
    const std::size_t line = r + 1;
    if (record.size() == 1 && record[0].empty()) continue;  // blank line
    if (record.size() != records[0].size())
      throw Error(
          fmt::format("features CSV line {}: {} fields, header has {}", line, record.size(), records[0].size()));
    FeatureRow row;
    row.trial_id = record[index("trial_id")];
    row.subject_id = record[index("subject_id")];
    row.session_id = record[index("session_id")];
    row.condition = record[index("condition")];
    row.outcome = record[index("outcome")];
    row.features_version = record[index("features_version")];
    for (std::size_t i = 0; i < kFeatureCount; ++i)
      row.values[i] = parse_number(record[index(kFeatureColumns[i].name)], line, kFeatureColumns[i].name);
    parse_reasons(row, record[index("na_reasons")]);
    rows.push_back(std::move(row));
  }
  return rows;
}

nlohmann::json features_json(const std::vector<FeatureRow>& rows) {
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
  return {{"features_version", std::string(kFeaturesVersion)}, {"columns", columns}, {"trials", trials}};
}
}  // namespace eti::features
