// libFuzzer target: ReadCsv on an arbitrary byte buffer. Bad input must end
// in InputError; anything else (another exception, a sanitizer report, a
// broken invariant of the Dataset) is a crash. Built by scripts/fuzz.sh.
// The buffer's size picks the read options (the delimiter detected or
// given, a header or none, the field by position, the units given), so that
// every input is read whole as CSV and the corpus keeps its meaning.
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
  magcal::ReadOptions options;
  switch (size % 8) {
    case 1: options.delimiter = ';'; break;
    case 2: options.delimiter = '\t'; break;
    case 3: options.delimiter = ' '; break;
    case 4: options.no_header = true; break;
    case 5: options.field_positions = {2, 3, 4}; break;
    case 6: options.units = magcal::FieldUnits::kMicrotesla; break;
    default: break;  // 0, 7: the defaults (the delimiter detected)
  }
  try {
    CheckInvariants(magcal::ReadCsv(in, "fuzz.csv", options));
  } catch (const magcal::InputError&) {
    // Rejected with a message: fine.
  }
  return 0;
}
