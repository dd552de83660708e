// The trial log (data-schema/trial-log-v1.md) through the guarded open every reader uses, then the validator and
// the features reader. The guard reads the file in a child process first: a file on which the HDF5 library itself
// crashes or hangs ends there as an eti::Error (the product's answer), and only files the library reads whole
// reach the project's own readers, whose every failure is then a finding.
#include "eti/schema/trial_log.hpp"

#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/features/features.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static eti::fuzz::ScratchFile file("trial.h5");
  const std::filesystem::path& path = file.write(eti::fuzz::as_text(data, size));
  try {
    // Below libFuzzer's -timeout, so that a file the library loops on is the guard's answer, not a finding.
    eti::h5::check_readable(path, std::chrono::milliseconds(500));
  } catch (const eti::Error&) {
    return 0;
  }
  const eti::schema::ValidationReport report = eti::schema::validate_trial_log(path);
  if (!report.ok()) return 0;  // a clear error is the right outcome for a bad file
  const eti::features::FeatureRow row = eti::features::extract_features(path);
  (void)row;
  return 0;
}
