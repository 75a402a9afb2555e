// The minimal ULog writer of magcal/flight_log.h, after PX4's ULog file
// format specification (https://docs.px4.io/main/en/dev_log/ulog_file_format.html):
// every message is a uint16 size (of the body), a uint8 type and the body;
// numbers are little-endian.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <type_traits>

#include "magcal/flight_log.h"

namespace magcal {
namespace {

// The little-endian bytes of v, by shifts (whatever the machine's order).
template <typename T>
std::string Le(T v) {
  static_assert(sizeof(T) <= 8, "at most 8 bytes");
  std::uint64_t u = 0;
  if constexpr (sizeof(T) == 4 && std::is_floating_point_v<T>) {
    std::uint32_t w;
    std::memcpy(&w, &v, 4);
    u = w;
  } else {
    u = static_cast<std::uint64_t>(v);
  }
  std::string s;
  for (std::size_t i = 0; i < sizeof(T); ++i) s += static_cast<char>((u >> (8 * i)) & 0xFF);
  return s;
}

}  // namespace

ULogWriter::ULogWriter(
    std::ostream& out,
    const std::vector<std::pair<std::string, float>>& parameters,
    double rate_hz, bool with_accelerometer, bool with_gps,
    const std::vector<std::uint32_t>& mag_device_ids, bool with_battery)
    : out_(out),
      dt_s_(rate_hz > 0 ? 1.0 / rate_hz : 0.01),
      with_accelerometer_(with_accelerometer),
      with_gps_(with_gps),
      with_battery_(with_battery),
      mag_ids_(mag_device_ids) {
  if (mag_ids_.size() > 4) {
    throw std::invalid_argument("ULogWriter: at most 4 magnetometers");
  }
  // Header: magic "ULog" 0x01 0x12 0x35, version 1, the start time (us).
  out_ << std::string("ULog\x01\x12\x35", 7) << '\x01' << Le<std::uint64_t>(0);
  // Flag bits ('B', right after the header): compat, incompat flags and
  // three appended-data offsets, all zero.
  Message('B', std::string(40, '\0'));
  Message('F', mag_ids_.empty()
                   ? "sensor_mag:uint64_t timestamp;float x;float y;float z;"
                   : "sensor_mag:uint64_t timestamp;uint32_t device_id;float "
                     "x;float y;float z;");
  if (with_accelerometer_) {
    Message('F', "sensor_accel:uint64_t timestamp;float x;float y;float z;");
  }
  if (with_gps_) {
    Message('F',
            "vehicle_gps_position:uint64_t timestamp;uint64_t "
            "time_utc_usec;int32_t lat;int32_t lon;int32_t alt;int32_t "
            "alt_ellipsoid;uint8_t fix_type;");
  }
  if (with_battery_) {
    Message('F', "battery_status:uint64_t timestamp;float current_a;");
  }
  for (const auto& [name, value] : parameters) {
    const std::string key = "float " + name;
    if (key.size() > 255) throw std::invalid_argument("ULogWriter: parameter name too long");
    Message('P', std::string(1, static_cast<char>(key.size())) + key + Le<float>(value));
  }
  // add_logged_message: multi_id 0, msg_id 0, the topic's name.
  Message('A', std::string(1, '\0') + Le<std::uint16_t>(0) + "sensor_mag");
  // msg_id 3, 4, 5: magnetometers 1, 2, 3 (multi_id 1, 2, 3).
  for (std::size_t i = 1; i < mag_ids_.size(); ++i) {
    Message('A', std::string(1, static_cast<char>(i)) +
                     Le<std::uint16_t>(static_cast<std::uint16_t>(2 + i)) +
                     "sensor_mag");
  }
  // msg_id 1: the accelerometer.
  if (with_accelerometer_) {
    Message('A', std::string(1, '\0') + Le<std::uint16_t>(1) + "sensor_accel");
  }
  // msg_id 2: the GNSS receiver.
  if (with_gps_) {
    Message('A', std::string(1, '\0') + Le<std::uint16_t>(2) +
                     "vehicle_gps_position");
  }
  // msg_id 6: the battery.
  if (with_battery_) {
    Message('A',
            std::string(1, '\0') + Le<std::uint16_t>(6) + "battery_status");
  }
}

void ULogWriter::WriteBattery(double current_a) {
  if (!with_battery_ || first_) {
    throw std::logic_error(
        "ULogWriter: WriteBattery takes a writer made with_battery, after a "
        "Write");
  }
  Message('D', Le<std::uint16_t>(6) + Le<std::uint64_t>(last_us_) +
                   Le<float>(static_cast<float>(current_a)));
}

void ULogWriter::WriteGps(const GpsFix& fix) {
  if (!with_gps_) {
    throw std::logic_error("ULogWriter: a writer without GPS writes no fix");
  }
  const std::uint64_t utc =
      std::isfinite(fix.utc_year)
          ? static_cast<std::uint64_t>(
                std::llround(UnixTimeOfDecimalYear(fix.utc_year) * 1e6))
          : 0;
  const auto mm = static_cast<std::int32_t>(std::lround(fix.height_km * 1e6));
  Message('D', Le<std::uint16_t>(2) +
                   Le<std::uint64_t>(static_cast<std::uint64_t>(
                       std::llround(fix.t_s * 1e6))) +
                   Le<std::uint64_t>(utc) +
                   Le<std::int32_t>(static_cast<std::int32_t>(
                       std::lround(fix.latitude_deg * 1e7))) +
                   Le<std::int32_t>(static_cast<std::int32_t>(
                       std::lround(fix.longitude_deg * 1e7))) +
                   Le<std::int32_t>(mm) + Le<std::int32_t>(mm) +
                   Le<std::uint8_t>(static_cast<std::uint8_t>(fix.fix_type)));
}

void ULogWriter::Message(char type, const std::string& body) {
  out_ << Le<std::uint16_t>(static_cast<std::uint16_t>(body.size())) << type << body;
}

std::uint64_t ULogWriter::NextTimeUs(double t_s) {
  double t = std::isfinite(t_s) ? t_s : (first_ ? 0.0 : last_t_s_ + dt_s_);
  if (!first_ && !(t > last_t_s_)) t = last_t_s_ + dt_s_;
  first_ = false;
  last_t_s_ = t;
  return static_cast<std::uint64_t>(std::llround(t * 1e6));
}

void ULogWriter::Data(std::uint16_t msg_id, std::uint64_t us,
                      const Eigen::Vector3d& v) {
  Message('D', Le<std::uint16_t>(msg_id) + Le<std::uint64_t>(us) +
                   Le<float>(static_cast<float>(v(0))) +
                   Le<float>(static_cast<float>(v(1))) +
                   Le<float>(static_cast<float>(v(2))));
}

void ULogWriter::Mag(int index, std::uint64_t us, const Eigen::Vector3d& b) {
  last_us_ = us;
  if (mag_ids_.empty()) {
    Data(0, us, b);
    return;
  }
  const auto id = static_cast<std::uint16_t>(index == 0 ? 0 : 2 + index);
  Message('D', Le<std::uint16_t>(id) + Le<std::uint64_t>(us) +
                   Le<std::uint32_t>(mag_ids_[index]) +
                   Le<float>(static_cast<float>(b(0))) +
                   Le<float>(static_cast<float>(b(1))) +
                   Le<float>(static_cast<float>(b(2))));
}

void ULogWriter::WriteMagnetometer(int index, const Eigen::Vector3d& b) {
  if (index < 1 || index >= static_cast<int>(mag_ids_.size()) || first_) {
    throw std::logic_error(
        "ULogWriter: WriteMagnetometer takes a magnetometer after the first, "
        "after a Write");
  }
  Mag(index, last_us_, b);
}

void ULogWriter::Write(const Sample& s) {
  if (with_accelerometer_) {
    throw std::logic_error(
        "ULogWriter: a writer with an accelerometer writes both sensors");
  }
  Mag(0, NextTimeUs(s.t_s), s.b);
}

void ULogWriter::Write(const Sample& s, const Eigen::Vector3d& accel_ms2) {
  if (!with_accelerometer_) {
    throw std::logic_error(
        "ULogWriter: a writer without an accelerometer writes the field only");
  }
  const std::uint64_t us = NextTimeUs(s.t_s);
  Mag(0, us, s.b);
  Data(1, us, accel_ms2);
}

}  // namespace magcal
