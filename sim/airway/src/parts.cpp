#include "eti/airway/parts.hpp"

#include <array>

namespace eti::airway {
namespace {
constexpr std::array<std::string_view, kPartCount> kLabels = {"skull",       "upper_gums", "mandible",   "neck",
                                                              "body_tissue", "tongue",     "epiglottis", "vallecula",
                                                              "uvula",       "glottis",    "trachea",    "esophagus"};
}

std::string_view part_label(Part part) { return part_label(static_cast<std::int32_t>(part)); }

std::string_view part_label(std::int32_t label_value) {
  if (label_value < 0 || label_value >= kPartCount) return "unknown";
  return kLabels[static_cast<std::size_t>(label_value)];
}

std::optional<Part> part_from_label(std::string_view label) {
  for (int i = 0; i < kPartCount; ++i)
    if (kLabels[static_cast<std::size_t>(i)] == label) return static_cast<Part>(i);
  return std::nullopt;
}
}  // namespace eti::airway
