// A ratings file whose last row was cut short by a crash (no newline) keeps its whole rows; a whole file is read
// as it is.
#include <gtest/gtest.h>

#include "eti/common/atomic_file.hpp"
#include "eti/common/csv.hpp"
#include "eti/common/error.hpp"
#include "trial_log_fixture.hpp"

namespace eti::scoring {
namespace {
TEST(AppendedCsv, ATornLastRowIsLeftOut) {
  test::TempDir dir;
  write_text_atomically(dir / "ratings.csv", "rater_id,trial_id,score,scale\nR1,T1,2,3\nR1,T2,3,3\nR1,T3,");
  const CsvTable table = eti::read_appended_csv_file(dir / "ratings.csv");
  ASSERT_EQ(table.rows.size(), 2U);
  EXPECT_EQ(table.rows[1][1], "T2");
  EXPECT_THROW(eti::read_csv_file(dir / "ratings.csv"), Error) << "the plain reader still refuses a ragged row";
}

TEST(AppendedCsv, AWholeFileIsReadAsItIs) {
  test::TempDir dir;
  write_text_atomically(dir / "ratings.csv", "rater_id,trial_id,score,scale\nR1,T1,2,3\n");
  EXPECT_EQ(eti::read_appended_csv_file(dir / "ratings.csv").rows.size(), 1U);
  write_text_atomically(dir / "header.csv", "rater_id,trial_id,score,scale");
  EXPECT_EQ(eti::read_appended_csv_file(dir / "header.csv").header.size(), 4U) << "a header alone is a header";
}
}  // namespace
}  // namespace eti::scoring
