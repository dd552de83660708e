#pragma once
// The HDF5 side of the trial-log contract, for the schema module's own sources (the writer, the reader, the
// validator): other modules read and write logs through TrialLogReader and TrialLogWriter.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string_view>

#include "eti/common/h5.hpp"
#include "eti/schema/trial_log_reader.hpp"

namespace eti::schema {
/// The parsed machine-readable trial-log schema (the same JSON that ships in data-schema/).
const nlohmann::json& trial_log_schema();
/// The schema's entry for a concrete dataset path such as "probes/gum_force_N" or "inputs/scope/position_m"
/// (wildcard groups match any name). Throws eti::Error when the schema has no such dataset. The writer takes
/// dtypes, shapes and units from it.
const nlohmann::json& dataset_spec(std::string_view path);
/// The schema's entry for a concrete group path ("meta", "inputs/scope"), or throws.
const nlohmann::json& group_spec(std::string_view path);

/// Opens a trial log for reading after checking that it is HDF5, names the trial-log schema and has a major
/// version this tool reads. Throws eti::Error with a one-line message otherwise.
h5::Handle open_trial_log(const std::filesystem::path& path);
/// Writes the root attributes every trial log starts with (schema name, this tool's version, creation time).
void write_trial_log_header(hid_t file);
/// Writes the /outcome group of a finished log.
void write_outcome(hid_t file, const LoggedOutcome& outcome);
}  // namespace eti::schema
