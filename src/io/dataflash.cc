// ArduPilot DataFlash (.bin) reader, after ArduPilot's self-describing log
// format (AP_Logger/LogStructure.h; the developer page "Adding a new Log
// Message",
// https://ardupilot.org/dev/docs/code-overview-adding-a-new-log-message.html):
// every message is 0xA3 0x95, a type byte and the fields packed end to end,
// little endian. Type 128 is FMT, which defines a type: {uint8_t type;
// uint8_t length (with the 3 header bytes); char name[4]; char format[16];
// char labels[64] (comma separated)}, 89 bytes in all; a log starts with
// the FMT of FMT itself. Format characters and their sizes:
//   b int8  B uint8  h int16  H uint16  i int32  I uint32  f float  d double
//   n char[4]  N char[16]  Z char[64]  a int16[32]
//   c int16 * 100  C uint16 * 100  e int32 * 100  E uint32 * 100
//   L int32 latitude/longitude * 1e7  M uint8 flight mode  q int64  Q uint64
// (the scaled ones are read back divided by their factor). FMTU, UNIT and
// MULT messages give units and multipliers; they are counted, not needed:
// the fields read here have fixed units.
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "io/log_bytes.h"
#include "magcal/flight_log.h"

namespace magcal {
namespace {

using internal::LoadDouble;
using internal::LoadFloat;
using internal::LoadSigned;
using internal::LoadUnsigned;
using internal::ThrowAtByte;

constexpr unsigned char kHead1 = 0xA3;
constexpr unsigned char kHead2 = 0x95;
constexpr unsigned kFmtType = 128;
constexpr std::size_t kFmtLength = 89;

// Bytes of one format character; 0 for an unknown one.
std::size_t CharSize(char c) {
  switch (c) {
    case 'b':
    case 'B':
    case 'M':
      return 1;
    case 'h':
    case 'H':
    case 'c':
    case 'C':
      return 2;
    case 'i':
    case 'I':
    case 'f':
    case 'e':
    case 'E':
    case 'L':
    case 'n':
      return 4;
    case 'd':
    case 'q':
    case 'Q':
      return 8;
    case 'N':
      return 16;
    case 'Z':
    case 'a':
      return 64;
    default:
      return 0;
  }
}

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

struct Column {
  char format = 0;
  std::size_t offset = 0;  // in the payload (after the 3 header bytes)
};

// What a message type feeds.
enum class Role { kNone, kMag, kImu, kParm };

struct Type {
  std::string name;
  std::size_t length = 0;  // with the header
  std::map<std::string, Column> columns;
  Role role = Role::kNone;
  int fixed_instance = 0;   // MAG2 -> 1, ...
  double time_divisor = 0;  // 1e6 for TimeUS, 1e3 for TimeMS
  Column time, instance, axis[3], parm_name, parm_value;
  bool has_instance = false;
  // MAG: the offsets (OfsX..) and motor offsets (MOX.. or MOfsX..) that
  // ArduPilot applied to the logged field, where the layout has them.
  Column ofs[3], mot[3];
  bool has_offsets = false, has_motor = false;
  std::size_t count = 0;
};

class DataFlashReader {
 public:
  DataFlashReader(std::string bytes, std::string name)
      : bytes_(std::move(bytes)), name_(std::move(name)) {
    data_ = reinterpret_cast<const unsigned char*>(bytes_.data());
  }
  FlightLog Read();

 private:
  [[noreturn]] void Fail(std::size_t at, const std::string& what) const {
    ThrowAtByte(name_, at, what);
  }
  void Define(std::size_t at, const unsigned char* p);
  void Message(const Type& t, const unsigned char* p);
  // The raw sensor field of a logged MAG field (mG) of `instance`: ArduPilot
  // logs the corrected field (AP_Compass_Backend::correct_field: mag +=
  // offsets; mag *= COMPASS_SCALE where in 0.85-1.4; mag = D mag, D from
  // COMPASS_DIA/ODI; then the motor offsets added), so raw = D^-1 (B - mot)
  // / scale - offsets, with the offsets of the message and D and the scale
  // from the PARM values logged so far. Sets *motor when a motor offset was
  // not zero.
  Eigen::Vector3d UndoCorrection(const Type& t, const unsigned char* p, int instance,
                                 const Eigen::Vector3d& logged, bool* motor) const;
  double Param(const std::string& name, double fallback) const {
    auto it = params_.find(name);
    return it == params_.end() ? fallback : it->second;
  }

  std::string bytes_;
  const unsigned char* data_ = nullptr;
  std::string name_;
  std::map<unsigned, Type> types_;
  std::map<std::string, double> params_;  // the PARM values so far
  std::map<int, std::size_t> undone_, as_logged_, motor_;  // MAG samples by instance
  internal::SeriesCollector mags_, accels_;
  FlightLog log_;
  std::size_t data_messages_ = 0;
};

// Bytes from `pos` to the end are all 0x00 or all 0xFF (erased flash).
bool ErasedTail(const unsigned char* p, std::size_t n) {
  if (n == 0) return false;
  for (std::size_t i = 0; i < n; ++i) {
    if (p[i] != p[0]) return false;
  }
  return p[0] == 0x00 || p[0] == 0xFF;
}

FlightLog DataFlashReader::Read() {
  log_.format = LogFormat::kDataFlash;
  log_.source = name_;
  const std::size_t n = bytes_.size();
  if (DetectLogFormat(std::string_view(bytes_.data(), n)) !=
      LogFormat::kDataFlash) {
    Fail(0, "expected a DataFlash log: 0xA3 0x95 and the FMT type 128");
  }
  std::size_t pos = 0;
  while (pos < n) {
    if (n - pos < 3 || data_[pos] != kHead1 || data_[pos + 1] != kHead2) {
      if (ErasedTail(data_ + pos, n - pos)) {
        log_.warnings.push_back("the last " + std::to_string(n - pos) +
                                " bytes (from byte " + std::to_string(pos) +
                                ") are erased flash; ignored");
        break;
      }
      if (n - pos < 3 && data_messages_ > 0) {
        log_.warnings.push_back("the last " + std::to_string(n - pos) +
                                " bytes are a cut message header; ignored");
        break;
      }
      Fail(pos, "expected a message header 0xA3 0x95");
    }
    const unsigned type = data_[pos + 2];
    std::size_t length = 0;
    if (type == kFmtType) {
      length = kFmtLength;
    } else {
      auto it = types_.find(type);
      if (it == types_.end()) {
        Fail(pos, "message of type " + std::to_string(type) +
                      ", which no FMT message defines");
      }
      length = it->second.length;
    }
    if (length > n - pos) {
      if (data_messages_ == 0) {
        Fail(pos, "message of type " + std::to_string(type) + " (" +
                      std::to_string(length) +
                      " bytes) runs past the end of "
                      "the file (" +
                      std::to_string(n - pos) + " bytes left)");
      }
      log_.warnings.push_back("the last message (type " + std::to_string(type) +
                              " at byte " + std::to_string(pos) +
                              ") is cut short at the end of the file; ignored");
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
  for (const auto& [instance, count] : undone_) {
    log_.warnings.push_back(
        "MAG instance " + std::to_string(instance) + ": ArduPilot logs the corrected field; the " +
        std::to_string(count) +
        " samples were turned back into the raw sensor field (raw = D^-1 (B - motor offsets) / "
        "COMPASS_SCALE - offsets, the offsets of each message, D from COMPASS_DIA/ODI as "
        "logged), which the exported COMPASS_* parameters apply to" +
        (motor_.count(instance) ? " (" + std::to_string(motor_.at(instance)) +
                                      " samples had motor compensation: undone after the "
                                      "matrix, as ArduPilot 4 applies it)"
                                : std::string()));
  }
  for (const auto& [instance, count] : as_logged_) {
    log_.warnings.push_back(
        "MAG instance " + std::to_string(instance) + ": the layout has no offset columns "
        "(OfsX..): the " + std::to_string(count) +
        " samples are the field as logged, with ArduPilot's calibration in force applied; a "
        "calibration of them is relative to those parameters, not one to load as it is");
  }
  log_.magnetometers = mags_.Take(&log_.warnings);
  log_.accelerometers = accels_.Take(&log_.warnings);
  std::map<std::string, std::size_t> counts;
  for (const auto& [id, t] : types_) {
    if (t.count > 0) counts[t.name] += t.count;
  }
  for (const auto& [name, count] : counts)
    log_.messages.push_back({name, count});
  return std::move(log_);
}

void DataFlashReader::Define(std::size_t at, const unsigned char* p) {
  Type t;
  const unsigned id = p[0];
  t.length = p[1];
  t.name = internal::FixedString(p + 2, 4);
  const std::string format = internal::FixedString(p + 6, 16);
  const std::string labels = internal::FixedString(p + 22, 64);
  if (id == kFmtType) {
    if (t.length != kFmtLength) {
      Fail(at, "FMT defines itself with length " + std::to_string(t.length) +
                   ", expected 89");
    }
    return;  // known
  }
  if (t.name.empty())
    Fail(at, "FMT for type " + std::to_string(id) + " has no name");
  // Columns: one label per format character, sizes adding up to the length.
  std::vector<std::string> names;
  std::size_t start = 0;
  while (start <= labels.size() && !labels.empty()) {
    std::size_t stop = labels.find(',', start);
    if (stop == std::string::npos) stop = labels.size();
    names.push_back(labels.substr(start, stop - start));
    start = stop + 1;
  }
  if (names.size() != format.size()) {
    Fail(at, "FMT for " + t.name + ": " + std::to_string(format.size()) +
                 " format characters \"" + format + "\" but " +
                 std::to_string(names.size()) + " labels");
  }
  std::size_t offset = 0;
  for (std::size_t i = 0; i < format.size(); ++i) {
    const std::size_t size = CharSize(format[i]);
    if (size == 0) {
      Fail(at, "FMT for " + t.name + ": unknown format character '" +
                   std::string(1, format[i]) + "'");
    }
    t.columns[names[i]] = {format[i], offset};
    offset += size;
  }
  if (offset + 3 != t.length) {
    Fail(at, "FMT for " + t.name + ": the fields \"" + format + "\" take " +
                 std::to_string(offset) +
                 " bytes + 3 of header, but the "
                 "length is " +
                 std::to_string(t.length));
  }
  // What the type feeds: MAG/MAG2/MAG3 (MagX..), IMU/IMU2/IMU3 (AccX..),
  // PARM (Name, Value).
  const auto col = [&t](const char* label, Column* c) {
    auto it = t.columns.find(label);
    if (it == t.columns.end()) return false;
    *c = it->second;
    return true;
  };
  const auto numeric = [](const Column& c) {
    return CharSize(c.format) <= 8 && c.format != 'n';
  };
  const bool mag = t.name == "MAG" || t.name == "MAG2" || t.name == "MAG3";
  const bool imu = t.name == "IMU" || t.name == "IMU2" || t.name == "IMU3";
  if (mag || imu) {
    const char* ax[3] = {"MagX", "MagY", "MagZ"};
    const char* ac[3] = {"AccX", "AccY", "AccZ"};
    bool ok = true;
    for (int j = 0; j < 3; ++j)
      ok = ok && col(mag ? ax[j] : ac[j], &t.axis[j]) && numeric(t.axis[j]);
    if (col("TimeUS", &t.time) && numeric(t.time)) {
      t.time_divisor = 1e6;
    } else if (col("TimeMS", &t.time) && numeric(t.time)) {
      t.time_divisor = 1e3;
    } else {
      ok = false;
    }
    if (mag) {
      const char* o[3] = {"OfsX", "OfsY", "OfsZ"};
      const char* m_new[3] = {"MOX", "MOY", "MOZ"};
      const char* m_old[3] = {"MOfsX", "MOfsY", "MOfsZ"};
      t.has_offsets = true;
      t.has_motor = true;
      for (int j = 0; j < 3; ++j) {
        t.has_offsets = t.has_offsets && col(o[j], &t.ofs[j]) && numeric(t.ofs[j]);
        t.has_motor = t.has_motor &&
                      ((col(m_new[j], &t.mot[j]) || col(m_old[j], &t.mot[j])) &&
                       numeric(t.mot[j]));
      }
    }
    // An instance is a small integer (B in ArduPilot's MAG and IMU).
    t.has_instance =
        col("I", &t.instance) &&
        std::string("bBhHM").find(t.instance.format) != std::string::npos;
    const char last = t.name.back();
    t.fixed_instance = (last == '2') ? 1 : (last == '3') ? 2 : 0;
    if (ok) {
      t.role = mag ? Role::kMag : Role::kImu;
    } else {
      log_.warnings.push_back(t.name +
                              " lacks the time or field columns; not read");
    }
  } else if (t.name == "PARM") {
    if (col("Name", &t.parm_name) && col("Value", &t.parm_value) &&
        numeric(t.parm_value) && t.parm_name.format != 'a') {
      t.role = Role::kParm;
    }
  }
  t.count = types_.count(id) ? types_[id].count : 0;
  types_[id] = std::move(t);
}

void DataFlashReader::Message(const Type& t, const unsigned char* p) {
  switch (t.role) {
    case Role::kNone:
      return;
    case Role::kParm: {
      const std::size_t size = CharSize(t.parm_name.format);
      log_.parameters.push_back(
          {internal::FixedString(p + t.parm_name.offset, size),
           FieldValue(t.parm_value.format, p + t.parm_value.offset)});
      params_[log_.parameters.back().first] = log_.parameters.back().second;
      return;
    }
    case Role::kMag:
    case Role::kImu: {
      const int instance = t.has_instance
                               ? static_cast<int>(FieldValue(
                                     t.instance.format, p + t.instance.offset))
                               : t.fixed_instance;
      const bool mag = t.role == Role::kMag;
      internal::SeriesCollector& c = mag ? mags_ : accels_;
      LogSeries* s = c.Get(instance, t.name, instance, mag ? "mG" : "m/s^2");
      Eigen::Vector3d b(FieldValue(t.axis[0].format, p + t.axis[0].offset),
                        FieldValue(t.axis[1].format, p + t.axis[1].offset),
                        FieldValue(t.axis[2].format, p + t.axis[2].offset));
      if (mag && t.has_offsets) {
        bool motor = false;
        b = UndoCorrection(t, p, instance, b, &motor);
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

Eigen::Vector3d DataFlashReader::UndoCorrection(const Type& t, const unsigned char* p,
                                                int instance, const Eigen::Vector3d& logged,
                                                bool* motor) const {
  // Compass 1, 2, 3 (MAG instance 0, 1, 2): COMPASS_DIA_X, COMPASS_DIA2_X, ...
  const std::string n = instance <= 0 ? "" : std::to_string(instance + 1);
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

}  // namespace

FlightLog ReadDataFlash(std::istream& in, const std::string& name) {
  return DataFlashReader(internal::ReadAllBytes(in, name), name).Read();
}

}  // namespace magcal
