#include "eti/common/csv.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <set>

#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"

namespace eti {

std::optional<std::size_t> CsvTable::find_column(std::string_view name) const {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return i;
  return std::nullopt;
}

std::size_t CsvTable::column(std::string_view name) const {
  if (auto index = find_column(name)) return *index;
  throw Error(fmt::format("{}: missing column '{}'", source, name));
}

CsvTable parse_csv(std::string_view text, std::string source) {
  CsvTable table;
  table.source = std::move(source);
  if (text.size() >= 3 && static_cast<unsigned char>(text[0]) == 0xEF && static_cast<unsigned char>(text[1]) == 0xBB &&
      static_cast<unsigned char>(text[2]) == 0xBF)
    text.remove_prefix(3);  // UTF-8 byte-order mark
  std::vector<std::vector<std::string>> records;
  std::vector<std::string> record;
  std::string field;
  bool in_quotes = false;
  bool field_started = false;
  std::size_t record_number = 1;
  auto end_field = [&] {
    record.push_back(std::move(field));
    field.clear();
    field_started = false;
  };
  auto end_record = [&] {
    end_field();
    const bool blank = record.size() == 1 && record[0].empty();
    if (!blank) records.push_back(std::move(record));
    record.clear();
    ++record_number;
  };
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_quotes) {
      if (c == '"') {
        if (i + 1 < text.size() && text[i + 1] == '"') {
          field.push_back('"');
          ++i;
        } else {
          in_quotes = false;
        }
      } else {
        field.push_back(c);
      }
      continue;
    }
    if (c == '"' && !field_started && field.empty()) {
      in_quotes = true;
      field_started = true;
    } else if (c == ',') {
      end_field();
    } else if (c == '\n' || c == '\r') {
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      end_record();
    } else {
      field.push_back(c);
      field_started = true;
    }
  }
  if (in_quotes) throw Error(fmt::format("{}: row {}: unterminated quoted field", table.source, record_number));
  if (field_started || !field.empty() || !record.empty()) end_record();
  if (records.empty()) throw Error(fmt::format("{}: empty file (no header row)", table.source));
  table.header = std::move(records.front());
  std::set<std::string> seen;
  for (const std::string& name : table.header)
    if (!seen.insert(name).second) throw Error(fmt::format("{}: duplicated column '{}'", table.source, name));
  table.rows.assign(std::make_move_iterator(records.begin() + 1), std::make_move_iterator(records.end()));
  for (std::size_t r = 0; r < table.rows.size(); ++r)
    if (table.rows[r].size() != table.header.size())
      throw Error(fmt::format("{}: row {}: {} fields, header has {}", table.source, CsvTable::record_number(r),
                              table.rows[r].size(), table.header.size()));
  return table;
}

CsvTable read_csv_file(const std::filesystem::path& path) { return parse_csv(read_text_file(path), path.string()); }

CsvTable parse_appended_csv(std::string text, std::string source) {
  const std::size_t last_newline = text.find_last_of('\n');
  if (!text.empty() && text.back() != '\n' && last_newline != std::string::npos) text.resize(last_newline + 1);
  return parse_csv(text, std::move(source));
}

CsvTable read_appended_csv_file(const std::filesystem::path& path) {
  return parse_appended_csv(read_text_file(path), path.string());
}

std::string csv_field(std::string_view text) {
  if (text.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(text);
  std::string quoted = "\"";
  for (char c : text) {
    if (c == '"') quoted.push_back('"');
    quoted.push_back(c);
  }
  quoted.push_back('"');
  return quoted;
}

std::optional<double> parse_number_or_na(std::string_view text, bool* ok) {
  *ok = true;
  while (!text.empty() && text.front() == ' ') text.remove_prefix(1);
  while (!text.empty() && text.back() == ' ') text.remove_suffix(1);
  if (text == "NA") return std::nullopt;
  if (text == "NaN" || text == "nan") return std::nan("");
  double value = 0;
  const char* first = text.data();
  const char* last = text.data() + text.size();
  if (!text.empty() && *first == '+') ++first;
  const auto [end, error] = std::from_chars(first, last, value);
  if (text.empty() || error != std::errc() || end != last) {
    *ok = false;
    return std::nullopt;
  }
  return value;
}
}  // namespace eti
