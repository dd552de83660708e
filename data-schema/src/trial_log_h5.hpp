#pragma once
// The HDF5 side of the trial-log contract, for the schema module's own sources (the writer, the reader, the
// validator): other modules read and write logs through TrialLogReader and TrialLogWriter.
#include "eti/common/h5.hpp"
#include "eti/schema/trial_log_reader.hpp"

namespace eti::schema {
/// Writes the /outcome group of a finished log.
void write_outcome(hid_t file, const LoggedOutcome& outcome);
}  // namespace eti::schema
