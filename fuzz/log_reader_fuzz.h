// What the log readers' libFuzzer targets share: the invariants of a
// FlightLog a reader returns, and the test of one input. Bad input must end
// in InputError; anything else (another exception, a sanitizer report, a
// broken invariant) is a crash.
#ifndef MAGCAL_FUZZ_LOG_READER_FUZZ_H_
#define MAGCAL_FUZZ_LOG_READER_FUZZ_H_

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "magcal/error.h"
#include "magcal/flight_log.h"

namespace magcal::fuzz {

// Finite readings and times, no empty series, and a Dataset for every
// magnetometer series.
inline void CheckInvariants(const FlightLog& log) {
  for (const auto* list : {&log.magnetometers, &log.accelerometers}) {
    for (const LogSeries& s : *list) {
      if (s.samples.empty() || s.name.empty()) std::abort();
      for (const Sample& x : s.samples) {
        if (!x.b.allFinite() || !std::isfinite(x.t_s)) std::abort();
      }
    }
  }
  for (std::size_t i = 0; i < log.magnetometers.size(); ++i) {
    const Dataset d = DatasetFromLog(log, static_cast<int>(i));
    if (d.samples.size() != log.magnetometers[i].samples.size()) std::abort();
  }
}

// Reads the bytes with `read` (ReadULog, ReadDataFlash) and checks the log.
inline int FuzzLogReader(FlightLog (*read)(std::istream&, const std::string&),
                         const std::uint8_t* bytes, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(bytes), size));
  try {
    CheckInvariants(read(in, "fuzz.log"));
  } catch (const InputError&) {
    // Rejected with a message: fine.
  }
  return 0;
}

}  // namespace magcal::fuzz

#endif  // MAGCAL_FUZZ_LOG_READER_FUZZ_H_
