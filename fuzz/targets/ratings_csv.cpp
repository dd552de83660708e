// The ratings CSV (data-schema/ratings-v1.md) through both of its readers: `eti fit` (joined to a features table
// by make_training_data, 5-point scale) and `eti cohort` (cohort::read_ratings, which takes a file).
#include "eti/cohort/outputs.hpp"
#include "eti/common/csv.hpp"
#include "eti/common/error.hpp"
#include "eti/scoring/dataset.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static eti::fuzz::ScratchFile file("ratings.csv");
  const std::string_view text = eti::fuzz::as_text(data, size);
  try {
    eti::scoring::TrainingOptions options;
    options.scale = 5;
    eti::scoring::make_training_data(eti::parse_csv(eti::fuzz::sample_features_csv(), "features.csv"),
                                     eti::parse_csv(text, "ratings.csv"), options);
  } catch (const eti::Error&) {
    // a clear error is the right outcome for a bad file
  }
  try {
    eti::cohort::read_ratings({file.write(text).string()}, 5);
  } catch (const eti::Error&) {
  }
  return 0;
}
