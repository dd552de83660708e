// A recorded log read by an independent reader (h5py, Debian python3-h5py): every stream carries the documented
// units and the values h5py reads equal the ones recorded.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <fstream>

#include "eti/recorder/capsule_pusher.hpp"
#include "eti/recorder/record.hpp"
#include "pusher_input.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"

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
}  // namespace
}  // namespace eti
