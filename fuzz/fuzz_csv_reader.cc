// libFuzzer target: ReadCsv on an arbitrary byte buffer. Bad input must end
// in InputError; anything else (another exception, a sanitizer report, a
// broken invariant of the Dataset) is a crash. Built by scripts/fuzz.sh.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "magcal/csv.h"
#include "magcal/error.h"

namespace {

// What a Dataset that ReadCsv returns always satisfies.
void CheckInvariants(const magcal::Dataset& data) {
  for (const magcal::Step& s : data.steps) {
    if (!s.mean.allFinite() || !s.stddev.allFinite() || s.count < 1 ||
        !(s.stddev.minCoeff() >= 0.0) || s.sweep == magcal::Sweep::kNone) {
      std::abort();
    }
  }
  for (const magcal::Sample& s : data.samples) {
    if (!s.b.allFinite()) std::abort();
  }
  if (data.steps.empty() && data.samples.empty()) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(bytes), size));
  try {
    CheckInvariants(magcal::ReadCsv(in, "fuzz.csv"));
  } catch (const magcal::InputError&) {
    // Rejected with a message: fine.
  }
  return 0;
}
