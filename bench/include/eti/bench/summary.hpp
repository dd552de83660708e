#pragma once
// The markdown summary of an accuracy run: one table per problem (all points, Pareto points marked), the
// substeps-vs-iterations comparison at equal run time, and the side studies (tension per link, cloth compliance and
// iteration independence, spin drift, cantilever calibration, dam-break front, soft-block squeeze).
#include <string>
#include <vector>

#include "eti/bench/sweep.hpp"

namespace eti::bench {
std::string sweep_markdown(const SweepResult& result);
/// The side studies at fixed settings; `quick` shortens the spin run (1e4 instead of 1e5 substeps).
std::string side_studies_markdown(int threads, bool quick);
std::string summary_markdown(const std::vector<SweepResult>& results, const SweepOptions& options,
                             const std::string& command, const std::string& side_studies);
}  // namespace eti::bench
