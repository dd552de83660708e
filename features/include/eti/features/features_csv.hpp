#pragma once
// The features CSV (contract: /work/notes/features_csv_contract.md, restated in data-schema/features-v1.md) and
// the same rows as JSON.
#include <string>
#include <string_view>
#include <vector>

#include "eti/features/features.hpp"

namespace eti::features {

/// Header + one line per row, "\n" line ends, NA for missing values, shortest round-trip numbers.
std::string features_csv(const std::vector<FeatureRow>& rows);

/// Parses a features CSV written by features_csv (columns selected by name; extra columns ignored; duplicated or
/// missing columns, bad numbers and ragged rows are eti::Error naming the line).
std::vector<FeatureRow> parse_features_csv(std::string_view text);

/// The rows as JSON text (two-space indent): {"features_version", "columns": [{name, unit}], "trials": [{ids...,
/// "features": {name: number|null}, "na_reasons": {name: reason}, "log_error": text?}]}
std::string features_json(const std::vector<FeatureRow>& rows);
}  // namespace eti::features
