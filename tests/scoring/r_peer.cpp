#include "r_peer.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "run_command.hpp"

namespace eti::test {
bool r_packages_available(const std::vector<std::string>& packages) {
  std::string expr;
  for (const std::string& p : packages) expr += fmt::format("suppressMessages(library({}));", p);
  const CommandResult result = run_command("Rscript -e " + shell_quote(expr + "cat('ok')") + " 2>/dev/null");
  return result.exit_status == 0 && result.stdout_text.find("ok") != std::string::npos;
}

std::string run_r_script(const std::filesystem::path& script) {
  const CommandResult result = run_command("Rscript " + shell_quote(script.string()));
  if (result.exit_status != 0) ADD_FAILURE() << "Rscript failed: " << result.stderr_text;
  return result.stdout_text;
}

void write_design_csv(const std::filesystem::path& path, const Eigen::MatrixXd& x, const std::vector<int>& category,
                      const std::vector<int>& cluster) {
  std::ofstream out(path);
  for (Eigen::Index k = 0; k < x.cols(); ++k) out << "x" << k + 1 << ",";
  out << "y,g\n";
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    for (Eigen::Index k = 0; k < x.cols(); ++k) out << fmt::format("{:.17g},", x(i, k));
    out << category[static_cast<std::size_t>(i)] + 1 << "," << cluster[static_cast<std::size_t>(i)] + 1 << "\n";
  }
}

std::vector<double> parse_numbers(const std::string& text) {
  std::istringstream in(text);
  std::vector<double> values;
  double v = 0;
  while (in >> v) values.push_back(v);
  return values;
}
}  // namespace eti::test
