// Flight-controller logs: the format from the first bytes, the reader it
// names, and the Dataset of one magnetometer series.
#include "magcal/flight_log.h"
#include "magcal/units.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <vector>

#include "io/log_bytes.h"
#include "magcal/error.h"

namespace magcal {

const char* ToString(LogFormat format) {
  switch (format) {
    case LogFormat::kULog:
      return "ulog";
    case LogFormat::kDataFlash:
      return "dataflash";
    case LogFormat::kNotALog:
      break;
  }
  return "csv";
}

LogFormat DetectLogFormat(std::string_view head) {
  // ULog: "ULog" then 0x01 0x12 0x35 (the version byte follows).
  static constexpr char kULogMagic[] = {'U', 'L', 'o', 'g', 0x01, 0x12, 0x35};
  if (head.size() >= sizeof kULogMagic &&
      std::memcmp(head.data(), kULogMagic, sizeof kULogMagic) == 0) {
    return LogFormat::kULog;
  }
  // DataFlash: the message header 0xA3 0x95 and type 128 (FMT), with which
  // every log starts (the FMT of FMT itself).
  if (head.size() >= 3 && static_cast<unsigned char>(head[0]) == 0xA3 &&
      static_cast<unsigned char>(head[1]) == 0x95 &&
      static_cast<unsigned char>(head[2]) == 0x80) {
    return LogFormat::kDataFlash;
  }
  return LogFormat::kNotALog;
}

namespace {

std::ifstream OpenBinary(const std::string& path) {
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int e = errno;
    throw InputError(path, 0, 0,
                     std::string("cannot open: ") +
                         (e != 0 ? std::strerror(e) : "unknown error"));
  }
  return in;
}

}  // namespace

LogFormat DetectLogFormat(const std::string& path) {
  std::ifstream in = OpenBinary(path);
  char head[8] = {};
  in.read(head, sizeof head);
  return DetectLogFormat(
      std::string_view(head, static_cast<std::size_t>(in.gcount())));
}

FlightLog ReadFlightLog(const std::string& path) {
  const LogFormat format = DetectLogFormat(path);
  std::ifstream in = OpenBinary(path);
  switch (format) {
    case LogFormat::kULog:
      return ReadULog(in, path);
    case LogFormat::kDataFlash:
      return ReadDataFlash(in, path);
    case LogFormat::kNotALog:
      break;
  }
  internal::ThrowAtByte(path, 0,
                        "expected a ULog (\"ULog\" 0x01 0x12 0x35) or "
                        "DataFlash (0xA3 0x95 0x80) log");
}

Dataset DatasetFromLog(const FlightLog& log, int index) {
  const auto present = [&log]() {
    std::string s;
    for (std::size_t i = 0; i < log.magnetometers.size(); ++i) {
      const LogSeries& m = log.magnetometers[i];
      s += (i > 0 ? ", " : "") + std::to_string(i) + " = " + m.name +
           " instance " + std::to_string(m.instance) + " (" +
           std::to_string(m.samples.size()) + " samples)";
    }
    return s.empty() ? std::string("none") : s;
  };
  if (index < 0 ||
      static_cast<std::size_t>(index) >= log.magnetometers.size()) {
    throw InputError(log.source, 0, 0,
                     "no magnetometer series " + std::to_string(index) +
                         "; present: " + present());
  }
  const LogSeries& m = log.magnetometers[static_cast<std::size_t>(index)];
  if (m.samples.empty()) {
    throw InputError(log.source, 0, 0,
                     "magnetometer series " + std::to_string(index) +
                         " has no samples; present: " + present());
  }
  Dataset data;
  data.kind = DataKind::kFreeRotation;
  data.source = log.source + " (" + m.name + " instance " +
                std::to_string(m.instance) + ")";
  data.samples = m.samples;
  data.warnings = log.warnings;
  // PX4's calibrated series: what it logs after its own calibration.
  if (m.name.rfind("vehicle_magnetometer", 0) == 0) {
    data.warnings.push_back(
        {WarningCode::kCalibratedInput,
         "vehicle_magnetometer is PX4's calibrated field (CAL_MAG* applied on "
         "board): a "
         "calibration of it is relative to the parameters in force, not one to "
         "load as it "
         "is; calibrate the raw sensor_mag series instead (--list)"});
  } else if (m.name.rfind("sensor_combined", 0) == 0) {
    data.warnings.push_back({WarningCode::kCalibratedInput,
                             "sensor_combined.magnetometer_ga: PX4 releases of "
                             "this layout applied the "
                             "CAL_MAG0_* offsets and scales in the driver "
                             "before logging; where --list shows "
                             "them other than 0 and 1, the field is already "
                             "calibrated and an export is "
                             "relative to them"});
  }
  // "gauss" (PX4), "mG" (ArduPilot): the export converts from them.
  FieldUnits units = FieldUnits::kRaw;
  if (FieldUnitsFromString(m.units, &units)) data.units = units;
  return data;
}

}  // namespace magcal
