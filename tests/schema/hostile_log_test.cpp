// Corrupt and hostile trial logs: a file on which the HDF5 library crashes, one it retries for a minute, one cut
// short and ones that declare more data than they hold (or than deflate can pack into them) each end in one error
// naming the file, quickly, and the sound file they were made from still validates.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>

#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/schema/trial_log.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
namespace fs = std::filesystem;

fs::path hostile(const std::string& name) { return fs::path(ETI_SOURCE_DIR) / "tests/data/hostile-logs" / name; }

std::string first_error(const schema::ValidationReport& report) {
  for (const auto& issue : report.issues)
    if (issue.severity == schema::ValidationIssue::Severity::error) return issue.message;
  return "";
}

TEST(HostileLogs, TheSoundFileValidates) {
  const auto report = schema::validate_trial_log(hostile("sound.h5"));
  EXPECT_TRUE(report.ok()) << first_error(report);
  EXPECT_EQ(report.frame_count, 30);
}

TEST(HostileLogs, ALibraryCrashIsOneErrorNamingTheFile) {
  const fs::path path = hostile("crashes-the-library.h5");
  const auto report = schema::validate_trial_log(path);
  ASSERT_FALSE(report.ok());
  // SIGSEGV in the library; under AddressSanitizer its interceptors see the bad copy first and abort (SIGABRT).
  EXPECT_EQ(first_error(report).rfind(path.string() + ": unreadable HDF5 (the HDF5 library crashed reading it: SIG", 0),
            0U)
      << first_error(report);
  try {
    h5::open_file_read(path);
    ADD_FAILURE() << "a file the library crashes on opened";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unreadable HDF5"), std::string::npos) << e.what();
  }
}

TEST(HostileLogs, ACorruptSuperblockFailsAtOnceInsteadOfBeingRetried) {
  const auto start = std::chrono::steady_clock::now();
  const auto report = schema::validate_trial_log(hostile("retries-its-superblock.h5"));
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  ASSERT_FALSE(report.ok());
  EXPECT_NE(first_error(report).find("unreadable HDF5"), std::string::npos) << first_error(report);
}

TEST(HostileLogs, ACopyCutShortIsNamedAsSuch) {
  test::TempDir dir;
  std::ifstream in(hostile("sound.h5"), std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(dir / "cut.h5", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  const auto report = schema::validate_trial_log(dir / "cut.h5");
  ASSERT_FALSE(report.ok());
  EXPECT_NE(first_error(report).find("unreadable HDF5 (the file is " + std::to_string(bytes.size() / 2) +
                                     " bytes but its superblock says "),
            std::string::npos)
      << first_error(report);
}

TEST(HostileLogs, ASizeBeyondTheFileIsRefusedBeforeAnythingIsAllocated) {
  test::TempDir dir;
  const fs::path path = dir / "trial.h5";
  test::write_minimal_trial_log(path);
  {  // 2^40 frames declared in a file of kilobytes: reading it would need 8 TiB
    h5::Handle file = h5::open_file_write(path);
    ASSERT_GE(H5Ldelete(file.get(), "frames/time_s", H5P_DEFAULT), 0);
    h5::write_dataset<double>(file.get(), "frames/time_s", {0.0}, {1}, "s", 256);
    h5::Handle dataset = h5::open_dataset(file.get(), "frames/time_s");
    const hsize_t frames = hsize_t{1} << 40;
    ASSERT_GE(H5Dset_extent(dataset.get(), &frames), 0);
  }
  const auto report = schema::validate_trial_log(path);
  ASSERT_FALSE(report.ok());
  EXPECT_NE(first_error(report).find("dataset 'frames/time_s' declares 8796093022208 bytes of data in a file of"),
            std::string::npos)
      << first_error(report);
}

// A deflated dataset may hold about 1,000 times the bytes it occupies, no more: one that declares 2^40 frames in a
// file of kilobytes is refused as a decompression bomb.
TEST(HostileLogs, ADeflatedSizeBeyondWhatDeflateCanPackIsRefused) {
  test::TempDir dir;
  const fs::path path = dir / "trial.h5";
  test::write_minimal_trial_log(path);
  {
    h5::Handle file = h5::open_file_write(path);
    ASSERT_GE(H5Ldelete(file.get(), "frames/time_s", H5P_DEFAULT), 0);
    const hsize_t frames = hsize_t{1} << 40;
    const hsize_t unlimited = H5S_UNLIMITED;
    const hsize_t chunk = 4096;
    h5::Handle space(H5Screate_simple(1, &frames, &unlimited), H5Sclose);
    h5::Handle create(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    ASSERT_GE(H5Pset_chunk(create.get(), 1, &chunk), 0);
    ASSERT_GE(H5Pset_shuffle(create.get()), 0);
    ASSERT_GE(H5Pset_deflate(create.get(), 9), 0);
    h5::Handle dataset(
        H5Dcreate2(file.get(), "frames/time_s", H5T_NATIVE_DOUBLE, space.get(), H5P_DEFAULT, create.get(), H5P_DEFAULT),
        H5Dclose);
    ASSERT_TRUE(dataset.valid());
    h5::write_attribute(dataset.get(), "units", "s");
  }
  const auto report = schema::validate_trial_log(path);
  ASSERT_FALSE(report.ok());
  EXPECT_NE(first_error(report).find("dataset 'frames/time_s' declares 8796093022208 bytes of data in a file of"),
            std::string::npos)
      << first_error(report);
}
}  // namespace
}  // namespace eti
