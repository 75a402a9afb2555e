// The DataFlash reader's class and what its parts share: the message
// types that FMT messages define (formats.cc) and the message loop and
// the samples (reader.cc).
//
// After ArduPilot's self-describing log format (AP_Logger/LogStructure.h;
// the developer page "Adding a new Log Message",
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
#ifndef MAGCAL_IO_DATAFLASH_READER_H_
#define MAGCAL_IO_DATAFLASH_READER_H_

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <utility>

#include "io/log_bytes.h"
#include "magcal/flight_log.h"

namespace magcal::internal::dataflash {

inline constexpr unsigned char kHead1 = 0xA3;
inline constexpr unsigned char kHead2 = 0x95;
inline constexpr unsigned kFmtType = 128;
inline constexpr std::size_t kFmtLength = 89;

// Bytes of one format character; 0 for an unknown one.
std::size_t CharSize(char c);

struct Column {
  char format = 0;
  std::size_t offset = 0;  // in the payload (after the 3 header bytes)
};

// What a message type feeds.
enum class Role { kNone, kMag, kImu, kParm, kGps, kBat };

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
  // GPS: Status (the fix type), Lat, Lng (deg), Alt (m above mean sea
  // level), the GPS week (GWk) and its milliseconds (GMS).
  Column gps_status, gps_lat, gps_lng, gps_alt, gps_week, gps_ms;
  bool gps_has_time = false;
  // BAT: the current (Curr, A).
  Column bat_current;
  std::size_t count = 0;
};

class DataFlashReader : LogBytes {
 public:
  DataFlashReader(std::string bytes, std::string name)
      : LogBytes(std::move(bytes), std::move(name), LogFormat::kDataFlash) {}
  FlightLog Read();

 private:
  // The length of a message of type `type` at byte `at` (with its header):
  // FMT's, or that its FMT message gave. Throws for a type no FMT defines.
  std::size_t Length(std::size_t at, unsigned type) const;
  // The FMT message at byte `at`, its payload at p.
  void Define(std::size_t at, const unsigned char* p);
  // The columns of `t`: one label per format character, sizes adding up to
  // the length.
  void Columns(std::size_t at, const std::string& format,
               const std::string& labels, Type* t) const;
  // What `t` feeds, and the columns it reads.
  void AssignRole(Type* type);
  // The warnings on the MAG samples: turned back into the raw field, or
  // read as logged.
  void WarnCorrections();
  void Message(const Type& t, const unsigned char* p);
  // The raw sensor field of a logged MAG field (mG) of `instance`: ArduPilot
  // logs the corrected field (AP_Compass_Backend::correct_field: mag +=
  // offsets; mag *= COMPASS_SCALE where in 0.85-1.4; mag = D mag, D from
  // COMPASS_DIA/ODI; then the motor offsets added), so raw = D^-1 (B - mot)
  // / scale - offsets, with the offsets of the message and D and the scale
  // from the PARM values logged so far. Sets *motor when a motor offset was
  // not zero.
  // `slot`: the compass's calibration slot (SlotOf), whose COMPASS_DIA,
  // _ODI and _SCALE parameters apply.
  Eigen::Vector3d UndoCorrection(const Type& t, const unsigned char* p,
                                 int slot, const Eigen::Vector3d& logged,
                                 bool* motor) const;
  // The device ID of MAG instance `instance`: COMPASS_PRIO<instance+1>_ID
  // (ArduPilot 4.1 on: the MAG instance is the compass of that priority),
  // else COMPASS_DEV_ID of the slot of that number; 0 where neither is
  // logged.
  std::uint32_t DeviceIdOf(int instance) const;
  // The calibration slot of MAG instance `instance` while the log ran: the
  // one whose COMPASS_DEV_ID* holds its device ID (the instance itself
  // where none does), from the parameters logged before its first sample.
  int SlotOf(int instance);
  std::map<int, int> slots_;
  double Param(const std::string& name, double fallback) const {
    auto it = params_.find(name);
    return it == params_.end() ? fallback : it->second;
  }

  std::map<unsigned, Type> types_;
  std::map<std::string, double> params_;  // the PARM values so far
  std::map<int, std::size_t> undone_, as_logged_, motor_;  // MAG samples by instance
};

}  // namespace magcal::internal::dataflash

#endif  // MAGCAL_IO_DATAFLASH_READER_H_
