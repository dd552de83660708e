#pragma once
// The human-readable account of a pipeline run (Markdown) and a picture of the tree (PNG via cairo).
#include <filesystem>
#include <string>

#include "eti/scoring/model.hpp"
#include "eti/scoring/pipeline.hpp"

namespace eti::scoring {

struct ReportInputs {
  std::string features_path, ratings_path, model_path;
  std::string tree_image;     // file name of the tree picture, relative to the report ("" for none)
  bool model_written = true;  // false when an intercept-only result was refused (no --allow-empty)
};

/// Every step: screening table, collinear drops, tree (text + image link), candidates, forward-selection path
/// with each candidate's chi-square, LOSO accuracy of each model in S, final coefficients (as seed table 6.2).
std::string render_report(const PipelineResult& result, const TrainingData& data, const ScoringModel& model,
                          const PipelineOptions& options, const ReportInputs& inputs);

/// Draws the tree as a PNG (atomically written).
void write_tree_png(const ClassificationTree& tree, const std::filesystem::path& path);
}  // namespace eti::scoring
