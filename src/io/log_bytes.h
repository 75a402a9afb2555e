// What the ULog and DataFlash readers share: the file's bytes, little-endian
// loads that do not depend on the host's byte order, errors at a byte
// offset, the series being filled, and LogBytes, the base of both readers
// (the bytes, the log being built, a message cut short, the log's end).
#ifndef MAGCAL_IO_LOG_BYTES_H_
#define MAGCAL_IO_LOG_BYTES_H_

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <istream>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "magcal/error.h"
#include "magcal/flight_log.h"

namespace magcal::internal {

// Every byte of `in` (memory: the stream's length). Throws InputError if the
// stream fails before its end.
std::string ReadAllBytes(std::istream& in, const std::string& name);

// InputError "NAME: byte OFFSET: WHAT".
[[noreturn]] void ThrowAtByte(const std::string& name, std::size_t offset,
                              const std::string& what);

// Little-endian unsigned integer of `n` bytes (n <= 8) at p.
inline std::uint64_t LoadUnsigned(const unsigned char* p, int n) {
  std::uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
inline std::int64_t LoadSigned(const unsigned char* p, int n) {
  const std::uint64_t u = LoadUnsigned(p, n);
  if (n == 8) {
    std::int64_t s;
    std::memcpy(&s, &u, sizeof s);
    return s;
  }
  const std::uint64_t sign = std::uint64_t{1} << (8 * n - 1);
  // Two's complement of an n-byte value, without overflow.
  return (u & sign) ? -static_cast<std::int64_t>((~u + 1) & ((sign << 1) - 1))
                    : static_cast<std::int64_t>(u);
}
inline float LoadFloat(const unsigned char* p) {
  const std::uint32_t u = static_cast<std::uint32_t>(LoadUnsigned(p, 4));
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}
inline double LoadDouble(const unsigned char* p) {
  const std::uint64_t u = LoadUnsigned(p, 8);
  double d;
  std::memcpy(&d, &u, sizeof d);
  return d;
}

// Text of a fixed-size char field, up to its first NUL.
inline std::string FixedString(const unsigned char* p, std::size_t n) {
  std::size_t len = 0;
  while (len < n && p[len] != 0) ++len;
  return std::string(reinterpret_cast<const char*>(p), len);
}

// The series of a log while it is read, keyed by (rank, name, instance):
// rank orders the kinds of series (raw sensors first).
class SeriesCollector {
 public:
  // The series (created empty on first use).
  LogSeries* Get(int rank, const std::string& name, int instance,
                 const std::string& units);
  // Appends b at t_s unless b is not finite (counted instead).
  void Add(LogSeries* s, double t_s, double x, double y, double z);
  // The series in key order, and a warning for skipped samples.
  std::vector<LogSeries> Take(std::vector<Warning>* warnings);

 private:
  std::map<std::tuple<int, std::string, int>, LogSeries> series_;
  std::size_t non_finite_ = 0;
};

// The base of the ULog and DataFlash readers: the file's bytes, its name
// for the messages, and the log being built from them.
class LogBytes {
 protected:
  LogBytes(std::string bytes, std::string name, LogFormat format);

  [[noreturn]] void Fail(std::size_t at, const std::string& what) const {
    ThrowAtByte(name_, at, what);
  }
  // A message at byte `at` that the end of the file cuts short: an error
  // (`failure`) while no data message was read, else `warning` in the log.
  void CutShort(std::size_t at, const std::string& failure,
                const std::string& warning);
  // The log read: its series (and their warnings) and `counts`, the data
  // messages by name.
  FlightLog Finish(const std::map<std::string, std::size_t>& counts);

  std::string bytes_;
  const unsigned char* data_ = nullptr;
  std::string name_;
  SeriesCollector mags_, accels_;
  FlightLog log_;
  std::size_t data_messages_ = 0;
};

}  // namespace magcal::internal

#endif  // MAGCAL_IO_LOG_BYTES_H_
