#pragma once
// The features contract's words for people (data-schema/features-v1.json "columns": "label", "unit"), so that
// explanations name a feature as a reader would ("a trial time of 40 s") from the one declaration.
#include <string>
#include <string_view>

namespace eti::schema {
/// The column's label ("a trial time"); a column the contract does not declare is its own label.
std::string feature_label(std::string_view column);
/// The column's display unit ("s", "N", "%", "1" for counts); empty for a column the contract does not declare.
std::string feature_unit(std::string_view column);
}  // namespace eti::schema
