#include "eti/scoring/model.hpp"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"

namespace eti::scoring {
namespace {
using nlohmann::json;

json optional_number(const std::optional<double>& value) {
  return value && std::isfinite(*value) ? json(*value) : json(nullptr);
}

json estimate_json(const Estimate& e) {
  return json{{"estimate", e.estimate}, {"se", optional_number(e.se)}, {"p", optional_number(e.p)}};
}

[[noreturn]] void fail(const std::string& source, const std::string& where, const std::string& what) {
  throw Error(fmt::format("{}: {}: {}", source, where, what));
}

const json& member(const json& object, const char* key, const std::string& source, const std::string& where) {
  if (!object.is_object()) fail(source, where, "expected an object");
  const auto it = object.find(key);
  if (it == object.end()) fail(source, where, fmt::format("missing \"{}\"", key));
  return *it;
}

double number(const json& value, const std::string& source, const std::string& where) {
  if (!value.is_number()) fail(source, where, "expected a number");
  const double v = value.get<double>();
  if (!std::isfinite(v)) fail(source, where, "not finite");
  return v;
}

std::optional<double> optional_number_at(const json& object, const char* key, const std::string& source,
                                         const std::string& where) {
  const auto it = object.find(key);
  if (it == object.end() || it->is_null()) return std::nullopt;
  return number(*it, source, where + "." + key);
}

std::string text(const json& value, const std::string& source, const std::string& where) {
  if (!value.is_string()) fail(source, where, "expected a string");
  return value.get<std::string>();
}

Estimate estimate_from(const json& object, const std::string& source, const std::string& where) {
  Estimate e;
  e.estimate = number(member(object, "estimate", source, where), source, where + ".estimate");
  e.se = optional_number_at(object, "se", source, where);
  e.p = optional_number_at(object, "p", source, where);
  return e;
}
}  // namespace

void ScoringModel::validate(const std::string& source) const {
  if (scale < 2) fail(source, "scale", "must be at least 2");
  if (level_scores.size() < 2) fail(source, "levels", "need at least two levels");
  for (std::size_t k = 0; k < level_scores.size(); ++k) {
    if (level_scores[k] < 1 || level_scores[k] > scale) fail(source, fmt::format("levels[{}]", k), "outside 1..scale");
    if (k && level_scores[k] <= level_scores[k - 1]) fail(source, "levels", "must be strictly increasing");
  }
  if (intercepts.size() + 1 != level_scores.size())
    fail(source, "intercepts",
         fmt::format("{} intercepts for {} levels (need levels - 1)", intercepts.size(), level_scores.size()));
  for (std::size_t j = 1; j < intercepts.size(); ++j)
    if (!(intercepts[j].estimate > intercepts[j - 1].estimate))
      fail(source, "intercepts", "must be strictly increasing");
  std::set<std::string> listed;
  for (const FeatureRange& f : features) listed.insert(f.name);
  for (std::size_t k = 0; k < terms.size(); ++k) {
    const Term& term = terms[k].term;
    if (term.factors.empty() || term.factors.size() > 2)
      fail(source, fmt::format("terms[{}].factors", k), "a term has one or two factors");
    for (const TermFactor& factor : term.factors) {
      if (!listed.count(factor.feature))
        fail(source, fmt::format("terms[{}]", k),
             fmt::format("feature '{}' is not listed in \"features\"", factor.feature));
      if (factor.lower && factor.upper && !(*factor.lower < *factor.upper))
        fail(source, fmt::format("terms[{}]", k), "piece with lower >= upper");
    }
  }
}

json model_json(const ScoringModel& model) {
  json intercepts = json::array();
  for (std::size_t j = 0; j < model.intercepts.size(); ++j) {
    json entry = estimate_json(model.intercepts[j]);
    entry["name"] = fmt::format("score <= {}", model.level_scores[j]);
    intercepts.push_back(entry);
  }
  json terms = json::array();
  for (const ModelTerm& t : model.terms) {
    json factors = json::array();
    for (const TermFactor& f : t.term.factors)
      factors.push_back(
          {{"feature", f.feature}, {"lower", optional_number(f.lower)}, {"upper", optional_number(f.upper)}});
    json entry = json{{"name", t.term.name()},
                      {"factors", factors},
                      {"coefficient", t.coefficient.estimate},
                      {"se", optional_number(t.coefficient.se)},
                      {"p", optional_number(t.coefficient.p)}};
    terms.push_back(entry);
  }
  json features = json::array();
  for (const FeatureRange& f : model.features)
    features.push_back(
        {{"name", f.name}, {"training_min", optional_number(f.min)}, {"training_max", optional_number(f.max)}});
  return json{{"schema", kModelSchemaName},
              {"schema_version", kModelSchemaVersion},
              {"convention", kModelConvention},
              {"link", "logit"},
              {"scale", model.scale},
              {"levels", model.level_scores},
              {"intercepts", intercepts},
              {"terms", terms},
              {"features", features},
              {"features_version", model.features_version},
              {"training",
               {{"trials", model.training.trials},
                {"subjects", model.training.subjects},
                {"loocv_accuracy", optional_number(model.training.loocv_accuracy)},
                {"cv", "leave-one-subject-out"},
                {"covariance", model.training.covariance},
                {"reference", model.training.reference},
                {"warnings", model.training.warnings},
                {"rater", model.training.rater},
                {"source", model.training.source}}},
              {"pipeline_options", json::parse(model.pipeline_options_json)},
              {"tool", {{"name", "eti"}, {"version", model.tool_version}, {"git", model.tool_git}}}};
}

ScoringModel model_from_parsed_json(const json& j, const std::string& source) {
  ScoringModel model;
  if (!j.is_object()) fail(source, "$", "expected a JSON object");
  if (text(member(j, "schema", source, "$"), source, "schema") != kModelSchemaName)
    fail(source, "schema", fmt::format("not an {} file", kModelSchemaName));
  const std::string version = text(member(j, "schema_version", source, "$"), source, "schema_version");
  if (version.substr(0, version.find('.')) != "1")
    fail(source, "schema_version", fmt::format("version {} is not supported (this tool reads 1.x)", version));
  if (j.contains("link") && j["link"] != "logit") fail(source, "link", "only \"logit\" is supported");
  const json& scale = member(j, "scale", source, "$");
  if (!scale.is_number_integer()) fail(source, "scale", "expected an integer");
  model.scale = scale.get<int>();
  const json& levels = member(j, "levels", source, "$");
  if (!levels.is_array()) fail(source, "levels", "expected an array");
  for (std::size_t k = 0; k < levels.size(); ++k) {
    if (!levels[k].is_number_integer()) fail(source, fmt::format("levels[{}]", k), "expected an integer");
    model.level_scores.push_back(levels[k].get<int>());
  }
  const json& intercepts = member(j, "intercepts", source, "$");
  if (!intercepts.is_array()) fail(source, "intercepts", "expected an array");
  for (std::size_t k = 0; k < intercepts.size(); ++k)
    model.intercepts.push_back(estimate_from(intercepts[k], source, fmt::format("intercepts[{}]", k)));
  const json& terms = member(j, "terms", source, "$");
  if (!terms.is_array()) fail(source, "terms", "expected an array");
  for (std::size_t k = 0; k < terms.size(); ++k) {
    const std::string where = fmt::format("terms[{}]", k);
    ModelTerm term;
    const json& factors = member(terms[k], "factors", source, where);
    if (!factors.is_array()) fail(source, where + ".factors", "expected an array");
    for (std::size_t f = 0; f < factors.size(); ++f) {
      const std::string fw = fmt::format("{}.factors[{}]", where, f);
      TermFactor factor;
      factor.feature = text(member(factors[f], "feature", source, fw), source, fw + ".feature");
      factor.lower = optional_number_at(factors[f], "lower", source, fw);
      factor.upper = optional_number_at(factors[f], "upper", source, fw);
      term.term.factors.push_back(factor);
    }
    term.coefficient.estimate = number(member(terms[k], "coefficient", source, where), source, where + ".coefficient");
    term.coefficient.se = optional_number_at(terms[k], "se", source, where);
    term.coefficient.p = optional_number_at(terms[k], "p", source, where);
    model.terms.push_back(term);
  }
  const json& features = member(j, "features", source, "$");
  if (!features.is_array()) fail(source, "features", "expected an array");
  for (std::size_t k = 0; k < features.size(); ++k) {
    const std::string where = fmt::format("features[{}]", k);
    FeatureRange range;
    range.name = text(member(features[k], "name", source, where), source, where + ".name");
    range.min = optional_number_at(features[k], "training_min", source, where);
    range.max = optional_number_at(features[k], "training_max", source, where);
    model.features.push_back(range);
  }
  if (j.contains("features_version") && j["features_version"].is_string())
    model.features_version = j["features_version"];
  if (j.contains("training") && j["training"].is_object()) {
    const json& t = j["training"];
    if (t.contains("trials") && t["trials"].is_number_integer()) model.training.trials = t["trials"];
    if (t.contains("subjects") && t["subjects"].is_number_integer()) model.training.subjects = t["subjects"];
    model.training.loocv_accuracy = optional_number_at(t, "loocv_accuracy", source, "training");
    if (t.contains("source") && t["source"].is_string()) model.training.source = t["source"];
    if (t.contains("rater") && t["rater"].is_string()) model.training.rater = t["rater"];
    if (t.contains("covariance") && t["covariance"].is_string()) model.training.covariance = t["covariance"];
    if (t.contains("reference") && t["reference"].is_string()) model.training.reference = t["reference"];
    if (t.contains("warnings") && t["warnings"].is_array())
      for (const json& w : t["warnings"])
        if (w.is_string()) model.training.warnings.push_back(w.get<std::string>());
  }
  if (j.contains("pipeline_options")) model.pipeline_options_json = j["pipeline_options"].dump();
  if (j.contains("tool") && j["tool"].is_object()) {
    if (j["tool"].contains("version") && j["tool"]["version"].is_string()) model.tool_version = j["tool"]["version"];
    if (j["tool"].contains("git") && j["tool"]["git"].is_string()) model.tool_git = j["tool"]["git"];
  }
  model.validate(source);
  return model;
}

std::string model_to_json(const ScoringModel& model) { return model_json(model).dump(2); }

ScoringModel model_from_json(std::string_view text, const std::string& source) {
  json parsed;
  try {
    parsed = json::parse(text);
  } catch (const json::exception& error) {  // a syntax error, or a number such as 1e309 out of range
    throw Error(fmt::format("{}: not valid JSON ({})", source, error.what()));
  }
  return model_from_parsed_json(parsed, source);
}

ScoringModel load_model(const std::filesystem::path& path) {
  return model_from_json(read_text_file(path), path.string());
}

void save_model(const std::filesystem::path& path, const ScoringModel& model) {
  model.validate(path.string());
  write_text_atomically(path, model_to_json(model) + "\n");
}
}  // namespace eti::scoring
