// A recorded log read by an independent reader (h5py, Debian python3-h5py): every stream carries the documented
// units and the values h5py reads equal the ones recorded.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <fstream>

#include "eti/recorder/capsule_pusher.hpp"
#include "eti/recorder/record.hpp"
#include "eti/schema/trial_log_writer.hpp"
#include "pusher_input.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"
#include "writer_meta.hpp"

namespace eti {
namespace {
TEST(H5pyReader, ReadsStreamsWithTheDocumentedUnits) {
  test::TempDir dir;
  const std::string scene = recorder::capsule_pusher_scene_text(3, 3, 2);
  auto simulation = recorder::make_capsule_pusher(scene);
  auto source = recorder::make_stream_source(test::pusher_stream(1.0), "file:push.csv");
  recorder::RecordOptions options;
  options.scene_text = scene;
  const auto result = recorder::record_trial(dir / "trial.h5", *simulation, *source, options);
  const auto script = dir / "read.py";
  std::ofstream(script) << R"(import sys, h5py
f = h5py.File(sys.argv[1], "r")
units = {"inputs/pusher/device_time_s": "s", "inputs/pusher/receive_time_s": "s", "inputs/pusher/sim_tick": "tick",
         "inputs/pusher/position_m": "m", "inputs/pusher/orientation_wxyz": "1", "frames/time_s": "s",
         "frames/tick": "tick", "frames/state_hash": "1", "probes/gum_force_N": "N", "probes/blade_tip_position_m": "m",
         "frames/instruments/laryngoscope/kinematic_position_m": "m", "snapshots/blob": "byte", "events/time_s": "s"}
for path, unit in units.items():
    got = f[path].attrs["units"]
    got = got.decode() if isinstance(got, bytes) else got
    assert got == unit, (path, got, unit)
pos = f["inputs/pusher/position_m"][:]
print(len(f["frames/tick"]), pos.shape[0], pos.shape[1], repr(float(f["frames/time_s"][-1])),
      repr(float(pos[120, 0])), f["outcome"].attrs["result"])
)";
  const auto run = test::run_command("/usr/bin/python3 " + test::shell_quote(script.string()) + " " +
                                     test::shell_quote(result.path.string()));
  ASSERT_EQ(run.exit_status, 0) << run.stderr_text;
  const sim::Pose pose = recorder::capsule_pusher_script(120 / 120.0);
  // Python's repr and fmt's {} both print the shortest text that reads back to the same double.
  EXPECT_EQ(run.stdout_text, fmt::format("60 121 3 1.0 {} none\n", pose.position.x()));
}

TEST(H5pyReader, ReadsDeflatedSnapshotBytesAsWritten) {
  test::TempDir dir;
  // Little-endian doubles, as a snapshot holds, with some noise so that deflate has work to do.
  std::vector<std::uint8_t> bytes;
  std::uint64_t noise = 1;
  for (int i = 0; i < 30'000; ++i) {
    noise = noise * 6364136223846793005ULL + 1442695040888963407ULL;
    const double value = 0.02 * i + static_cast<double>(noise >> 40) * 1e-12;
    const auto* b = reinterpret_cast<const std::uint8_t*>(&value);
    bytes.insert(bytes.end(), b, b + sizeof value);
  }
  std::ofstream(dir / "blob.bin", std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  const auto path = dir / "trial.h5";
  {
    schema::TrialLogWriter writer(path, test::writer_meta("T1", "S1", 1.0 / 60.0), "{}");
    writer.add_group("snapshots", {{"format", std::string("test")}});
    const auto blob = writer.declare("snapshots/blob");
    const auto time = writer.declare("frames/time_s");
    writer.start();
    // Two appends across flushes: the partial last chunk is compressed again on the second flush.
    const auto half = static_cast<std::ptrdiff_t>(bytes.size() / 2 + 3);
    writer.append_rows(blob, std::span<const std::uint8_t>(bytes.begin(), bytes.begin() + half));
    writer.append(time, 1.0 / 60.0);
    writer.flush();
    writer.append_rows(blob, std::span<const std::uint8_t>(bytes.begin() + half, bytes.end()));
    writer.append(time, 2.0 / 60.0);
    writer.finish({schema::Outcome::none, 2.0 / 60.0, std::nullopt});
  }
  const auto script = dir / "read.py";
  std::ofstream(script) << R"(import sys, h5py
f = h5py.File(sys.argv[1], "r")
blob = f["snapshots/blob"]
same = blob[:].tobytes() == open(sys.argv[2], "rb").read()
print(blob.compression, blob.shuffle, f["frames/time_s"].compression, f["frames/time_s"].shuffle, same,
      repr(float(f["frames/time_s"][1])))
)";
  const auto run =
      test::run_command("/usr/bin/python3 " + test::shell_quote(script.string()) + " " +
                        test::shell_quote(path.string()) + " " + test::shell_quote((dir / "blob.bin").string()));
  ASSERT_EQ(run.exit_status, 0) << run.stderr_text;
  EXPECT_EQ(run.stdout_text, fmt::format("gzip False gzip True True {}\n", 2.0 / 60.0));
}
}  // namespace
}  // namespace eti
