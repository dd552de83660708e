// Record -> verify with the capsule-pusher fixture: bit-exact at 1 and 2 threads (recorded at either), from the
// start and from a snapshot; a tampered log names the first bad frame and stream; another scene model is refused.
#include "eti/recorder/verify.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/recorder/record.hpp"
#include "pusher_input.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
namespace fs = std::filesystem;

const std::string kScene = recorder::capsule_pusher_scene_text(5, 4, 3);

fs::path record(const fs::path& path, int threads, double duration_s = 3.0) {
  auto simulation = recorder::make_capsule_pusher(kScene);
  auto source = recorder::make_stream_source(test::pusher_stream(duration_s), "file:push.csv");
  recorder::RecordOptions options;
  options.scene_text = kScene;
  options.threads = threads;
  options.snapshot_every_frames = 40;
  return recorder::record_trial(path, *simulation, *source, options).path;
}

recorder::VerifyResult verify(const fs::path& path, int threads, std::optional<double> from_s = std::nullopt) {
  return recorder::verify_log(path, recorder::make_capsule_pusher, {threads, from_s, {}});
}

// Overwrites element `index` of a 1-D or row-major dataset with `value`.
template <class T>
void tamper(const fs::path& path, const std::string& dataset_path, hsize_t index, T value) {
  h5::Handle file = h5::open_file_write(path);
  h5::Handle dataset = h5::open_dataset(file.get(), dataset_path);
  h5::Handle space(H5Dget_space(dataset.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  std::vector<hsize_t> dims(rank);
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  std::vector<hsize_t> start(rank, 0), count(rank, 1);
  hsize_t row = 1;
  for (int axis = 1; axis < rank; ++axis) row *= dims[axis];
  start[0] = index / row;
  if (rank > 1) start[1] = index % row;
  H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
  h5::Handle memory(H5Screate_simple(rank, count.data(), nullptr), H5Sclose);
  ASSERT_GE(H5Dwrite(dataset.get(), h5::native_type<T>(), memory.get(), space.get(), H5P_DEFAULT, &value), 0);
}

TEST(VerifyLog, BitExactAtOneAndTwoThreads) {
  test::TempDir dir;
  for (int recorded_threads : {1, 2}) {
    const auto path = record(dir / fmt::format("t{}.h5", recorded_threads), recorded_threads);
    for (int threads : {1, 2}) {
      const auto result = verify(path, threads);
      EXPECT_TRUE(result.identical) << result.message;
      EXPECT_EQ(result.frame_count, 180);
      EXPECT_EQ(result.frames_checked, 180) << "recorded at " << recorded_threads << ", verified at " << threads;
      EXPECT_EQ(result.mismatch_frame, -1);
    }
  }
}

TEST(VerifyLog, SeeksThroughTheNearestSnapshot) {
  test::TempDir dir;
  const auto path = record(dir / "trial.h5", 1);
  // Frame 100 ends at 101/60 s; snapshots are at frames 39, 79, 119, 159: the nearest before frame 100 is 79.
  const auto result = verify(path, 2, 101.0 / 60.0);
  EXPECT_TRUE(result.identical) << result.message;
  EXPECT_EQ(result.snapshot_tick, 79);
  EXPECT_EQ(result.first_frame, 80);
  EXPECT_EQ(result.frames_checked, 100);
  const auto before_any = verify(path, 1, 0.2);
  EXPECT_EQ(before_any.snapshot_tick, -1);
  EXPECT_EQ(before_any.frames_checked, 180);
}

TEST(VerifyLog, TamperedLogNamesTheFirstBadFrameAndStream) {
  test::TempDir dir;
  const auto original = record(dir / "trial.h5", 1);
  const auto copy = [&](const std::string& name) {
    const auto path = dir / name;
    fs::copy_file(original, path);
    return path;
  };
  const auto probe = copy("probe.h5");
  tamper(probe, "probes/gum_force_N", 120, 12.5);
  auto result = verify(probe, 1);
  EXPECT_FALSE(result.identical);
  EXPECT_EQ(result.mismatch_frame, 120);
  EXPECT_EQ(result.mismatch_stream, "probes/gum_force_N");
  EXPECT_NE(result.message.find("frame 120 (t = 2.0167 s): probes/gum_force_N differs: logged 12.5"), std::string::npos)
      << result.message;

  const auto hash = copy("hash.h5");
  tamper(hash, "frames/state_hash", 77, std::uint64_t{42});
  result = verify(hash, 2);
  EXPECT_EQ(result.mismatch_frame, 77);
  EXPECT_EQ(result.mismatch_stream, "frames/state_hash");

  // A changed input sample changes the instrument pose of the frame that consumed it (sample 150 -> frame 74).
  const auto input = copy("input.h5");
  tamper(input, "inputs/pusher/position_m", 3 * 150, 0.5);
  result = verify(input, 1);
  EXPECT_EQ(result.mismatch_frame, 74);
  EXPECT_EQ(result.mismatch_stream, "frames/instruments/laryngoscope/kinematic_pose");
}

TEST(VerifyLog, RefusesAnotherSceneModel) {
  test::TempDir dir;
  const auto path = record(dir / "trial.h5", 1, 0.5);
  {
    h5::Handle file = h5::open_file_write(path);
    h5::Handle meta = h5::open_group(file.get(), "meta");
    H5Adelete(meta.get(), "model_fingerprint");
    h5::write_attribute(meta.get(), "model_fingerprint", "0123456789abcdef");
  }
  try {
    verify(path, 1);
    FAIL() << "verified against another model";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("refusing to verify"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("recorded with scene model 0123456789abcdef"), std::string::npos) << e.what();
  }
  try {
    recorder::verify_log(path,
                         [](std::string_view) -> std::unique_ptr<recorder::Simulation> {
                           throw Error("capsule-pusher scene version 2.0 is not 1.0, the one this tool builds");
                         },
                         {});
    FAIL() << "verified a scene that cannot be rebuilt";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("refusing to verify"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("version 2.0"), std::string::npos) << e.what();
  }
}
}  // namespace
}  // namespace eti

namespace eti {
namespace {
// Edits of the event times and of the snapshot tables are differences too, named with their frame.
TEST(VerifyLog, AnEditedEventTimeIsNamed) {
  test::TempDir dir;
  const auto path = record(dir / "trial.h5", 1);
  tamper<double>(path, "events/time_s", 0, 1.25);
  const auto result = verify(path, 1);
  EXPECT_FALSE(result.identical);
  EXPECT_EQ(result.mismatch_stream, "events/time_s") << result.message;
  EXPECT_NE(result.message.find("event row 0 is at 1.25 s"), std::string::npos) << result.message;
}

TEST(VerifyLog, AnEditedSnapshotIsNamed) {
  test::TempDir dir;
  for (const std::string dataset : {"snapshots/state_hash", "snapshots/blob"}) {
    const auto path = record(dir / (dataset.substr(10) + ".h5"), 1);
    if (dataset == "snapshots/blob")
      tamper<std::uint8_t>(path, dataset, 200, 0x5a);
    else
      tamper<std::uint64_t>(path, dataset, 1, 12345);
    const auto result = verify(path, 1);
    EXPECT_FALSE(result.identical) << dataset;
    EXPECT_EQ(result.mismatch_stream, "snapshots") << dataset << ": " << result.message;
    EXPECT_EQ(result.mismatch_frame, dataset == "snapshots/blob" ? 39 : 79) << result.message;
  }
}
}  // namespace
}  // namespace eti
