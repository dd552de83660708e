// Device stream files (data-schema/device-stream-v1.md), read whole before `eti record --input FILE` starts.
#include "eti/recorder/device_stream_csv.hpp"

#include "eti/common/error.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    eti::recorder::parse_device_stream(eti::fuzz::as_text(data, size), "stream.csv");
  } catch (const eti::Error&) {
    // a clear error is the right outcome for a bad file
  }
  return 0;
}
