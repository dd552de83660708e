#pragma once
// The rating scale of eti view and eti rate: the scale of the scoring model the ratings are for (--model FILE, or the
// shipped models/seed-table-6.2.json), so ratings never reach `eti fit` or `eti cohort` on another scale.
#include <string>

namespace eti::cli {
/// The scale of the model at `model_path` (empty: the shipped model). `given_scale` > 0 (a --scale on the command
/// line) must equal it: otherwise eti::Error (one line, naming `command`, both scales and the model).
int rating_scale(const std::string& command, const std::string& model_path, int given_scale);

/// The help text of --model and --scale.
inline constexpr const char* kModelHelp =
    "scoring model JSON the ratings are for; its scale is the rating scale (default: the shipped "
    "models/seed-table-6.2.json, 3 points)";
inline constexpr const char* kScaleHelp =
    "points of the rating scale; must equal the model's (default: the model's scale)";
}  // namespace eti::cli
