// PX4 ULog reader, after PX4's "ULog File Format" specification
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
#include <algorithm>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "io/log_bytes.h"
#include "magcal/flight_log.h"

namespace magcal {
namespace {

using internal::LoadDouble;
using internal::LoadFloat;
using internal::LoadSigned;
using internal::LoadUnsigned;
using internal::ThrowAtByte;

constexpr std::size_t kHeaderBytes = 16;
constexpr std::size_t kMessageHeaderBytes = 3;
// Nested formats deeper than this are refused (a real topic nests one or two
// levels); it also stops a cycle of formats that name each other.
constexpr int kMaxNesting = 16;

// The size of a C type of the specification, 0 for any other name.
std::size_t BaseTypeSize(const std::string& t) {
  if (t == "int8_t" || t == "uint8_t" || t == "bool" || t == "char") return 1;
  if (t == "int16_t" || t == "uint16_t") return 2;
  if (t == "int32_t" || t == "uint32_t" || t == "float") return 4;
  if (t == "int64_t" || t == "uint64_t" || t == "double") return 8;
  return 0;
}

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
  internal::SeriesCollector* collector = nullptr;
  LogSeries* series = nullptr;
  Slot time;
  Slot axis[3];
};

struct Subscription {
  std::string topic;
  int multi_id = 0;
  std::size_t size = 0;
  std::size_t min_size = 0;
  std::vector<Feed> feeds;
  std::size_t* count = nullptr;
};

// The C type `type` decoded into the slot's kind and size.
void DecodeType(const std::string& type, Slot* slot) {
  slot->size = static_cast<int>(BaseTypeSize(type));
  if (type == "float") {
    slot->kind = Slot::Kind::kFloat;
  } else if (type == "double") {
    slot->kind = Slot::Kind::kDouble;
  } else if (type[0] == 'i' || type == "char") {
    slot->kind = Slot::Kind::kSigned;
  } else {
    slot->kind = Slot::Kind::kUnsigned;
  }
}

double LoadSlot(const unsigned char* p, const Slot& slot) {
  switch (slot.kind) {
    case Slot::Kind::kFloat: return LoadFloat(p);
    case Slot::Kind::kDouble: return LoadDouble(p);
    case Slot::Kind::kSigned: return static_cast<double>(LoadSigned(p, slot.size));
    case Slot::Kind::kUnsigned: break;
  }
  return static_cast<double>(LoadUnsigned(p, slot.size));
}

class ULogReader {
 public:
  ULogReader(std::string bytes, std::string name)
      : bytes_(std::move(bytes)), name_(std::move(name)) {
    data_ = reinterpret_cast<const unsigned char*>(bytes_.data());
  }

  FlightLog Read();

 private:
  [[noreturn]] void Fail(std::size_t at, const std::string& what) const {
    ThrowAtByte(name_, at, what);
  }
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

  std::string bytes_;
  const unsigned char* data_ = nullptr;
  std::string name_;
  std::map<std::string, Format> formats_;
  std::unordered_map<std::uint16_t, Subscription> subscriptions_;
  std::map<std::string, std::size_t> counts_;
  std::vector<std::size_t> appended_;  // file offsets of appended data
  internal::SeriesCollector mags_, accels_;
  FlightLog log_;
  std::size_t data_messages_ = 0;
  std::size_t unknown_messages_ = 0;
  // Data messages per msg_id, counted ahead of the parse (CountData), so
  // that each series is allocated once.
  std::unordered_map<std::uint16_t, std::size_t> data_counts_;
  void CountData();
};

void ULogReader::CountData() {
  // Message headers only; a count that a damaged file makes wrong costs
  // memory or a reallocation, never a sample (the parse checks each one).
  const std::size_t n = bytes_.size();
  std::size_t pos = kHeaderBytes;
  while (n - pos >= kMessageHeaderBytes + 2) {
    const std::size_t size = LoadUnsigned(data_ + pos, 2);
    if (data_[pos + 2] == 'D' && size >= 2) {
      ++data_counts_[static_cast<std::uint16_t>(
          LoadUnsigned(data_ + pos + kMessageHeaderBytes, 2))];
    }
    pos += kMessageHeaderBytes + size;
    if (pos > n) break;
  }
}

FlightLog ULogReader::Read() {
  log_.format = LogFormat::kULog;
  log_.source = name_;
  const std::size_t n = bytes_.size();
  if (n < kHeaderBytes ||
      DetectLogFormat(std::string_view(bytes_.data(), n)) != LogFormat::kULog) {
    Fail(0, n < kHeaderBytes
                ? "expected the 16-byte ULog header, the file has " +
                      std::to_string(n) + " bytes"
                : "expected the ULog magic \"ULog\" 0x01 0x12 0x35");
  }
  CountData();
  std::size_t pos = kHeaderBytes;
  std::size_t next_appended = 0;  // index into appended_
  bool first = true;
  while (pos < n) {
    // Data appended at a recorded offset: a message of the main part that
    // would run into it was cut short there (the writer stopped mid-message).
    if (next_appended < appended_.size() && pos >= appended_[next_appended]) {
      ++next_appended;
    }
    if (n - pos < kMessageHeaderBytes) {
      if (data_messages_ == 0) {
        Fail(pos, "expected a 3-byte message header, " +
                      std::to_string(n - pos) + " bytes left");
      }
      log_.warnings.push_back("the last " + std::to_string(n - pos) +
                              " bytes (from byte " + std::to_string(pos) +
                              ") are a cut message header; ignored");
      break;
    }
    const std::size_t size = LoadUnsigned(data_ + pos, 2);
    const char type = static_cast<char>(data_[pos + 2]);
    const std::size_t body = pos + kMessageHeaderBytes;
    const std::size_t end = body + size;
    if (next_appended < appended_.size() && end > appended_[next_appended]) {
      log_.warnings.push_back("message at byte " + std::to_string(pos) +
                              " runs into the appended data at byte " +
                              std::to_string(appended_[next_appended]) +
                              "; skipped");
      pos = appended_[next_appended];
      continue;
    }
    if (end > n) {
      if (data_messages_ == 0) {
        Fail(pos, std::string("message '") + type + "' of " +
                      std::to_string(size) +
                      " bytes runs past the end of the "
                      "file (" +
                      std::to_string(n - body) + " bytes left)");
      }
      log_.warnings.push_back(
          std::string("the last message ('") + type + "' at byte " +
          std::to_string(pos) + ", " + std::to_string(size) +
          " bytes) is cut short at the end of the file; ignored");
      break;
    }
    switch (type) {
      case 'B':
        if (!first) Fail(pos, "flag bits message 'B' after the first message");
        Flags(pos, body, size);
        break;
      case 'F':
        Definition(pos, body, size);
        break;
      case 'P':
        Parameter(pos, body, size);
        break;
      case 'A':
        Subscribe(pos, body, size);
        break;
      case 'R':
        if (size < 2) Fail(pos, "expected a msg_id in message 'R'");
        subscriptions_.erase(
            static_cast<std::uint16_t>(LoadUnsigned(data_ + body, 2)));
        break;
      case 'D':
        Data(pos, body, size);
        break;
      case 'I':
      case 'M':
      case 'Q': {
        // Checked for a key that fits; the values are not needed.
        const std::size_t lead = type == 'I' ? 0 : 1;
        if (size < lead + 1 || data_[body + lead] > size - lead - 1) {
          Fail(pos, std::string("expected a key length within message '") +
                        type + "' of " + std::to_string(size) + " bytes");
        }
        break;
      }
      case 'L':
      case 'C':
      case 'S':
      case 'O':
        break;
      default:
        ++unknown_messages_;  // skipped, as the specification allows
        break;
    }
    first = false;
    pos = end;
  }
  if (unknown_messages_ > 0) {
    log_.warnings.push_back(std::to_string(unknown_messages_) +
                            " messages of unknown type skipped");
  }
  log_.magnetometers = mags_.Take(&log_.warnings);
  log_.accelerometers = accels_.Take(&log_.warnings);
  for (const auto& [topic, count] : counts_)
    log_.messages.push_back({topic, count});
  return std::move(log_);
}

void ULogReader::Flags(std::size_t at, std::size_t body, std::size_t size) {
  if (size < 40) {
    Fail(at, "expected 40 bytes in the flag bits message 'B', found " +
                 std::to_string(size));
  }
  const unsigned char* incompat = data_ + body + 8;
  for (int i = 0; i < 8; ++i) {
    const unsigned known = i == 0 ? 1u : 0u;  // DATA_APPENDED
    if ((incompat[i] & ~known) != 0) {
      Fail(at,
           "incompatible flag bits set that this reader does not know "
           "(incompat_flags[" +
               std::to_string(i) + "] = " + std::to_string(incompat[i]) + ")");
    }
  }
  if ((incompat[0] & 1u) == 0) return;
  std::size_t last = at + kMessageHeaderBytes + size;
  for (int i = 0; i < 3; ++i) {
    const std::uint64_t o = LoadUnsigned(data_ + body + 16 + 8 * i, 8);
    if (o == 0) continue;
    if (o < last || o > bytes_.size()) {
      Fail(at, "appended data offset " + std::to_string(o) +
                   " is not after byte " + std::to_string(last) +
                   " and within the file (" + std::to_string(bytes_.size()) +
                   " bytes)");
    }
    appended_.push_back(static_cast<std::size_t>(o));
    last = static_cast<std::size_t>(o);
  }
}

void ULogReader::Definition(std::size_t at, std::size_t body,
                            std::size_t size) {
  const std::string text(bytes_, body, size);
  const std::size_t colon = text.find(':');
  if (colon == std::string::npos || colon == 0) {
    Fail(at, "expected a format \"name:type field;...\" in message 'F'");
  }
  Format f;
  f.defined_at = at;
  std::size_t start = colon + 1;
  while (start < text.size()) {
    std::size_t stop = text.find(';', start);
    if (stop == std::string::npos) stop = text.size();
    const std::string item = text.substr(start, stop - start);
    start = stop + 1;
    if (item.empty()) continue;
    const std::size_t space = item.find(' ');
    if (space == std::string::npos || space == 0 || space + 1 == item.size()) {
      Fail(at, "expected \"type name\" in format field \"" + item + "\"");
    }
    Field field;
    field.type = item.substr(0, space);
    field.name = item.substr(space + 1);
    const std::size_t bracket = field.type.find('[');
    if (bracket != std::string::npos) {
      // type[n], n a positive count that fits in a message.
      const std::string digits =
          field.type.substr(bracket + 1, field.type.size() - bracket - 2);
      if (field.type.back() != ']' || digits.empty() || digits.size() > 5 ||
          !std::all_of(digits.begin(), digits.end(),
                       [](char c) { return c >= '0' && c <= '9'; })) {
        Fail(at,
             "expected an array \"type[n]\" in format field \"" + item + "\"");
      }
      field.count = std::stoul(digits);
      if (field.count == 0 || field.count > 0xFFFF) {
        Fail(at, "array length out of range in format field \"" + item + "\"");
      }
      field.type.resize(bracket);
    }
    if (field.type.empty())
      Fail(at, "empty type in format field \"" + item + "\"");
    f.fields.push_back(std::move(field));
  }
  formats_[text.substr(0, colon)] = std::move(f);
}

void ULogReader::Resolve(Format* f, const std::string& name, std::size_t at,
                         int depth) {
  if (f->resolved) return;
  if (f->resolving || depth > kMaxNesting) {
    Fail(at, "format \"" + name + "\" nests itself or nests deeper than " +
                 std::to_string(kMaxNesting) + " levels");
  }
  f->resolving = true;
  std::size_t offset = 0;
  std::size_t min_size = 0;
  for (Field& field : f->fields) {
    std::size_t element = BaseTypeSize(field.type);
    if (element == 0) {
      auto it = formats_.find(field.type);
      if (it == formats_.end()) {
        Fail(at, "format \"" + name + "\" names the type \"" + field.type +
                     "\", which no format message defines");
      }
      Resolve(&it->second, field.type, at, depth + 1);
      element = it->second.size;
    }
    field.offset = offset;
    // A message holds at most 65535 bytes: a larger format is corrupt.
    if (element > 0xFFFF / field.count ||
        offset + element * field.count > 0xFFFF) {
      Fail(at, "format \"" + name + "\" is larger than a message can be");
    }
    offset += element * field.count;
    if (field.name.rfind("_padding", 0) != 0) min_size = offset;
  }
  f->size = offset;
  f->min_size = min_size;
  f->resolving = false;
  f->resolved = true;
}

void ULogReader::Parameter(std::size_t at, std::size_t body, std::size_t size) {
  if (size < 1 || data_[body] > size - 1) {
    Fail(at, "expected a key length within parameter message 'P'");
  }
  const std::size_t key_len = data_[body];
  const std::string key(bytes_, body + 1, key_len);
  const std::size_t space = key.find(' ');
  const std::size_t value_at = body + 1 + key_len;
  const std::size_t value_size = size - 1 - key_len;
  if (space == std::string::npos) {
    Fail(at, "expected a key \"type name\" in parameter message 'P'");
  }
  const std::string type = key.substr(0, space);
  if ((type != "int32_t" && type != "float") || value_size != 4) {
    Fail(at, "expected an int32_t or float parameter of 4 bytes, found \"" +
                 type + "\" with " + std::to_string(value_size) + " bytes");
  }
  const double value =
      type == "float" ? LoadFloat(data_ + value_at)
                      : static_cast<double>(LoadSigned(data_ + value_at, 4));
  log_.parameters.push_back({key.substr(space + 1), value});
}

bool ULogReader::Find(const Format& f, const std::string& field,
                      const std::string& type, std::size_t count, Slot* slot) {
  for (const Field& x : f.fields) {
    if (x.name == field && x.type == type && x.count >= count) {
      slot->offset = x.offset;
      DecodeType(type, slot);
      return true;
    }
  }
  return false;
}

void ULogReader::AddFeeds(Subscription* sub, const Format& f) {
  Slot time;
  if (!Find(f, "timestamp", "uint64_t", 1, &time)) return;
  // A three-element vector field, or three float fields x, y, z.
  const auto vector_feed = [&](internal::SeriesCollector* c, int rank,
                               const std::string& field,
                               const std::string& units) {
    Slot v;
    if (!Find(f, field, "float", 3, &v)) return;
    Feed feed;
    feed.collector = c;
    feed.series = c->Get(rank, sub->topic + "." + field, sub->multi_id, units);
    feed.time = time;
    for (int j = 0; j < 3; ++j) {
      feed.axis[j] = v;  // the float elements of the vector field
      feed.axis[j].offset = v.offset + 4 * j;
    }
    sub->feeds.push_back(feed);
  };
  const auto xyz_feed = [&](internal::SeriesCollector* c, int rank,
                            const std::string& units) {
    Feed feed;
    if (!Find(f, "x", "float", 1, &feed.axis[0]) ||
        !Find(f, "y", "float", 1, &feed.axis[1]) ||
        !Find(f, "z", "float", 1, &feed.axis[2])) {
      log_.warnings.push_back(sub->topic +
                              " has no float fields x, y, z; not read");
      return;
    }
    feed.collector = c;
    feed.series = c->Get(rank, sub->topic, sub->multi_id, units);
    feed.time = time;
    sub->feeds.push_back(feed);
  };
  if (sub->topic == "sensor_mag") xyz_feed(&mags_, 0, "gauss");
  if (sub->topic == "sensor_combined") {
    vector_feed(&mags_, 1, "magnetometer_ga", "gauss");
    vector_feed(&accels_, 1, "accelerometer_m_s2", "m/s^2");
  }
  if (sub->topic == "vehicle_magnetometer") {
    vector_feed(&mags_, 2, "magnetometer_ga", "gauss");
  }
  if (sub->topic == "sensor_accel") xyz_feed(&accels_, 0, "m/s^2");
}

void ULogReader::Subscribe(std::size_t at, std::size_t body, std::size_t size) {
  if (size < 4) Fail(at, "expected multi_id, msg_id and a name in message 'A'");
  Subscription sub;
  sub.multi_id = data_[body];
  const auto msg_id =
      static_cast<std::uint16_t>(LoadUnsigned(data_ + body + 1, 2));
  sub.topic = std::string(bytes_, body + 3, size - 3);
  auto it = formats_.find(sub.topic);
  if (it == formats_.end()) {
    Fail(at, "subscription to \"" + sub.topic +
                 "\", which no format message defines");
  }
  Resolve(&it->second, sub.topic, at, 0);
  sub.size = it->second.size;
  sub.min_size = it->second.min_size;
  AddFeeds(&sub, it->second);
  const auto counted = data_counts_.find(msg_id);
  if (counted != data_counts_.end()) {
    // No more messages than the rest of the file holds at this size.
    const std::size_t fit =
        (bytes_.size() - at) /
        (kMessageHeaderBytes + 2 + std::max<std::size_t>(sub.min_size, 1));
    const std::size_t expected = std::min(counted->second, fit);
    for (const Feed& feed : sub.feeds) {
      feed.series->samples.reserve(feed.series->samples.size() + expected);
    }
  }
  const std::string key = sub.multi_id > 0
                              ? sub.topic + "/" + std::to_string(sub.multi_id)
                              : sub.topic;
  sub.count = &counts_[key];
  subscriptions_[msg_id] = std::move(sub);
}

void ULogReader::Data(std::size_t at, std::size_t body, std::size_t size) {
  if (size < 2) Fail(at, "expected a msg_id in data message 'D'");
  const auto msg_id = static_cast<std::uint16_t>(LoadUnsigned(data_ + body, 2));
  auto it = subscriptions_.find(msg_id);
  if (it == subscriptions_.end()) {
    Fail(at, "data message for msg_id " + std::to_string(msg_id) +
                 ", which no subscription 'A' defines");
  }
  const Subscription& sub = it->second;
  const std::size_t payload = size - 2;
  if (payload < sub.min_size || payload > sub.size) {
    Fail(at, "data message of " + std::to_string(payload) + " bytes for \"" +
                 sub.topic + "\", whose format has " +
                 std::to_string(sub.size) + " (" +
                 std::to_string(sub.min_size) + " without trailing padding)");
  }
  ++data_messages_;
  ++*sub.count;
  const unsigned char* p = data_ + body + 2;
  for (const Feed& feed : sub.feeds) {
    const double t_s = LoadSlot(p + feed.time.offset, feed.time) / 1e6;
    double v[3];
    for (int j = 0; j < 3; ++j) v[j] = LoadSlot(p + feed.axis[j].offset, feed.axis[j]);
    feed.collector->Add(feed.series, t_s, v[0], v[1], v[2]);
  }
}

}  // namespace

FlightLog ReadULog(std::istream& in, const std::string& name) {
  return ULogReader(internal::ReadAllBytes(in, name), name).Read();
}

}  // namespace magcal
