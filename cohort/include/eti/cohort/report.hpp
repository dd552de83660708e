#pragma once
// The self-contained HTML report of a cohort run: every chart is a cairo PNG embedded as a data URI.
#include <string>
#include <vector>

#include "eti/cohort/cohort.hpp"
#include "eti/cohort/outputs.hpp"

namespace eti::cohort {

/// Sections: overview (per-trainee table), score distribution (with the count of scored trials whose tube is not
/// known to be in the trachea), per trainee the learning curve and a trial table (score, outcome beside it, marked
/// when not trachea, explanation), each trainee's features against the cohort, flagged trials, rater agreement,
/// condition comparison (when requested), links to each trial's rendered views (files beside the log named
/// <log stem>.* with .png/.mp4/.webm/.html).
std::string html_report(const std::vector<features::FeatureRow>& rows, const scoring::ScoringModel& model,
                        const CohortAnalysis& analysis, const CohortOptions& options);
}  // namespace eti::cohort
