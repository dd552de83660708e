// The example log: schema-valid for every skill, the timeline it promises, and readable by an independent HDF5
// reader (h5py) with a units attribute on every dataset.
#include "eti/recorder/example_log.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>

#include "eti/common/h5.hpp"
#include "eti/schema/scene.hpp"
#include "eti/schema/trial_log.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
recorder::ExampleTrial example(double skill) {
  recorder::ExampleTrial trial;
  trial.scene_text = std::string(schema::builtin_scene_text("term-default"));
  trial.skill = skill;
  return trial;
}

TEST(ExampleLog, ValidForNoviceAndExpert) {
  test::TempDir dir;
  for (double skill : {0.0, 0.3, 0.7, 1.0}) {
    const auto path = dir / ("trial-" + std::to_string(skill) + ".h5");
    recorder::write_example_log(path, example(skill));
    const auto report = schema::validate_trial_log(path);
    EXPECT_TRUE(report.ok()) << (report.issues.empty() ? "" : report.issues[0].message);
    EXPECT_TRUE(report.issues.empty());
    EXPECT_EQ(report.frame_count, 1800);

    h5::Handle file = h5::open_file_read(path);
    const auto kinds = h5::read_dataset<std::int32_t>(file.get(), "events/kind");
    const auto insertions = std::count(kinds.begin(), kinds.end(), 2);
    EXPECT_EQ(insertions, skill < 0.5 ? 2 : 1) << "skill " << skill;
    EXPECT_EQ(std::count(kinds.begin(), kinds.end(), 13), 1);
    EXPECT_EQ(h5::read_string_dataset(file.get(), "scene/text"), example(skill).scene_text);
  }
}

TEST(ExampleLog, SameSeedSameBytesOfData) {
  test::TempDir dir;
  recorder::write_example_log(dir / "a.h5", example(0.5));
  recorder::write_example_log(dir / "b.h5", example(0.5));
  h5::Handle a = h5::open_file_read(dir / "a.h5");
  h5::Handle b = h5::open_file_read(dir / "b.h5");
  EXPECT_EQ(h5::read_dataset<double>(a.get(), "probes/blade_pitch_rad"),
            h5::read_dataset<double>(b.get(), "probes/blade_pitch_rad"));
  EXPECT_EQ(h5::read_dataset<std::uint64_t>(a.get(), "frames/state_hash"),
            h5::read_dataset<std::uint64_t>(b.get(), "frames/state_hash"));
}

TEST(ExampleLog, ReadableByH5pyWithUnitsEverywhere) {
  if (test::run_command("/usr/bin/python3 -c 'import h5py'").exit_status != 0) GTEST_SKIP() << "no h5py";
  test::TempDir dir;
  const auto path = dir / "trial.h5";
  recorder::write_example_log(path, example(0.5));
  const std::string script =
      "import h5py,sys\n"
      "f=h5py.File(sys.argv[1],'r')\n"
      "missing=[]\n"
      "count=[0]\n"
      "def visit(name,obj):\n"
      "    if isinstance(obj,h5py.Dataset):\n"
      "        count[0]+=1\n"
      "        if 'units' not in obj.attrs: missing.append(name)\n"
      "f.visititems(visit)\n"
      "t=f['frames/time_s'][:]\n"
      "print(count[0], len(missing), f.attrs['schema_version'], len(t), '%.6f' % t[-1])\n";
  const auto script_path = dir / "check.py";
  std::ofstream(script_path) << script;
  const auto result = test::run_command("/usr/bin/python3 " + test::shell_quote(script_path.string()) + " " +
                                        test::shell_quote(path.string()));
  ASSERT_EQ(result.exit_status, 0) << result.stderr_text;
  EXPECT_EQ(result.stdout_text, "27 0 1.2 1800 30.000000\n");
}
}  // namespace
}  // namespace eti
