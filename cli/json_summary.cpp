#include "json_summary.hpp"

#include <cmath>
#include <iostream>

namespace eti::cli {
void print_json(const nlohmann::ordered_json& summary) {
  std::cout << summary.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) << "\n" << std::flush;
}

nlohmann::ordered_json number_or_null(double value) {
  return std::isfinite(value) ? nlohmann::ordered_json(value) : nlohmann::ordered_json();
}
}  // namespace eti::cli
