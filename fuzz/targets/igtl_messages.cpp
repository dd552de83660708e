// OpenIGTLink messages as the live client (`eti record --input igtl://...`) decodes what a server sends: the input is
// the byte stream of one connection, read message by message until it ends.
#include "eti/common/error.hpp"
#include "eti/recorder/igtl_decode.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  eti::recorder::IgtlBufferSource source(eti::fuzz::as_text(data, size));
  try {
    eti::recorder::IgtlPose pose;
    while (eti::recorder::read_igtl_message(source, pose) != eti::recorder::IgtlRead::end) {
    }
  } catch (const eti::Error&) {
    // a clear error is the right outcome for a bad message
  }
  return 0;
}
