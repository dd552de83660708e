// Exclusive claims on files being written, and new files that never replace an existing one.
#include "eti/common/file_claim.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>

#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
namespace fs = std::filesystem;
using Refusal = FileClaim::Refusal;

TEST(FileClaim, ASecondClaimOnTheSameFileFailsWhileTheFirstLives) {
  test::TempDir dir;
  const fs::path path = dir / "trial.h5.partial";
  Refusal refusal = Refusal::none;
  FileClaim first = FileClaim::create(path, refusal);
  ASSERT_TRUE(first.held());
  EXPECT_TRUE(is_claimed(path));
  // Another process sees the claim (OFD locks are per open file, so this process would too).
  const pid_t child = fork();
  if (child == 0) {
    Refusal seen = Refusal::none;
    const FileClaim second = FileClaim::create(path, seen);
    _exit(!second.held() && seen == Refusal::exists_live ? 0 : 1);
  }
  int status = 0;
  waitpid(child, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "the second claimant must fail as 'live'";
  first.release();
  EXPECT_FALSE(is_claimed(path));
  const FileClaim again = FileClaim::create(path, refusal);
  EXPECT_FALSE(again.held());
  EXPECT_EQ(refusal, Refusal::exists_abandoned) << "a file nobody holds is an abandoned one";
}

TEST(AtomicFile, ANewFileNeverReplacesAnExistingOne) {
  test::TempDir dir;
  const fs::path path = dir / "ratings.csv";
  write_new_file_atomically(path, [](const fs::path& temp) { std::ofstream(temp) << "first\n"; });
  EXPECT_THROW(write_new_file_atomically(path, [](const fs::path& temp) { std::ofstream(temp) << "second\n"; }), Error);
  EXPECT_EQ(read_text_file(path), "first\n");
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir.path())) ++files;
  EXPECT_EQ(files, 1U) << "the refused temporary is removed";
}

TEST(AtomicFile, TemporariesOfAKilledWriterAreRemovedByTheNextWrite) {
  test::TempDir dir;
  const fs::path path = dir / "scores.csv";
  const pid_t child = fork();
  if (child == 0) {
    try {
      write_file_atomically(path, [](const fs::path& temp) {
        std::ofstream(temp) << "half of a fi";
        _exit(9);  // killed in the middle of the write
      });
    } catch (...) {
    }
    _exit(1);
  }
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 9);
  EXPECT_FALSE(fs::exists(path)) << "a kill during the write leaves no half file under the name";
  write_text_atomically(path, "whole\n");
  EXPECT_EQ(read_text_file(path), "whole\n");
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir.path())) ++files;
  EXPECT_EQ(files, 1U) << "the dead writer's temporary is gone";
}
}  // namespace
}  // namespace eti
