// eti log info FILE...: a human summary of trial logs.
// eti log recover FILE.partial [-o OUT.h5] [--hdf5-1.8]: closes a killed recording as a finished, aborted log.
// eti log export-inputs LOG -o STREAM.csv: the log's input samples as a device stream that records the same trial.
#include <fmt/format.h>

#include <iostream>

#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "eti/recorder/device_stream_csv.hpp"
#include "eti/recorder/log_tools.hpp"
#include "eti/schema/trial_log_reader.hpp"
#include "eti/schema/trial_log_writer.hpp"
#include "json_summary.hpp"
#include "registry.hpp"

namespace {
namespace fs = std::filesystem;

// The summary's outcome reads "aborted (recovered)" for a recovered log; the JSON has the outcome and a flag.
nlohmann::ordered_json summary_json(const std::string& path, const eti::recorder::LogSummary& s) {
  const std::string recovered_mark = " (recovered)";
  const bool recovered = s.outcome.ends_with(recovered_mark);
  return {{"log_path", path},
          {"trial_id", s.trial_id},
          {"subject_id", s.subject_id},
          {"session_id", s.session_id},
          {"condition", s.condition},
          {"scene", s.scene_name},
          {"input_source", s.input_source},
          {"tool_version", s.tool_version},
          {"git_hash", s.git_hash},
          {"schema_version", s.schema_version},
          {"outcome", recovered ? s.outcome.substr(0, s.outcome.size() - recovered_mark.size()) : s.outcome},
          {"recovered", recovered},
          {"frames", s.frame_count},
          {"dt_s", s.dt_s},
          {"duration_s", s.duration_s},
          {"seed", s.seed},
          {"streams", s.streams},
          {"log_bytes", s.file_bytes}};
}

struct RecoverOptions {
  std::string input;
  std::string output;
  bool hdf5_1_8 = false;
  bool json = false;
};

void run_recover(const RecoverOptions& options) {
  fs::path output = options.output;
  if (output.empty()) {
    const std::string input = options.input;
    if (!input.ends_with(".partial"))
      throw eti::Error(fmt::format("{}: name the output with -o (the input is not a .partial file)", input));
    output = input.substr(0, input.size() - std::string(".partial").size());
  }
  if (fs::exists(output)) throw eti::Error(fmt::format("{} exists already; give another -o", output.string()));
  eti::schema::recover_trial_log(options.input, output, options.hdf5_1_8);
  const eti::recorder::LogSummary summary = eti::recorder::summarize_log(output);
  if (options.json)
    return eti::cli::print_json({{"recovered_from", options.input}, {"log", summary_json(output.string(), summary)}});
  std::cout << fmt::format("{}: recovered into {}\n", options.input, output.string());
  std::cout << eti::recorder::format_summary(summary);
}

struct ExportOptions {
  std::string log;
  std::string output;
  bool json = false;
};

void run_export(const ExportOptions& options) {
  const eti::schema::TrialLogReader log(options.log);
  const eti::recorder::DeviceStream stream = eti::recorder::device_stream_of_log(log);
  eti::write_text_atomically(options.output, eti::recorder::format_device_stream(stream));
  if (options.json)
    return eti::cli::print_json({{"log_path", options.log},
                                 {"output_path", options.output},
                                 {"samples", stream.samples.size()},
                                 {"sensors", stream.sensors.size()}});
  std::cout << fmt::format("{}: {} samples of {} sensors -> {} (eti record --scene SCENE --seed SEED --input {})\n",
                           options.log, stream.samples.size(), stream.sensors.size(), options.output, options.output);
}

void add_export(CLI::App& group) {
  auto options = std::make_shared<ExportOptions>();
  CLI::App* command = group.add_subcommand(
      "export-inputs", "Write a log's input samples as a device-stream CSV that records the same trial bit for bit");
  command->add_option("log", options->log, "trial log (.h5)")->required();
  command->add_option("-o,--output", options->output, "device stream CSV to write (data-schema/device-stream-v1.md)")
      ->required();
  eti::cli::add_json_flag(*command, options->json);
  command->callback([options] { run_export(*options); });
}

struct InfoOptions {
  std::vector<std::string> files;
  bool json = false;
};

// Each file's summary, or its error on stderr (then exit 1); with --json one object for all files.
void run_info(const InfoOptions& options) {
  nlohmann::ordered_json logs = nlohmann::ordered_json::array(), failed = nlohmann::ordered_json::array();
  for (const std::string& file : options.files) {
    try {
      const eti::recorder::LogSummary summary = eti::recorder::summarize_log(file);
      if (options.json)
        logs.push_back(summary_json(file, summary));
      else
        std::cout << file << "\n" << eti::recorder::format_summary(summary);  // after a failure only the error names it
    } catch (const eti::Error& e) {
      std::cerr << "eti: error: " << e.what() << "\n";
      failed.push_back({{"log_path", file}, {"error", e.what()}});
    }
  }
  if (options.json) eti::cli::print_json({{"logs", logs}, {"failed", failed}});
  if (!failed.empty()) throw eti::cli::ExitStatus{1};
}

void add_info(CLI::App& group) {
  auto options = std::make_shared<InfoOptions>();
  CLI::App* info = group.add_subcommand("info", "Print a summary of trial logs (ids, duration, outcome, streams)");
  info->add_option("files", options->files, "trial logs")->required();
  eti::cli::add_json_flag(*info, options->json);
  info->callback([options] { run_info(*options); });
}

const eti::cli::Registration registration("log", [](CLI::App& root) {
  CLI::App& group = eti::cli::subcommand_group(root, "log", "Trial-log housekeeping: info, recover, export-inputs");
  add_export(group);
  add_info(group);

  auto options = std::make_shared<RecoverOptions>();
  CLI::App* recover = group.add_subcommand("recover", "Close a killed recording (.partial) as a finished, aborted log");
  recover->add_option("file", options->input, "the .partial file a killed recording left")->required();
  recover->add_option("-o,--output", options->output, "output log (default: the input without .partial)");
  recover->add_flag("--hdf5-1.8", options->hdf5_1_8, "write the HDF5 1.8 file format (MATLAB before R2021b)");
  eti::cli::add_json_flag(*recover, options->json);
  recover->callback([options] { run_recover(*options); });
});
}  // namespace
