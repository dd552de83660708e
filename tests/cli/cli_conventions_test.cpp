// One convention for every subcommand, checked over the `--help` of each (docs/cli-conventions.md): the output is
// -o,--output; parallelism is --threads (threads) or --workers (processes), never -j; every number option refuses
// impossible values (a range or sign check shows in its help) and shows its default, says what it is without one, or
// is REQUIRED; a mistyped command or option gets a suggestion; the commands whose summary a script reads have
// --json, and data-schema/cli-summaries-v1.json declares the summary of exactly those.
// GCC 12 at -O1 with the sanitizers warns falsely inside libstdc++'s regex compiler (std::function members "may be
// used uninitialized"); the warning is not about this file's code.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "eti/common/atomic_file.hpp"
#include "run_command.hpp"

namespace eti {
namespace {
using test::run_command;
using test::shell_quote;
using ::testing::HasSubstr;

std::string eti_command(const std::string& arguments) { return shell_quote(ETI_EXECUTABLE) + " " + arguments; }

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// The names listed under "Subcommands:" of a help text.
std::vector<std::string> subcommands_in(const std::string& help) {
  std::vector<std::string> names;
  bool listing = false;
  std::smatch m;
  for (const std::string& line : lines_of(help)) {
    if (line.rfind("Subcommands:", 0) == 0) listing = true;
    if (listing && std::regex_search(line, m, std::regex(R"(^  ([a-z][a-z0-9-]*)\s)"))) names.push_back(m[1]);
  }
  return names;
}

struct Command {
  std::string path;  // "bench record"
  std::string help;
};

void collect(const std::string& path, std::vector<Command>* out) {
  const auto result = run_command(eti_command(path + " --help"));
  ASSERT_EQ(result.exit_status, 0) << path << ": " << result.stderr_text;
  if (!path.empty()) out->push_back({path, result.stdout_text});
  for (const std::string& name : subcommands_in(result.stdout_text))
    collect(path.empty() ? name : path + " " + name, out);
}

const std::vector<Command>& every_command() {
  static const std::vector<Command> commands = [] {
    std::vector<Command> all;
    collect("", &all);
    return all;
  }();
  return commands;
}

// Option entries of a help text ("  --threads INT:INT in [1 - 256]=2  simulation threads ..."), each with the
// description lines CLI11 wraps below a long option.
std::vector<std::string> option_lines(const std::string& help) {
  std::vector<std::string> options;
  bool in_option = false;
  for (const std::string& line : lines_of(help)) {
    if (std::regex_search(line, std::regex(R"(^  (-[a-z],)?--[a-z])"))) {
      options.push_back(line);
      in_option = true;
    } else if (in_option && std::regex_search(line, std::regex(R"(^ {10,}\S)"))) {
      options.back().append(" ").append(line, line.find_first_not_of(' '));
    } else {
      in_option = false;
    }
  }
  return options;
}

// Walking every help is the costly part, so one test also checks the --json declarations over it.
TEST(CliConventions, EveryCommandIsReachedAndThoseWithJsonAreDeclaredInTheDataSchema) {
  std::vector<std::string> paths;
  for (const Command& c : every_command()) paths.push_back(c.path);
  EXPECT_THAT(paths, ::testing::IsSupersetOf({"record", "bench record", "cohort merge", "log recover", "scene time"}));
  EXPECT_GT(paths.size(), 35u);

  const auto schema = nlohmann::json::parse(
      read_text_file(std::filesystem::path(ETI_SOURCE_DIR) / "data-schema/cli-summaries-v1.json"));
  std::set<std::string> declared, with_json;
  for (const auto& [command, ref] : schema.at("commands").items())
    declared.insert(command.substr(0, command.find(" --")));  // "features --plot": a mode of features
  for (const Command& c : every_command())
    for (const std::string& line : option_lines(c.help))
      if (line.rfind("  --json ", 0) == 0) with_json.insert(c.path);
  EXPECT_EQ(with_json, declared);
  for (const char* command : {"record", "replay", "features", "score", "fit", "cohort", "cohort merge", "compare",
                              "log info", "calibrate", "validate", "render"})
    EXPECT_TRUE(with_json.contains(command)) << command << " has no --json";
}

TEST(CliConventions, TheOutputIsDashODashDashOutput) {
  for (const Command& c : every_command())
    for (const std::string& line : option_lines(c.help)) {
      EXPECT_FALSE(std::regex_search(line, std::regex(R"(^  (-o,)?--out(put-[a-z]+)? )"))) << c.path << ": " << line;
      EXPECT_FALSE(std::regex_search(line, std::regex(R"(^  -o,--(?!output ))"))) << c.path << ": " << line;
      EXPECT_FALSE(std::regex_search(line, std::regex(R"(^  --output )"))) << c.path << " (no -o): " << line;
    }
}

TEST(CliConventions, ParallelismIsThreadsOrWorkersNeverJ) {
  for (const Command& c : every_command())
    for (const std::string& line : option_lines(c.help)) {
      EXPECT_FALSE(std::regex_search(line, std::regex(R"(^  -j,)"))) << c.path << ": " << line;
      EXPECT_FALSE(std::regex_search(line, std::regex(R"(^  --(jobs|cores|physics-threads) )")))
          << c.path << ": " << line;
    }
}

TEST(CliConventions, NumberOptionsRefuseImpossibleValuesAndSayTheirDefault) {
  const std::regex number(R"(^  (-[a-z],)?--[a-z0-9-]+ (INT|UINT|FLOAT))");
  const std::regex checked(R"((in \[|:POSITIVE|:NONNEGATIVE))");
  const std::regex said(R"((=\S|REQUIRED|default|without it))");
  for (const Command& c : every_command())
    for (const std::string& line : option_lines(c.help)) {
      if (!std::regex_search(line, number)) continue;
      EXPECT_TRUE(std::regex_search(line, checked)) << c.path << " (no range check): " << line;
      EXPECT_TRUE(std::regex_search(line, said)) << c.path << " (no default said): " << line;
    }
}

TEST(CliConventions, AFlagIsNeverRequired) {
  for (const Command& c : every_command())
    for (const std::string& line : option_lines(c.help))
      EXPECT_FALSE(std::regex_search(line, std::regex(R"(^  (-[a-z],)?--[a-z0-9-]+ +REQUIRED)")))
          << c.path << ": " << line;
}

TEST(CliConventions, AMistypedCommandOrOptionGetsASuggestion) {
  const auto command = run_command(eti_command("recrod --scene term-coarse"));
  EXPECT_EQ(command.exit_status, 2);
  EXPECT_THAT(command.stderr_text, HasSubstr("unknown command 'recrod'; did you mean 'record'?"));
  const auto nested = run_command(eti_command("bench recrod"));
  EXPECT_EQ(nested.exit_status, 2);
  EXPECT_THAT(nested.stderr_text, HasSubstr("unknown command 'bench recrod'; did you mean 'bench record'?"));
  const auto option = run_command(eti_command("record --treads 2 --scene term-coarse"));
  EXPECT_EQ(option.exit_status, 2);
  EXPECT_THAT(option.stderr_text, HasSubstr("eti record: error: unknown option '--treads'; did you mean '--threads'?"));
  const auto far = run_command(eti_command("record --zzzzzz 2"));
  EXPECT_EQ(far.exit_status, 2);
  EXPECT_THAT(far.stderr_text,
              HasSubstr("eti record: error: unknown option '--zzzzzz' (eti record --help lists them)"));
}

TEST(CliConventions, AnUnknownSceneNameListsTheBuiltInOnes) {
  const auto result = run_command(eti_command("scene show nosuch"));
  EXPECT_EQ(result.exit_status, 1);
  EXPECT_THAT(result.stderr_text, HasSubstr("built-in: term-default, preterm-difficult, term-coarse"));
}
}  // namespace
}  // namespace eti
