// The ULog reader's per-message path, in one translation unit so that the
// compiler inlines it: the subscriptions (the series an 'A' message feeds,
// the fields found in its format) and the samples of each 'D' message; the
// message loop (the file header, each message's header checked against the
// file's end and the appended data, the message types dispatched, the flag
// bits and the parameters); and ReadULog.
#include "io/ulog/reader.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

namespace magcal {
namespace internal::ulog {

namespace {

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

}  // namespace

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

bool ULogReader::FindNumber(const Format& f, const std::string& field,
                            Slot* slot) {
  for (const Field& x : f.fields) {
    if (x.name == field && x.count == 1 && BaseTypeSize(x.type) > 0 &&
        x.type != "bool" && x.type != "char") {
      slot->offset = x.offset;
      DecodeType(x.type, slot);
      return true;
    }
  }
  return false;
}

GpsFeed ULogReader::GpsFeedOf(const Format& f) {
  GpsFeed g;
  if (!Find(f, "timestamp", "uint64_t", 1, &g.time)) return g;
  if (FindNumber(f, "latitude_deg", &g.lat) &&
      FindNumber(f, "longitude_deg", &g.lon)) {
    g.angle_scale = 1.0;    // deg
    g.height_scale = 1e-3;  // m to km
    g.height_above_ellipsoid = FindNumber(f, "altitude_ellipsoid_m", &g.height);
    if (!g.height_above_ellipsoid &&
        !FindNumber(f, "altitude_msl_m", &g.height))
      return g;
  } else if (FindNumber(f, "lat", &g.lat) && FindNumber(f, "lon", &g.lon)) {
    g.angle_scale = 1e-7;   // 1e-7 deg
    g.height_scale = 1e-6;  // mm to km
    g.height_above_ellipsoid = FindNumber(f, "alt_ellipsoid", &g.height);
    if (!g.height_above_ellipsoid && !FindNumber(f, "alt", &g.height)) return g;
  } else {
    return g;
  }
  g.has_utc = FindNumber(f, "time_utc_usec", &g.utc);
  g.has_fix = FindNumber(f, "fix_type", &g.fix);
  g.active = true;
  return g;
}

void ULogReader::AddFeeds(Subscription* sub, const Format& f) {
  // The first GNSS receiver (multi_id 0).
  if ((sub->topic == "vehicle_gps_position" || sub->topic == "sensor_gps") &&
      sub->multi_id == 0) {
    sub->gps = GpsFeedOf(f);
  }
  // The first battery (multi_id 0), whose current PX4's CAL_MAG_COMP_TYP 2
  // takes.
  if (sub->topic == "battery_status" && sub->multi_id == 0) {
    sub->battery.active =
        Find(f, "timestamp", "uint64_t", 1, &sub->battery.time) &&
        FindNumber(f, "current_a", &sub->battery.current);
  }
  Slot time;
  if (!Find(f, "timestamp", "uint64_t", 1, &time)) return;
  // A three-element vector field, or three float fields x, y, z.
  const auto vector_feed = [&](SeriesCollector* c, int rank,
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
  const auto xyz_feed = [&](SeriesCollector* c, int rank,
                            const std::string& units) {
    Feed feed;
    if (!Find(f, "x", "float", 1, &feed.axis[0]) ||
        !Find(f, "y", "float", 1, &feed.axis[1]) ||
        !Find(f, "z", "float", 1, &feed.axis[2])) {
      log_.warnings.push_back(
          {WarningCode::kSeriesNotRead,
           sub->topic + " has no float fields x, y, z; not read"});
      return;
    }
    feed.collector = c;
    feed.series = c->Get(rank, sub->topic, sub->multi_id, units);
    feed.time = time;
    feed.has_device_id = Find(f, "device_id", "uint32_t", 1, &feed.device_id);
    feed.has_external = Find(f, "is_external", "bool", 1, &feed.external);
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
    if (feed.has_device_id) {
      const double id = LoadSlot(p + feed.device_id.offset, feed.device_id);
      if (id != 0.0) feed.series->device_id = static_cast<std::uint32_t>(id);
    }
    if (feed.has_external) {
      feed.series->external =
          LoadSlot(p + feed.external.offset, feed.external) != 0.0;
    }
  }
  if (sub.battery.active) {
    const BatteryFeed& b = sub.battery;
    BatteryReading reading;
    reading.t_s = LoadSlot(p + b.time.offset, b.time) / 1e6;
    reading.current_a = LoadSlot(p + b.current.offset, b.current);
    // -1: PX4's "not measured".
    if (std::isfinite(reading.current_a) && reading.current_a != -1.0)
      log_.battery.push_back(reading);
  }
  if (sub.gps.active) {
    const GpsFeed& g = sub.gps;
    GpsFix fix;
    fix.t_s = LoadSlot(p + g.time.offset, g.time) / 1e6;
    fix.latitude_deg = LoadSlot(p + g.lat.offset, g.lat) * g.angle_scale;
    fix.longitude_deg = LoadSlot(p + g.lon.offset, g.lon) * g.angle_scale;
    fix.height_km = LoadSlot(p + g.height.offset, g.height) * g.height_scale;
    fix.height_above_ellipsoid = g.height_above_ellipsoid;
    // No fix type: a 3-D fix is assumed where the position is not zero.
    // A fix type beyond a byte's is none (a field of another layout).
    const double type = g.has_fix ? LoadSlot(p + g.fix.offset, g.fix) : -1.0;
    fix.fix_type =
        g.has_fix ? (type >= 0.0 && type <= 255.0 ? static_cast<int>(type) : 0)
        : (fix.latitude_deg != 0.0 || fix.longitude_deg != 0.0) ? 3
                                                                : 0;
    const double utc_us = g.has_utc ? LoadSlot(p + g.utc.offset, g.utc) : 0.0;
    // A time beyond a uint64_t's microseconds (a field of another type) is
    // none.
    if (utc_us > 0.0 && utc_us < 1.8e19) {
      fix.utc_year = DecimalYearOfUnixTime(utc_us / 1e6);
    }
    if (std::isfinite(fix.latitude_deg) && std::isfinite(fix.longitude_deg) &&
        std::isfinite(fix.height_km)) {
      log_.gps.push_back(fix);
    }
  }
}

// --- The message loop ---------------------------------------------------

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

void ULogReader::CheckHeader() const {
  const std::size_t n = bytes_.size();
  if (n < kHeaderBytes ||
      DetectLogFormat(std::string_view(bytes_.data(), n)) != LogFormat::kULog) {
    Fail(0, n < kHeaderBytes
                ? "expected the 16-byte ULog header, the file has " +
                      std::to_string(n) + " bytes"
                : "expected the ULog magic \"ULog\" 0x01 0x12 0x35");
  }
}

FlightLog ULogReader::Read() {
  CheckHeader();
  CountData();
  const std::size_t n = bytes_.size();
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
      CutShort(pos,
               "expected a 3-byte message header, " + std::to_string(n - pos) +
                   " bytes left",
               "the last " + std::to_string(n - pos) + " bytes (from byte " +
                   std::to_string(pos) + ") are a cut message header; ignored");
      break;
    }
    const std::size_t size = LoadUnsigned(data_ + pos, 2);
    const char type = static_cast<char>(data_[pos + 2]);
    const std::size_t body = pos + kMessageHeaderBytes;
    const std::size_t end = body + size;
    if (next_appended < appended_.size() && end > appended_[next_appended]) {
      log_.warnings.push_back({WarningCode::kLogSkipped,
                               "message at byte " + std::to_string(pos) +
                                   " runs into the appended data at byte " +
                                   std::to_string(appended_[next_appended]) +
                                   "; skipped"});
      pos = appended_[next_appended];
      continue;
    }
    if (end > n) {
      CutShort(pos,
               std::string("message '") + type + "' of " + std::to_string(size) +
                   " bytes runs past the end of the file (" +
                   std::to_string(n - body) + " bytes left)",
               std::string("the last message ('") + type + "' at byte " +
                   std::to_string(pos) + ", " + std::to_string(size) +
                   " bytes) is cut short at the end of the file; ignored");
      break;
    }
    Dispatch(type, pos, body, size, first);
    first = false;
    pos = end;
  }
  if (unknown_messages_ > 0) {
    log_.warnings.push_back(
        {WarningCode::kLogSkipped, std::to_string(unknown_messages_) +
                                       " messages of unknown type skipped"});
  }
  return Finish(counts_);
}

void ULogReader::Dispatch(char type, std::size_t at, std::size_t body,
                          std::size_t size, bool first) {
  switch (type) {
    case 'B':
      if (!first) Fail(at, "flag bits message 'B' after the first message");
      Flags(at, body, size);
      break;
    case 'F':
      Definition(at, body, size);
      break;
    case 'P':
      Parameter(at, body, size);
      break;
    case 'A':
      Subscribe(at, body, size);
      break;
    case 'R':
      if (size < 2) Fail(at, "expected a msg_id in message 'R'");
      subscriptions_.erase(
          static_cast<std::uint16_t>(LoadUnsigned(data_ + body, 2)));
      break;
    case 'D':
      Data(at, body, size);
      break;
    case 'I':
    case 'M':
    case 'Q': {
      // Checked for a key that fits; the values are not needed.
      const std::size_t lead = type == 'I' ? 0 : 1;
      if (size < lead + 1 || data_[body + lead] > size - lead - 1) {
        Fail(at, std::string("expected a key length within message '") +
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

}  // namespace internal::ulog

FlightLog ReadULog(std::istream& in, const std::string& name) {
  return internal::ulog::ULogReader(internal::ReadAllBytes(in, name), name).Read();
}

}  // namespace magcal
