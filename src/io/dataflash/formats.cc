// The DataFlash reader's message types: an FMT message parsed into the
// columns of its type, and what the type feeds (MAG, IMU, PARM) with the
// columns it reads.
#include <string>
#include <vector>

#include "io/dataflash/reader.h"

namespace magcal::internal::dataflash {
namespace {

// Column `label` of `t` into *c; false where `t` has none.
bool FindColumn(const Type& t, const char* label, Column* c) {
  auto it = t.columns.find(label);
  if (it == t.columns.end()) return false;
  *c = it->second;
  return true;
}

// A column holding one number (not text, not an array).
bool Numeric(const Column& c) { return CharSize(c.format) <= 8 && c.format != 'n'; }

// MAG: the offsets (OfsX..) and motor offsets (MOX.. or MOfsX..) where the
// layout has them.
void FindOffsets(Type* t) {
  const char* o[3] = {"OfsX", "OfsY", "OfsZ"};
  const char* m_new[3] = {"MOX", "MOY", "MOZ"};
  const char* m_old[3] = {"MOfsX", "MOfsY", "MOfsZ"};
  t->has_offsets = true;
  t->has_motor = true;
  for (int j = 0; j < 3; ++j) {
    t->has_offsets =
        t->has_offsets && FindColumn(*t, o[j], &t->ofs[j]) && Numeric(t->ofs[j]);
    t->has_motor = t->has_motor && ((FindColumn(*t, m_new[j], &t->mot[j]) ||
                                     FindColumn(*t, m_old[j], &t->mot[j])) &&
                                    Numeric(t->mot[j]));
  }
}

}  // namespace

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

void DataFlashReader::Define(std::size_t at, const unsigned char* p) {
  Type t;
  const unsigned id = p[0];
  t.length = p[1];
  t.name = FixedString(p + 2, 4);
  const std::string format = FixedString(p + 6, 16);
  const std::string labels = FixedString(p + 22, 64);
  if (id == kFmtType) {
    if (t.length != kFmtLength) {
      Fail(at, "FMT defines itself with length " + std::to_string(t.length) +
                   ", expected 89");
    }
    return;  // known
  }
  if (t.name.empty())
    Fail(at, "FMT for type " + std::to_string(id) + " has no name");
  Columns(at, format, labels, &t);
  AssignRole(&t);
  t.count = types_.count(id) ? types_[id].count : 0;
  types_[id] = std::move(t);
}

void DataFlashReader::Columns(std::size_t at, const std::string& format,
                              const std::string& labels, Type* t) const {
  std::vector<std::string> names;
  std::size_t start = 0;
  while (start <= labels.size() && !labels.empty()) {
    std::size_t stop = labels.find(',', start);
    if (stop == std::string::npos) stop = labels.size();
    names.push_back(labels.substr(start, stop - start));
    start = stop + 1;
  }
  if (names.size() != format.size()) {
    Fail(at, "FMT for " + t->name + ": " + std::to_string(format.size()) +
                 " format characters \"" + format + "\" but " +
                 std::to_string(names.size()) + " labels");
  }
  std::size_t offset = 0;
  for (std::size_t i = 0; i < format.size(); ++i) {
    const std::size_t size = CharSize(format[i]);
    if (size == 0) {
      Fail(at, "FMT for " + t->name + ": unknown format character '" +
                   std::string(1, format[i]) + "'");
    }
    t->columns[names[i]] = {format[i], offset};
    offset += size;
  }
  if (offset + 3 != t->length) {
    Fail(at, "FMT for " + t->name + ": the fields \"" + format + "\" take " +
                 std::to_string(offset) +
                 " bytes + 3 of header, but the "
                 "length is " +
                 std::to_string(t->length));
  }
}

void DataFlashReader::AssignRole(Type* type) {
  Type& t = *type;
  // What the type feeds: MAG/MAG2/MAG3 (MagX..), IMU/IMU2/IMU3 (AccX..),
  // PARM (Name, Value).
  const bool mag = t.name == "MAG" || t.name == "MAG2" || t.name == "MAG3";
  const bool imu = t.name == "IMU" || t.name == "IMU2" || t.name == "IMU3";
  if (mag || imu) {
    const char* ax[3] = {"MagX", "MagY", "MagZ"};
    const char* ac[3] = {"AccX", "AccY", "AccZ"};
    bool ok = true;
    for (int j = 0; j < 3; ++j)
      ok = ok && FindColumn(t, mag ? ax[j] : ac[j], &t.axis[j]) && Numeric(t.axis[j]);
    if (FindColumn(t, "TimeUS", &t.time) && Numeric(t.time)) {
      t.time_divisor = 1e6;
    } else if (FindColumn(t, "TimeMS", &t.time) && Numeric(t.time)) {
      t.time_divisor = 1e3;
    } else {
      ok = false;
    }
    if (mag) FindOffsets(&t);
    // An instance is a small integer (B in ArduPilot's MAG and IMU).
    t.has_instance =
        FindColumn(t, "I", &t.instance) &&
        std::string("bBhHM").find(t.instance.format) != std::string::npos;
    const char last = t.name.back();
    t.fixed_instance = (last == '2') ? 1 : (last == '3') ? 2 : 0;
    if (ok) {
      t.role = mag ? Role::kMag : Role::kImu;
    } else {
      log_.warnings.push_back(
          {WarningCode::kSeriesNotRead,
           t.name + " lacks the time or field columns; not read"});
    }
  } else if (t.name == "GPS") {
    // The first receiver: ArduPilot's GPS (its instance column I, where the
    // layout has one, 0); GPS2 is another type.
    if (FindColumn(t, "TimeUS", &t.time) && Numeric(t.time) &&
        FindColumn(t, "Status", &t.gps_status) && Numeric(t.gps_status) &&
        FindColumn(t, "Lat", &t.gps_lat) && Numeric(t.gps_lat) &&
        FindColumn(t, "Lng", &t.gps_lng) && Numeric(t.gps_lng) &&
        FindColumn(t, "Alt", &t.gps_alt) && Numeric(t.gps_alt)) {
      t.time_divisor = 1e6;
      t.gps_has_time = FindColumn(t, "GWk", &t.gps_week) &&
                       Numeric(t.gps_week) && FindColumn(t, "GMS", &t.gps_ms) &&
                       Numeric(t.gps_ms);
      t.has_instance =
          FindColumn(t, "I", &t.instance) &&
          std::string("bBhHM").find(t.instance.format) != std::string::npos;
      t.role = Role::kGps;
    }
  } else if (t.name == "BAT") {
    // The first battery: BAT with its instance column (Inst from 4.1, I
    // Instance or I in others) 0, or without one (BAT2 is another type).
    if (FindColumn(t, "TimeUS", &t.time) && Numeric(t.time) &&
        FindColumn(t, "Curr", &t.bat_current) && Numeric(t.bat_current)) {
      t.time_divisor = 1e6;
      t.has_instance =
          (FindColumn(t, "Inst", &t.instance) ||
           FindColumn(t, "Instance", &t.instance) ||
           FindColumn(t, "I", &t.instance)) &&
          std::string("bBhHM").find(t.instance.format) != std::string::npos;
      t.role = Role::kBat;
    }
  } else if (t.name == "PARM") {
    if (FindColumn(t, "Name", &t.parm_name) &&
        FindColumn(t, "Value", &t.parm_value) && Numeric(t.parm_value) &&
        t.parm_name.format != 'a') {
      t.role = Role::kParm;
    }
  }
}

}  // namespace magcal::internal::dataflash
