// parse_csv_records: RFC 4180 records with the file line each starts on, for files whose header is optional.
#include <gtest/gtest.h>

#include "eti/common/csv.hpp"
#include "eti/common/error.hpp"

namespace eti {
namespace {
TEST(CsvRecords, RecordsKeepTheirFileLineAcrossBlankLinesAndQuotedNewlines) {
  const std::vector<CsvRecord> records = parse_csv_records("a,b\n\n\"two\nlines\",x\r\n1,\n", "t.csv");
  ASSERT_EQ(records.size(), 3u);
  EXPECT_EQ(records[0].line, 1u);
  EXPECT_EQ(records[0].fields, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(records[1].line, 3u);
  EXPECT_EQ(records[1].fields, (std::vector<std::string>{"two\nlines", "x"}));
  EXPECT_EQ(records[2].line, 5u);
  EXPECT_EQ(records[2].fields, (std::vector<std::string>{"1", ""}));
}

TEST(CsvRecords, AnUnterminatedQuoteNamesTheSource) {
  try {
    parse_csv_records("1,\"open\n", "pairs.csv");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "pairs.csv: row 1: unterminated quoted field");
  }
}
}  // namespace
}  // namespace eti
