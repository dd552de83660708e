// The features CSV (data-schema/features-v1.md) through both of its readers: features::parse_features_csv (cohort,
// compare) and the scoring table reader (fit, score: RFC 4180 parse_csv, then the contract columns by name).
#include "eti/features/features_csv.hpp"

#include "eti/common/csv.hpp"
#include "eti/common/error.hpp"
#include "eti/scoring/dataset.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text = eti::fuzz::as_text(data, size);
  try {
    eti::features::parse_features_csv(text);
  } catch (const eti::Error&) {
    // a clear error is the right outcome for a bad file
  }
  try {
    eti::scoring::read_feature_table(eti::parse_csv(text, "features.csv"), eti::scoring::contract_feature_names());
  } catch (const eti::Error&) {
  }
  return 0;
}
