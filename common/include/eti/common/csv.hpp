#pragma once
// The one CSV reader of the project (RFC 4180): a header row and data rows of text fields, with columns selected by
// name; and the quoting of a field for writers.
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace eti {

/// A parsed CSV file. Row numbers in messages are 1-based file lines of records (the header is row 1).
struct CsvTable {
  std::string source;  // file name used in messages
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;

  /// Column index by name; throws eti::Error naming the file and the column when it is missing.
  std::size_t column(std::string_view name) const;
  std::optional<std::size_t> find_column(std::string_view name) const;
  /// 1-based record number of data row `row` (header is record 1).
  static std::size_t record_number(std::size_t row) { return row + 2; }
};

/// One record of a CSV text and the file line it starts on.
struct CsvRecord {
  std::size_t line = 0;
  std::vector<std::string> fields;
};
/// The records of CSV text without a header's meaning (files whose header row is optional); blank lines are no
/// records. Throws eti::Error naming `source` for an unterminated quote.
std::vector<CsvRecord> parse_csv_records(std::string_view text, std::string_view source);

/// Parses CSV text. Rejects duplicated header names, ragged rows and unterminated quotes with a one-line
/// eti::Error naming `source` and the row.
CsvTable parse_csv(std::string_view text, std::string source);
CsvTable read_csv_file(const std::filesystem::path& path);
/// For files written by appending one row at a time (ratings): a last line without its newline is a write cut
/// short by a crash, not a row, and is left out (data-schema/ratings-v1.md).
CsvTable parse_appended_csv(std::string text, std::string source);
CsvTable read_appended_csv_file(const std::filesystem::path& path);

/// Quotes a field for CSV output when it needs it.
std::string csv_field(std::string_view text);

/// Parses a number as written by the features writer: `NA` gives nullopt; anything else must be a whole
/// finite or non-finite decimal number (NaN is returned as NaN so the caller can name it).
std::optional<double> parse_number_or_na(std::string_view text, bool* ok);
}  // namespace eti
