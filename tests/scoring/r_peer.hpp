#pragma once
// Helpers for tests that compare against R (ordinal::clm, rpart): availability check, CSV writing, and
// reading numbers back.
#include <Eigen/Dense>
#include <filesystem>
#include <string>
#include <vector>

namespace eti::test {
/// True when Rscript runs and every package loads.
bool r_packages_available(const std::vector<std::string>& packages);
/// Runs an R script file and returns its stdout; fails the calling test (ADD_FAILURE) on a non-zero exit.
std::string run_r_script(const std::filesystem::path& script);
/// Writes columns x1..xp, y (1-based category), g (cluster) to a CSV for R.
void write_design_csv(const std::filesystem::path& path, const Eigen::MatrixXd& x, const std::vector<int>& category,
                      const std::vector<int>& cluster);
/// Parses whitespace-separated numbers.
std::vector<double> parse_numbers(const std::string& text);
}  // namespace eti::test
