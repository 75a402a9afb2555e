// The ULog reader's subscriptions and data: the series an 'A' message
// feeds (the fields found in its format) and the samples of each 'D'
// message.
#include <algorithm>
#include <cstdint>
#include <string>

#include "io/ulog/reader.h"

namespace magcal::internal::ulog {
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

void ULogReader::AddFeeds(Subscription* sub, const Format& f) {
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

}  // namespace magcal::internal::ulog
