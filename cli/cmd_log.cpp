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
#include "registry.hpp"

namespace {
namespace fs = std::filesystem;

struct RecoverOptions {
  std::string input;
  std::string output;
  bool hdf5_1_8 = false;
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
  std::cout << fmt::format("{}: recovered into {}\n", options.input, output.string());
  std::cout << eti::recorder::format_summary(eti::recorder::summarize_log(output));
}

struct ExportOptions {
  std::string log;
  std::string output;
};

void run_export(const ExportOptions& options) {
  const eti::schema::TrialLogReader log(options.log);
  const eti::recorder::DeviceStream stream = eti::recorder::device_stream_of_log(log);
  eti::write_text_atomically(options.output, eti::recorder::format_device_stream(stream));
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
  command->callback([options] { run_export(*options); });
}

const eti::cli::Registration registration("log", [](CLI::App& root) {
  CLI::App& group = eti::cli::subcommand_group(root, "log", "Trial-log housekeeping: info, recover, export-inputs");
  add_export(group);

  auto files = std::make_shared<std::vector<std::string>>();
  CLI::App* info = group.add_subcommand("info", "Print a summary of trial logs (ids, duration, outcome, streams)");
  info->add_option("files", *files, "trial logs")->required();
  info->callback([files] {
    int failures = 0;
    for (const std::string& file : *files) {
      try {
        const std::string summary = eti::recorder::format_summary(eti::recorder::summarize_log(file));
        std::cout << file << "\n" << summary;  // the name once: after a failure only the error line names it
      } catch (const eti::Error& e) {
        std::cerr << "eti: error: " << e.what() << "\n";
        ++failures;
      }
    }
    if (failures > 0) throw eti::cli::ExitStatus{1};
  });

  auto options = std::make_shared<RecoverOptions>();
  CLI::App* recover = group.add_subcommand("recover", "Close a killed recording (.partial) as a finished, aborted log");
  recover->add_option("file", options->input, "the .partial file a killed recording left")->required();
  recover->add_option("-o,--output", options->output, "output log (default: the input without .partial)");
  recover->add_flag("--hdf5-1.8", options->hdf5_1_8, "write the HDF5 1.8 file format (MATLAB before R2021b)");
  recover->callback([options] { run_recover(*options); });
});
}  // namespace
