#include "eti/scoring/outcome.hpp"

#include <fmt/format.h>

#include "eti/common/error.hpp"
#include "eti/schema/log_enums.hpp"

namespace eti::scoring {
namespace {
// "none, trachea, esophagus, aborted": the declared outcomes in code order (codes from 0 up).
std::string declared_outcomes() {
  std::string names;
  for (std::int64_t code = 0; const std::optional<schema::Outcome> outcome = schema::outcome_from_code(code); ++code)
    names += (names.empty() ? "" : ", ") + std::string(schema::name(*outcome));
  return names;
}
}  // namespace

TrialOutcome parse_outcome(std::string_view text) {
  if (text.empty() || text == "NA") return std::nullopt;
  if (const std::optional<schema::Outcome> outcome = schema::outcome_from_name(text)) return outcome;
  throw Error(fmt::format("'{}' is not an outcome: one of {}, or NA", text, declared_outcomes()));
}

std::string_view outcome_text(const TrialOutcome& outcome) { return outcome ? schema::name(*outcome) : "NA"; }

std::string_view tube_description(const TrialOutcome& outcome) {
  if (!outcome) return "the features give no outcome";
  switch (*outcome) {
    case schema::Outcome::trachea:
      return "the tube ended in the trachea";
    case schema::Outcome::esophagus:
      return "the tube ended in the esophagus";
    case schema::Outcome::none:
      return "the trial ended with the tube in neither the trachea nor the esophagus";
    case schema::Outcome::aborted:
      return "the trial was aborted";
  }
  return {};
}

std::string outcome_caveat(const TrialOutcome& outcome) {
  if (in_trachea(outcome)) return {};
  return fmt::format("Tube {} the trachea (outcome {}: {}); the score does not see the outcome.",
                     outcome ? "not in" : "not known to be in", outcome ? outcome_text(outcome) : "unknown",
                     tube_description(outcome));
}
}  // namespace eti::scoring
