#pragma once
#include <stdexcept>
#include <string>

namespace eti {
/// The one error type the toolchain throws for bad input or failed numerics. Its message is a single line
/// that names the problem (file, dataset, row, column); the CLI prints it and exits non-zero.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};
}  // namespace eti
