// libFuzzer target: ReadULog on an arbitrary byte buffer. Bad input must end
// in InputError; anything else (another exception, a sanitizer report, a
// broken invariant of the FlightLog or of its Dataset) is a crash. Built by
// scripts/fuzz.sh.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "magcal/error.h"
#include "magcal/flight_log.h"

namespace {

// What a FlightLog that the reader returns always satisfies: finite
// readings and times, no empty series, and a Dataset for every series.
void CheckInvariants(const magcal::FlightLog& log) {
  for (const auto* list : {&log.magnetometers, &log.accelerometers}) {
    for (const magcal::LogSeries& s : *list) {
      if (s.samples.empty() || s.name.empty()) std::abort();
      for (const magcal::Sample& x : s.samples) {
        if (!x.b.allFinite() || !std::isfinite(x.t_s)) std::abort();
      }
    }
  }
  for (std::size_t i = 0; i < log.magnetometers.size(); ++i) {
    const magcal::Dataset d = magcal::DatasetFromLog(log, static_cast<int>(i));
    if (d.samples.size() != log.magnetometers[i].samples.size()) std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes,
                                      std::size_t size) {
  std::istringstream in(
      std::string(reinterpret_cast<const char*>(bytes), size));
  try {
    CheckInvariants(magcal::ReadULog(in, "fuzz.log"));
  } catch (const magcal::InputError&) {
    // Rejected with a message: fine.
  }
  return 0;
}
