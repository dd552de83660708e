#pragma once
// Runs a Python peer (/usr/bin/python3 with numpy, scipy, pywt) on a file of signals and returns its stdout.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

namespace eti::features::test {

inline bool python_peer_available() {
  return std::system("/usr/bin/python3 -c 'import numpy, scipy.signal, pywt' > /dev/null 2>&1") == 0;
}

/// Writes one signal per line (values separated by spaces, %.17g) to `signals_path`.
inline void write_signals(const std::filesystem::path& signals_path, const std::vector<std::vector<double>>& signals) {
  std::ofstream out(signals_path);
  char buffer[32];
  for (const auto& signal : signals) {
    for (std::size_t i = 0; i < signal.size(); ++i) {
      std::snprintf(buffer, sizeof buffer, "%.17g", signal[i]);
      out << (i ? " " : "") << buffer;
    }
    out << "\n";
  }
}

/// Runs `script` (written to script_path) with the signals file as its argument; returns stdout, or throws.
inline std::string run_python_peer(const std::filesystem::path& script_path, const std::string& script,
                                   const std::filesystem::path& signals_path) {
  std::ofstream(script_path) << script;
  const std::string command = "/usr/bin/python3 '" + script_path.string() + "' '" + signals_path.string() + "'";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  if (!pipe) throw std::runtime_error("cannot run " + command);
  std::string output;
  char chunk[4096];
  while (std::size_t got = std::fread(chunk, 1, sizeof chunk, pipe.get())) output.append(chunk, got);
  return output;
}
}  // namespace eti::features::test
