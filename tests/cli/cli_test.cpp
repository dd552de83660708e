// The `eti` binary itself: version, help, and `eti validate` exit statuses and messages.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "eti/common/h5.hpp"
#include "eti/schema/scene.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
using test::run_command;
using test::shell_quote;

std::string eti_command(const std::string& arguments) { return shell_quote(ETI_EXECUTABLE) + " " + arguments; }

size_t line_count(const std::string& text) {
  size_t lines = 0;
  for (char c : text) lines += c == '\n' ? 1 : 0;
  return lines;
}

TEST(Cli, VersionNamesGitHash) {
  const auto result = run_command(eti_command("--version"));
  EXPECT_EQ(result.exit_status, 0);
  EXPECT_EQ(result.stdout_text.rfind("eti 0.", 0), 0u) << result.stdout_text;
  EXPECT_NE(result.stdout_text.find("(git "), std::string::npos);
  EXPECT_EQ(result.stdout_text.find("git unknown"), std::string::npos) << "configure did not find the git hash";
}

TEST(Cli, HelpListsValidate) {
  const auto result = run_command(eti_command("--help"));
  EXPECT_EQ(result.exit_status, 0);
  EXPECT_NE(result.stdout_text.find("validate"), std::string::npos);
}

TEST(Cli, UsageErrorsExitWithStatus2) {
  EXPECT_EQ(run_command(eti_command("frobnicate")).exit_status, 2);
  EXPECT_EQ(run_command(eti_command("validate")).exit_status, 2) << "missing required argument";
  EXPECT_EQ(run_command(eti_command("demo --skill 7")).exit_status, 2) << "value outside its range";
}

TEST(Cli, ValidateAcceptsGoodLog) {
  test::TempDir dir;
  test::write_minimal_trial_log(dir / "good.h5");
  const auto result = run_command(eti_command("validate " + shell_quote((dir / "good.h5").string())));
  EXPECT_EQ(result.exit_status, 0) << result.stderr_text;
  EXPECT_NE(result.stdout_text.find("ok (trial-log schema 1.2, 120 frames)"), std::string::npos);
}

TEST(Cli, ValidateRejectsEachBadFileWithOneLine) {
  test::TempDir dir;
  const auto good = dir / "good.h5";
  test::write_minimal_trial_log(good);
  const auto missing = dir / "missing.h5";
  std::filesystem::copy_file(good, missing);
  {
    h5::Handle file = h5::open_file_write(missing);
    H5Ldelete(file.get(), "events/kind", H5P_DEFAULT);
  }
  const auto newer = dir / "newer.h5";
  std::filesystem::copy_file(good, newer);
  {
    h5::Handle file = h5::open_file_write(newer);
    h5::write_attribute(file.get(), "schema_version", "3.1");
  }
  const auto truncated = dir / "truncated.h5";
  std::filesystem::copy_file(good, truncated);
  std::filesystem::resize_file(truncated, std::filesystem::file_size(good) / 3);
  const auto text = dir / "text.h5";
  std::ofstream(text) << "not a log\n";

  const std::vector<std::pair<std::filesystem::path, std::string>> cases = {{missing, "missing dataset 'events/kind'"},
                                                                            {newer, "newer than this tool reads"},
                                                                            {truncated, "error:"},
                                                                            {text, "not an HDF5 file"},
                                                                            {dir / "absent.h5", "no such file"}};
  for (const auto& [path, expected] : cases) {
    const auto result = run_command(eti_command("validate " + shell_quote(path.string())));
    EXPECT_EQ(result.exit_status, 1) << path;
    EXPECT_EQ(line_count(result.stderr_text), 1u) << result.stderr_text;
    EXPECT_NE(result.stderr_text.find(expected), std::string::npos) << result.stderr_text;
    EXPECT_EQ(result.stderr_text.rfind(path.string() + ": error: ", 0), 0u) << result.stderr_text;
  }
}

TEST(Cli, ValidateReportsEveryFileAndFailsIfAnyFails) {
  test::TempDir dir;
  test::write_minimal_trial_log(dir / "a.h5");
  std::ofstream(dir / "b.h5") << "x";
  const auto result = run_command(
      eti_command("validate " + shell_quote((dir / "a.h5").string()) + " " + shell_quote((dir / "b.h5").string())));
  EXPECT_EQ(result.exit_status, 1);
  EXPECT_NE(result.stdout_text.find("a.h5: ok"), std::string::npos);
  EXPECT_NE(result.stderr_text.find("b.h5: error: not an HDF5 file"), std::string::npos);
}
}  // namespace
}  // namespace eti

namespace eti {
namespace {
// The main job's fast path (--example: analytic log, no simulator) through the real binary: every stage writes its
// file, and a novice scores below an expert with the seed model.
TEST(Cli, DemoExampleRunsEndToEndAndSkillChangesTheScore) {
  test::TempDir dir;
  auto run_demo = [&](const std::string& name, double skill) {
    const auto out = dir / name;
    const auto result = run_command(
        eti_command("demo --example -o " + shell_quote(out.string()) + " --skill " + std::to_string(skill)));
    EXPECT_EQ(result.exit_status, 0) << result.stderr_text;
    for (const char* file : {"trial.h5", "features.csv", "scores.csv"})
      EXPECT_TRUE(std::filesystem::exists(out / file)) << file;
    const size_t at = result.stdout_text.find("seed table 6.2 model: score ");
    EXPECT_NE(at, std::string::npos) << result.stdout_text;
    return at == std::string::npos ? -1 : result.stdout_text[at + 28] - '0';
  };
  const int novice = run_demo("novice", 0.1);
  const int expert = run_demo("expert", 0.9);
  EXPECT_EQ(novice, 1);
  EXPECT_EQ(expert, 3);
  const auto validate = run_command(eti_command("validate " + shell_quote((dir / "novice" / "trial.h5").string())));
  EXPECT_EQ(validate.exit_status, 0);
}

// The main job itself: the synthetic operator records a trial on the simulated term airway (cut to 1 s here to keep
// the suite fast), its replay is verified bit for bit, and the log goes on through validation and features.
TEST(Cli, DemoRecordsVerifiesAndExtractsFeatures) {
  test::TempDir dir;
  const auto out = dir / "recorded";
  const auto result = run_command(eti_command("demo --duration 1 --threads 2 -o " + shell_quote(out.string())));
  ASSERT_EQ(result.exit_status, 0) << result.stderr_text;
  EXPECT_NE(result.stdout_text.find("synthetic:expert operator, 60 frames"), std::string::npos) << result.stdout_text;
  EXPECT_NE(result.stdout_text.find("bit-identical: 60 frames re-simulated and checked"), std::string::npos)
      << result.stdout_text;
  for (const char* file : {"trial.h5", "features.csv", "scores.csv"})
    EXPECT_TRUE(std::filesystem::exists(out / file)) << file;
  const auto validate = run_command(eti_command("validate " + shell_quote((out / "trial.h5").string())));
  EXPECT_EQ(validate.exit_status, 0) << validate.stdout_text << validate.stderr_text;
  {
    // The virtual-coupling laryngoscope: proxy pose, the rigid layer's probes and the 1 kHz lock-step haptic stream.
    h5::Handle file = h5::open_file_read(out / "trial.h5");
    EXPECT_EQ(h5::dataset_shape(file.get(), "haptic/force_N").at(0), 1000u) << "1 s at 1 kHz";
    EXPECT_EQ(h5::dataset_shape(file.get(), "probes/gum_force_N").at(0), 60u);
    EXPECT_EQ(h5::dataset_shape(file.get(), "probes/sightline_label").at(0), 60u);
    EXPECT_EQ(h5::dataset_shape(file.get(), "frames/instruments/laryngoscope/proxy_position_m").at(0), 60u);
  }
  // A second run into the same folder replaces the demo's own trial instead of refusing.
  EXPECT_EQ(run_command(eti_command("demo --duration 0.2 -o " + shell_quote(out.string()))).exit_status, 0);
}

// `eti scene time` steps the scene at each thread count from the same start: the rows' state hashes must agree
// (the engine is bit-identical at any thread count) and every frame must step.
TEST(Cli, SceneTimeGivesTheSameStateAtOneAndTwoThreads) {
  const auto result = run_command(eti_command("scene time term-coarse --frames 3 --threads 1 2"));
  ASSERT_EQ(result.exit_status, 0) << result.stderr_text;
  std::istringstream lines(result.stdout_text);
  std::string line;
  std::vector<std::string> hashes;
  while (std::getline(lines, line)) {
    std::istringstream fields(line);
    std::vector<std::string> row{std::istream_iterator<std::string>(fields), std::istream_iterator<std::string>()};
    if (row.size() == 7 && (row[0] == "1" || row[0] == "2")) {
      EXPECT_EQ(row[5], "ok") << line;
      hashes.push_back(row[6]);
    }
  }
  ASSERT_EQ(hashes.size(), 2u) << result.stdout_text;
  EXPECT_EQ(hashes[0], hashes[1]);
  EXPECT_FALSE(hashes[0].empty());
}

// A patient's airway lumen through the command line: `eti scene export-meshes` writes the preset's lumen, a scene file
// naming it (version 1.2) checks and builds, the same entry under version 1.1 or registered 20 mm off is one line.
TEST(Cli, AnExportedAirwayLumenReadsBackThroughASceneFile) {
  test::TempDir dir;
  const auto exported =
      run_command(eti_command("scene export-meshes term-coarse " + shell_quote((dir / "parts").string())));
  ASSERT_EQ(exported.exit_status, 0) << exported.stderr_text;
  ASSERT_TRUE(std::filesystem::exists(dir / "parts" / "airway_lumen.stl"));
  EXPECT_NE(exported.stdout_text.find("\"part\": \"airway_lumen\""), std::string::npos) << exported.stdout_text;
  nlohmann::json scene = nlohmann::json::parse(schema::builtin_scene_text("term-default"));
  scene["version"] = "1.3";
  scene["resolution"] = {{"particle_spacing_mm", 2.0}};
  scene["patient"]["meshes"] = {{{"part", "airway_lumen"}, {"file", "parts/airway_lumen.stl"}, {"units", "mm"}}};
  const auto write = [&](const std::string& name, const nlohmann::json& text) {
    std::ofstream(dir / name) << text.dump(2);
    return shell_quote((dir / name).string());
  };
  const auto good = run_command(eti_command("scene check " + write("lumen.json", scene)));
  EXPECT_EQ(good.exit_status, 0) << good.stderr_text;
  EXPECT_NE(good.stdout_text.find(": ok (scene 'term-default'"), std::string::npos) << good.stdout_text;

  nlohmann::json old = scene;
  old["version"] = "1.1";
  const auto too_old = run_command(eti_command("scene check " + write("old.json", old)));
  EXPECT_EQ(too_old.exit_status, 1);
  EXPECT_NE(too_old.stderr_text.find("'airway_lumen' needs scene version 1.2 or later"), std::string::npos)
      << too_old.stderr_text;
  EXPECT_EQ(line_count(too_old.stderr_text), 1u) << too_old.stderr_text;

  nlohmann::json shifted = scene;
  shifted["patient"]["meshes"][0]["registration"] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 20}, {0, 0, 0, 1}};
  const auto off = run_command(eti_command("scene check " + write("shifted.json", shifted)));
  EXPECT_EQ(off.exit_status, 1);
  EXPECT_NE(off.stderr_text.find("airway_lumen.stl: the airway_lumen mesh leaves "), std::string::npos)
      << off.stderr_text;
  EXPECT_NE(off.stderr_text.find("register it to the preset's frame"), std::string::npos) << off.stderr_text;
  EXPECT_EQ(line_count(off.stderr_text), 1u) << off.stderr_text;
}
}  // namespace
}  // namespace eti
