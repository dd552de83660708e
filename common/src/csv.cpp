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

namespace {
// RFC 4180 records of `text` with the file line each starts on; blank lines are no records.
class RecordSplitter {
 public:
  explicit RecordSplitter(std::string_view source) : source_(source) {}

  std::vector<CsvRecord> split(std::string_view text) {
    if (text.size() >= 3 && static_cast<unsigned char>(text[0]) == 0xEF &&
        static_cast<unsigned char>(text[1]) == 0xBB && static_cast<unsigned char>(text[2]) == 0xBF)
      text.remove_prefix(3);  // UTF-8 byte-order mark
    for (std::size_t i = 0; i < text.size(); ++i) {
      const char c = text[i];
      if (in_quotes_) {
        if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') {
          field_.push_back('"');
          ++i;
        } else if (c == '"') {
          in_quotes_ = false;
        } else {
          line_ += c == '\n' ? 1 : 0;
          field_.push_back(c);
        }
      } else if (c == '"' && !field_started_ && field_.empty()) {
        in_quotes_ = field_started_ = true;
      } else if (c == ',') {
        end_field();
      } else if (c == '\n' || c == '\r') {
        if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
        end_record();
      } else {
        field_.push_back(c);
        field_started_ = true;
      }
    }
    if (in_quotes_) throw Error(fmt::format("{}: row {}: unterminated quoted field", source_, record_number_));
    if (field_started_ || !field_.empty() || !record_.fields.empty()) end_record();
    return std::move(records_);
  }

 private:
  void end_field() {
    record_.fields.push_back(std::move(field_));
    field_.clear();
    field_started_ = false;
  }
  void end_record() {
    end_field();
    const bool blank = record_.fields.size() == 1 && record_.fields[0].empty();
    if (!blank) records_.push_back(std::move(record_));
    record_ = CsvRecord{++line_, {}};
    ++record_number_;
  }

  std::string_view source_;
  std::vector<CsvRecord> records_;
  CsvRecord record_{1, {}};
  std::string field_;
  bool in_quotes_ = false, field_started_ = false;
  std::size_t line_ = 1, record_number_ = 1;
};
}  // namespace

std::vector<CsvRecord> parse_csv_records(std::string_view text, std::string_view source) {
  return RecordSplitter(source).split(text);
}

CsvTable parse_csv(std::string_view text, std::string source) {
  CsvTable table;
  table.source = std::move(source);
  std::vector<CsvRecord> records = parse_csv_records(text, table.source);
  if (records.empty()) throw Error(fmt::format("{}: empty file (no header row)", table.source));
  table.header = std::move(records.front().fields);
  std::set<std::string> seen;
  for (const std::string& name : table.header)
    if (!seen.insert(name).second) throw Error(fmt::format("{}: duplicated column '{}'", table.source, name));
  for (std::size_t r = 1; r < records.size(); ++r) table.rows.push_back(std::move(records[r].fields));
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
