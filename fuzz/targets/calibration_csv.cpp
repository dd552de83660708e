// Calibration point pairs as `eti calibrate PAIRS.csv` reads them: the pairs CSV, then the rigid fit.
#include "eti/common/error.hpp"
#include "eti/interaction/calibration.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const auto pairs =
        eti::interaction::parse_point_pairs_csv(std::string(eti::fuzz::as_text(data, size)), "pairs.csv");
    eti::interaction::fit_rigid_transform(pairs);
  } catch (const eti::Error&) {
    // a clear error is the right outcome for a bad file
  }
  return 0;
}
