// The DataFlash reader's message loop: each message's header and length
// checked against the file's end and erased flash, the samples of MAG and
// IMU messages (the MAG field's correction undone), the PARM values; and
// ReadDataFlash.
#include "io/dataflash/reader.h"

#include <Eigen/Core>
#include <Eigen/LU>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <string_view>

#include "magcal/firmware_export.h"

namespace magcal {
namespace internal::dataflash {
namespace {

// The number a numeric field holds, scaled back; NaN for text and arrays.
double FieldValue(char c, const unsigned char* p) {
  switch (c) {
    case 'b':
      return static_cast<double>(LoadSigned(p, 1));
    case 'B':
    case 'M':
      return static_cast<double>(LoadUnsigned(p, 1));
    case 'h':
      return static_cast<double>(LoadSigned(p, 2));
    case 'H':
      return static_cast<double>(LoadUnsigned(p, 2));
    case 'i':
      return static_cast<double>(LoadSigned(p, 4));
    case 'I':
      return static_cast<double>(LoadUnsigned(p, 4));
    case 'q':
      return static_cast<double>(LoadSigned(p, 8));
    case 'Q':
      return static_cast<double>(LoadUnsigned(p, 8));
    case 'f':
      return LoadFloat(p);
    case 'd':
      return LoadDouble(p);
    case 'c':
      return static_cast<double>(LoadSigned(p, 2)) / 100.0;
    case 'C':
      return static_cast<double>(LoadUnsigned(p, 2)) / 100.0;
    case 'e':
      return static_cast<double>(LoadSigned(p, 4)) / 100.0;
    case 'E':
      return static_cast<double>(LoadUnsigned(p, 4)) / 100.0;
    case 'L':
      return static_cast<double>(LoadSigned(p, 4)) / 1e7;
    default:
      return std::numeric_limits<double>::quiet_NaN();
  }
}

// Bytes from `pos` to the end are all 0x00 or all 0xFF (erased flash).
bool ErasedTail(const unsigned char* p, std::size_t n) {
  if (n == 0) return false;
  for (std::size_t i = 0; i < n; ++i) {
    if (p[i] != p[0]) return false;
  }
  return p[0] == 0x00 || p[0] == 0xFF;
}

}  // namespace

FlightLog DataFlashReader::Read() {
  const std::size_t n = bytes_.size();
  if (DetectLogFormat(std::string_view(bytes_.data(), n)) !=
      LogFormat::kDataFlash) {
    Fail(0, "expected a DataFlash log: 0xA3 0x95 and the FMT type 128");
  }
  std::size_t pos = 0;
  while (pos < n) {
    if (n - pos < 3 || data_[pos] != kHead1 || data_[pos + 1] != kHead2) {
      if (ErasedTail(data_ + pos, n - pos)) {
        log_.warnings.push_back(
            {WarningCode::kLogTruncated,
             "the last " + std::to_string(n - pos) + " bytes (from byte " +
                 std::to_string(pos) + ") are erased flash; ignored"});
        break;
      }
      if (n - pos < 3 && data_messages_ > 0) {
        log_.warnings.push_back(
            {WarningCode::kLogTruncated,
             "the last " + std::to_string(n - pos) +
                 " bytes are a cut message header; ignored"});
        break;
      }
      Fail(pos, "expected a message header 0xA3 0x95");
    }
    const unsigned type = data_[pos + 2];
    const std::size_t length = Length(pos, type);
    if (length > n - pos) {
      CutShort(pos,
               "message of type " + std::to_string(type) + " (" +
                   std::to_string(length) + " bytes) runs past the end of the file (" +
                   std::to_string(n - pos) + " bytes left)",
               "the last message (type " + std::to_string(type) + " at byte " +
                   std::to_string(pos) + ") is cut short at the end of the file; ignored");
      break;
    }
    if (type == kFmtType) {
      Define(pos, data_ + pos + 3);
    } else {
      Type& t = types_[type];
      ++t.count;
      ++data_messages_;
      Message(t, data_ + pos + 3);
    }
    pos += length;
  }
  WarnCorrections();
  std::map<std::string, std::size_t> counts;
  for (const auto& [id, t] : types_) {
    if (t.count > 0) counts[t.name] += t.count;
  }
  FlightLog log = Finish(counts);
  for (LogSeries& m : log.magnetometers) m.device_id = DeviceIdOf(m.instance);
  return log;
}

std::size_t DataFlashReader::Length(std::size_t at, unsigned type) const {
  if (type == kFmtType) return kFmtLength;
  auto it = types_.find(type);
  if (it == types_.end()) {
    Fail(at, "message of type " + std::to_string(type) +
                 ", which no FMT message defines");
  }
  return it->second.length;
}

void DataFlashReader::WarnCorrections() {
  for (const auto& [instance, count] : undone_) {
    log_.warnings.push_back(
        {WarningCode::kRawReconstructed,
         "MAG instance " + std::to_string(instance) +
             ": ArduPilot logs the corrected field; the " +
             std::to_string(count) +
             " samples were turned back into the raw sensor field (raw = D^-1 "
             "(B - motor offsets) / "
             "COMPASS_SCALE - offsets, the offsets of each message, D from "
             "COMPASS_DIA/ODI as "
             "logged), which the exported COMPASS_* parameters apply to" +
             (motor_.count(instance)
                  ? " (" + std::to_string(motor_.at(instance)) +
                        " samples had motor compensation: undone after the "
                        "matrix, as ArduPilot 4 applies it)"
                  : std::string())});
  }
  for (const auto& [instance, count] : as_logged_) {
    log_.warnings.push_back({WarningCode::kCalibratedInput,
                             "MAG instance " + std::to_string(instance) +
                                 ": the layout has no offset columns "
                                 "(OfsX..): the " +
                                 std::to_string(count) +
                                 " samples are the field as logged, with "
                                 "ArduPilot's calibration in force applied; a "
                                 "calibration of them is relative to those "
                                 "parameters, not one to load as it is"});
  }
}

void DataFlashReader::Message(const Type& t, const unsigned char* p) {
  switch (t.role) {
    case Role::kNone:
      return;
    case Role::kParm: {
      const std::size_t size = CharSize(t.parm_name.format);
      log_.parameters.push_back(
          {FixedString(p + t.parm_name.offset, size),
           FieldValue(t.parm_value.format, p + t.parm_value.offset)});
      params_[log_.parameters.back().first] = log_.parameters.back().second;
      return;
    }
    case Role::kBat: {
      if (t.has_instance &&
          FieldValue(t.instance.format, p + t.instance.offset) != 0.0)
        return;
      BatteryReading b;
      b.t_s = FieldValue(t.time.format, p + t.time.offset) / t.time_divisor;
      b.current_a = FieldValue(t.bat_current.format, p + t.bat_current.offset);
      if (std::isfinite(b.t_s) && std::isfinite(b.current_a))
        log_.battery.push_back(b);
      return;
    }
    case Role::kGps: {
      if (t.has_instance &&
          FieldValue(t.instance.format, p + t.instance.offset) != 0.0)
        return;
      GpsFix fix;
      fix.t_s = FieldValue(t.time.format, p + t.time.offset) / t.time_divisor;
      // A status beyond a byte's is no fix (a field of another layout).
      const double status =
          FieldValue(t.gps_status.format, p + t.gps_status.offset);
      fix.fix_type =
          status >= 0.0 && status <= 255.0 ? static_cast<int>(status) : 0;
      fix.latitude_deg = FieldValue(t.gps_lat.format, p + t.gps_lat.offset);
      fix.longitude_deg = FieldValue(t.gps_lng.format, p + t.gps_lng.offset);
      fix.height_km = FieldValue(t.gps_alt.format, p + t.gps_alt.offset) / 1e3;
      fix.height_above_ellipsoid = false;
      if (t.gps_has_time) {
        const double week =
            FieldValue(t.gps_week.format, p + t.gps_week.offset);
        const double ms = FieldValue(t.gps_ms.format, p + t.gps_ms.offset);
        // GPS time from its epoch, 1980-01-06 (Unix 315964800 s), less the
        // 18 leap seconds UTC has had since (from 2017 on).
        if (week > 0.0 && std::isfinite(week) && std::isfinite(ms) &&
            week < 1e5 && ms >= 0.0 && ms < 1e10) {
          fix.utc_year = DecimalYearOfUnixTime(315964800.0 + week * 604800.0 +
                                               ms / 1e3 - 18.0);
        }
      }
      if (std::isfinite(fix.latitude_deg) && std::isfinite(fix.longitude_deg) &&
          std::isfinite(fix.height_km)) {
        log_.gps.push_back(fix);
      }
      return;
    }
    case Role::kMag:
    case Role::kImu: {
      const int instance = t.has_instance
                               ? static_cast<int>(FieldValue(
                                     t.instance.format, p + t.instance.offset))
                               : t.fixed_instance;
      const bool mag = t.role == Role::kMag;
      SeriesCollector& c = mag ? mags_ : accels_;
      LogSeries* s = c.Get(instance, t.name, instance, mag ? "mG" : "m/s^2");
      Eigen::Vector3d b(FieldValue(t.axis[0].format, p + t.axis[0].offset),
                        FieldValue(t.axis[1].format, p + t.axis[1].offset),
                        FieldValue(t.axis[2].format, p + t.axis[2].offset));
      if (mag && t.has_offsets) {
        bool motor = false;
        b = UndoCorrection(t, p, SlotOf(instance), b, &motor);
        ++undone_[instance];
        if (motor) ++motor_[instance];
      } else if (mag) {
        ++as_logged_[instance];
      }
      c.Add(s, FieldValue(t.time.format, p + t.time.offset) / t.time_divisor, b(0), b(1),
            b(2));
      return;
    }
  }
}

Eigen::Vector3d DataFlashReader::UndoCorrection(const Type& t,
                                                const unsigned char* p,
                                                int slot,
                                                const Eigen::Vector3d& logged,
                                                bool* motor) const {
  // Slots 0, 1, 2: COMPASS_DIA_X, COMPASS_DIA2_X, ...
  const std::string n = slot <= 0 ? "" : std::to_string(slot + 1);
  const char axes[3] = {'X', 'Y', 'Z'};
  Eigen::Vector3d ofs, mot = Eigen::Vector3d::Zero(), dia, odi;
  for (int j = 0; j < 3; ++j) {
    ofs(j) = FieldValue(t.ofs[j].format, p + t.ofs[j].offset);
    if (t.has_motor) mot(j) = FieldValue(t.mot[j].format, p + t.mot[j].offset);
    dia(j) = Param(std::string("COMPASS_DIA") + n + "_" + axes[j], 0.0);
    odi(j) = Param(std::string("COMPASS_ODI") + n + "_" + axes[j], 0.0);
  }
  *motor = mot.squaredNorm() > 0.0;
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  // Zero diagonals: ArduPilot applies no matrix (and sets them to 1).
  if (!(dia.array() == 0.0).all()) {
    d << dia(0), odi(0), odi(1), odi(0), dia(1), odi(2), odi(1), odi(2), dia(2);
  }
  double scale = Param("COMPASS_SCALE" + n, 0.0);
  if (!(scale >= 0.85 && scale <= 1.4)) scale = 1.0;  // have_scale_factor()
  const Eigen::Vector3d unmatrixed = d.fullPivLu().solve(logged - mot);
  return unmatrixed / scale - ofs;
}

std::uint32_t DataFlashReader::DeviceIdOf(int instance) const {
  if (instance < 0 || instance > 2) return 0;
  const auto id = [](double v) {
    return std::isfinite(v) && v > 0.0 && v < 4294967296.0
               ? static_cast<std::uint32_t>(v)
               : 0u;
  };
  const std::uint32_t by_priority =
      id(Param("COMPASS_PRIO" + std::to_string(instance + 1) + "_ID", 0.0));
  if (by_priority != 0) return by_priority;
  return id(Param(instance == 0
                      ? "COMPASS_DEV_ID"
                      : "COMPASS_DEV_ID" + std::to_string(instance + 1),
                  0.0));
}

int DataFlashReader::SlotOf(int instance) {
  auto it = slots_.find(instance);
  if (it != slots_.end()) return it->second;
  const int slot = ArduPilotSlotWhileLogging(log_.parameters,
                                             DeviceIdOf(instance), instance);
  slots_[instance] = slot;
  return slot;
}

}  // namespace internal::dataflash

FlightLog ReadDataFlash(std::istream& in, const std::string& name) {
  return internal::dataflash::DataFlashReader(internal::ReadAllBytes(in, name),
                                              name)
      .Read();
}

}  // namespace magcal
