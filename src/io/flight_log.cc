// Flight-controller logs: the format from the first bytes, the reader it
// names, and the Dataset of one magnetometer series.
#include "magcal/flight_log.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <vector>

#include "io/log_bytes.h"
#include "magcal/error.h"
#include "magcal/units.h"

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

namespace {

double Median(std::vector<double> v) {
  const std::size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(h),
                   v.end());
  const double upper = v[h];
  if (v.size() % 2 == 1) return upper;
  return 0.5 *
         (upper + *std::max_element(
                      v.begin(), v.begin() + static_cast<std::ptrdiff_t>(h)));
}

}  // namespace

bool LogPosition(const std::vector<GpsFix>& gps, GeoPosition* where,
                 double* utc_year, std::size_t* fixes,
                 bool* height_above_ellipsoid) {
  std::vector<double> lat, lon, height;
  *utc_year = std::numeric_limits<double>::quiet_NaN();
  *height_above_ellipsoid = false;
  for (const GpsFix& f : gps) {
    if (f.fix_type < 3 || !(std::abs(f.latitude_deg) <= 90.0)) continue;
    // Longitudes about the first one's, so that a median across the
    // antimeridian (180 deg) is not the far side of the Earth.
    const double lon0 = lon.empty() ? f.longitude_deg : lon.front();
    lat.push_back(f.latitude_deg);
    lon.push_back(lon0 + std::remainder(f.longitude_deg - lon0, 360.0));
    height.push_back(f.height_km);
    *height_above_ellipsoid = f.height_above_ellipsoid;
    if (!std::isfinite(*utc_year) && std::isfinite(f.utc_year))
      *utc_year = f.utc_year;
  }
  *fixes = lat.size();
  if (lat.empty()) return false;
  where->latitude_deg = Median(lat);
  where->longitude_deg = std::remainder(Median(lon), 360.0);
  where->height_km = Median(height);
  return true;
}

double LastParameter(
    const std::vector<std::pair<std::string, double>>& parameters,
    const std::string& name) {
  double v = std::numeric_limits<double>::quiet_NaN();
  for (const auto& [key, value] : parameters) {
    if (key == name) v = value;
  }
  return v;
}

std::vector<int> CompassSeries(const FlightLog& log) {
  std::vector<int> compasses;
  for (std::size_t i = 0; i < log.magnetometers.size(); ++i) {
    const std::string& name = log.magnetometers[i].name;
    if (log.format == LogFormat::kULog ? name == "sensor_mag"
                                       : name.rfind("MAG", 0) == 0) {
      compasses.push_back(static_cast<int>(i));
    }
  }
  if (compasses.empty() && !log.magnetometers.empty()) compasses.push_back(0);
  return compasses;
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
