// The ULog reader's class and the format's pieces its parts share: the
// message layout below, the formats ('F', formats.cc), and the
// subscriptions, data ('A', 'D') and message loop (reader.cc).
// After PX4's "ULog File Format" specification
// (https://docs.px4.io/main/en/dev_log/ulog_file_format.html):
//   header   16 bytes: "ULog" 0x01 0x12 0x35, version (1 byte), start time
//            (uint64_t, us);
//   messages each a header {uint16_t msg_size; uint8_t msg_type} and
//            msg_size bytes, all little endian:
//     'B' flag bits (first message): compat_flags[8], incompat_flags[8],
//         appended_offsets[3] (uint64_t; incompat_flags[0] bit 0 says data
//         was appended at those file offsets; any other incompatible bit
//         means the file cannot be read);
//     'F' format "name:type field;type[n] field;..." (type a C type or the
//         name of another format, nested inline; fields named _padding*
//         hold padding, and trailing padding may be left out of data);
//     'I' info, 'M' multi info: (is_continued,) key_len, key "type name",
//         value;
//     'P' parameter: key_len, key "int32_t NAME" or "float NAME", value;
//     'Q' default parameter: default_types, key_len, key, value;
//     'A' subscription: multi_id (uint8_t), msg_id (uint16_t), format name;
//     'R' unsubscription: msg_id;
//     'D' data: msg_id (uint16_t), the fields packed as the format says;
//     'L' logging, 'C' tagged logging, 'S' sync, 'O' dropout.
#ifndef MAGCAL_IO_ULOG_READER_H_
#define MAGCAL_IO_ULOG_READER_H_

#include <cstddef>
#include <cstdint>
#include <map>
#include <utility>
#include <string>
#include <unordered_map>
#include <vector>

#include "io/log_bytes.h"
#include "magcal/flight_log.h"

namespace magcal::internal::ulog {

inline constexpr std::size_t kHeaderBytes = 16;
inline constexpr std::size_t kMessageHeaderBytes = 3;
// Nested formats deeper than this are refused (a real topic nests one or two
// levels); it also stops a cycle of formats that name each other.
inline constexpr int kMaxNesting = 16;

// The size of a C type of the specification, 0 for any other name.
std::size_t BaseTypeSize(const std::string& t);

struct Field {
  std::string type;  // without the array suffix
  std::string name;
  std::size_t count = 1;   // array length
  std::size_t offset = 0;  // in the message, once resolved
};

struct Format {
  std::vector<Field> fields;
  std::size_t defined_at = 0;  // byte offset of its 'F' message
  // Resolved: the packed size and the size without trailing padding fields.
  bool resolved = false;
  bool resolving = false;
  std::size_t size = 0;
  std::size_t min_size = 0;
};

// A field to read: its offset and its C type, decoded once (the data
// messages are many: no string compares per message).
struct Slot {
  std::size_t offset = 0;
  enum class Kind { kFloat, kDouble, kSigned, kUnsigned } kind = Kind::kFloat;
  int size = 4;  // bytes
};

// What one subscription ('A') feeds: series of (time, x, y, z).
struct Feed {
  SeriesCollector* collector = nullptr;
  LogSeries* series = nullptr;
  Slot time;
  Slot axis[3];
  // sensor_mag's device_id and is_external, where its format has them.
  bool has_device_id = false, has_external = false;
  Slot device_id, external;
};

// What a GNSS topic (vehicle_gps_position, sensor_gps) feeds: the fields of
// a fix, in either of PX4's layouts (lat, lon in int32 1e-7 deg and alt,
// alt_ellipsoid in int32 mm; or latitude_deg, longitude_deg,
// altitude_msl_m, altitude_ellipsoid_m in double), each with the factor to
// deg or km.
struct GpsFeed {
  bool active = false;
  Slot time, utc, lat, lon, height, fix;
  double angle_scale = 1.0, height_scale = 1.0;
  bool has_utc = false, has_fix = false, height_above_ellipsoid = false;
};

// What battery_status (multi_id 0) feeds: its current_a.
struct BatteryFeed {
  bool active = false;
  Slot time, current;
};

struct Subscription {
  std::string topic;
  int multi_id = 0;
  std::size_t size = 0;
  std::size_t min_size = 0;
  std::vector<Feed> feeds;
  GpsFeed gps;
  BatteryFeed battery;
  std::size_t* count = nullptr;
};

class ULogReader : LogBytes {
 public:
  ULogReader(std::string bytes, std::string name)
      : LogBytes(std::move(bytes), std::move(name), LogFormat::kULog) {}

  FlightLog Read();

 private:
  // Throws unless the file opens with the 16-byte header and its magic.
  void CheckHeader() const;
  // The message of type `type` at byte `at`, its `size` bytes at `body`;
  // `first`: the file's first message.
  void Dispatch(char type, std::size_t at, std::size_t body, std::size_t size,
                bool first);
  void Flags(std::size_t at, std::size_t body, std::size_t size);
  void Definition(std::size_t at, std::size_t body, std::size_t size);
  void Parameter(std::size_t at, std::size_t body, std::size_t size);
  void Subscribe(std::size_t at, std::size_t body, std::size_t size);
  void Data(std::size_t at, std::size_t body, std::size_t size);
  // Sizes and field offsets of a format and those it nests.
  void Resolve(Format* f, const std::string& name, std::size_t at, int depth);
  // A top-level field of `f` of C type `type` and at least `count`
  // elements; false if there is none.
  static bool Find(const Format& f, const std::string& field,
                   const std::string& type, std::size_t count, Slot* slot);
  void AddFeeds(Subscription* sub, const Format& f);
  // A top-level scalar field of `f` of any numeric C type; false if none.
  static bool FindNumber(const Format& f, const std::string& field, Slot* slot);
  // The GNSS feed of `f` where it has the fields of a fix.
  static GpsFeed GpsFeedOf(const Format& f);

  std::map<std::string, Format> formats_;
  std::unordered_map<std::uint16_t, Subscription> subscriptions_;
  std::map<std::string, std::size_t> counts_;
  std::vector<std::size_t> appended_;  // file offsets of appended data
  std::size_t unknown_messages_ = 0;
  // Data messages per msg_id, counted ahead of the parse (CountData), so
  // that each series is allocated once.
  std::unordered_map<std::uint16_t, std::size_t> data_counts_;
  void CountData();
};

}  // namespace magcal::internal::ulog

#endif  // MAGCAL_IO_ULOG_READER_H_
