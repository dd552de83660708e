#pragma once
// A trial's outcome beside its score. A scoring model sees the performance features only, never the outcome, so a
// trial whose tube did not end in the trachea can score as well as a competent one; every output that shows a score
// therefore shows the outcome and says when the tube is not (known to be) in the trachea. The outcomes are those the
// trial-log schema declares (data-schema/trial-log-v1.json enums.outcome, eti/schema/log_enums.hpp).
#include <optional>
#include <string>
#include <string_view>

#include "eti/schema/log_enums.hpp"

namespace eti::scoring {

/// A trial's outcome; nullopt when it is unknown (no outcome column, an empty cell or NA).
using TrialOutcome = std::optional<schema::Outcome>;

/// The outcome a features-CSV cell names: a declared outcome, or unknown for "" and "NA". Throws eti::Error for any
/// other text ("'X' is not an outcome: one of none, trachea, esophagus, aborted, or NA"), without file or row.
TrialOutcome parse_outcome(std::string_view text);

/// The schema's name of the outcome, or "NA" when it is unknown (as the scores CSV writes it).
std::string_view outcome_text(const TrialOutcome& outcome);

/// True for trachea only: an unknown outcome is not known to be a tube in the trachea.
constexpr bool in_trachea(const TrialOutcome& outcome) { return outcome == schema::Outcome::trachea; }

/// What the outcome says of the tube, e.g. "the tube ended in the esophagus".
std::string_view tube_description(const TrialOutcome& outcome);

/// The sentence an explanation starts with when the tube is not known to be in the trachea, e.g. "Tube not in the
/// trachea (outcome esophagus: the tube ended in the esophagus); the score does not see the outcome." Empty for
/// trachea.
std::string outcome_caveat(const TrialOutcome& outcome);
}  // namespace eti::scoring
