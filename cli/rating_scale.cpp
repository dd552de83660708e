#include "rating_scale.hpp"

#include <fmt/format.h>

#include "eti/common/error.hpp"
#include "eti/schema/trial_log.hpp"
#include "eti/scoring/model.hpp"

namespace eti::cli {
int rating_scale(const std::string& command, const std::string& model_path, int given_scale) {
  const std::string source = model_path.empty() ? std::string("models/seed-table-6.2.json (shipped)") : model_path;
  const scoring::ScoringModel model =
      model_path.empty() ? scoring::model_from_json(schema::embedded_text("seed-table-6.2.json"), source)
                         : scoring::load_model(model_path);
  if (given_scale > 0 && given_scale != model.scale)
    throw Error(
        fmt::format("{}: --scale {} disagrees with the {}-point scale of the model {} (give --model for "
                    "ratings on another scale)",
                    command, given_scale, model.scale, source));
  return model.scale;
}
}  // namespace eti::cli
