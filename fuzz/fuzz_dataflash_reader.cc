// libFuzzer target: ReadDataFlash on an arbitrary byte buffer
// (log_reader_fuzz.h). Built by scripts/fuzz.sh.
#include "log_reader_fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
  return magcal::fuzz::FuzzLogReader(magcal::ReadDataFlash, bytes, size);
}
