// The scoring model JSON (data-schema/scoring-model-v1.md) as `eti score` reads and applies it: load_model, then
// the model's features read from a features table and every trial scored.
#include "eti/common/csv.hpp"
#include "eti/common/error.hpp"
#include "eti/scoring/dataset.hpp"
#include "eti/scoring/model.hpp"
#include "eti/scoring/score.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static eti::fuzz::ScratchFile file("model.json");
  try {
    const eti::scoring::ScoringModel model = eti::scoring::load_model(file.write(eti::fuzz::as_text(data, size)));
    const eti::scoring::FeatureTable table = eti::scoring::read_feature_table(
        eti::parse_csv(eti::fuzz::sample_features_csv(), "features.csv"), eti::scoring::model_feature_names(model));
    eti::scoring::score_trials(model, table);
  } catch (const eti::Error&) {
    // a clear error is the right outcome for a bad model
  }
  return 0;
}
