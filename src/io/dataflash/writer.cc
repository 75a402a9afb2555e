// The minimal DataFlash writer of magcal/flight_log.h: each message the
// head 0xA3 0x95, its type and the payload its FMT gives, little-endian.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "magcal/flight_log.h"

namespace magcal {
namespace {

constexpr int kFmt = 128, kParm = 64, kMag = 30, kGps = 40, kImu = 29,
              kBat = 41;

template <typename T>
std::string Le(T v) {
  std::string s(sizeof(T), '\0');
  std::uint64_t u = 0;
  if constexpr (std::is_floating_point_v<T>) {
    static_assert(sizeof(T) == 4, "float only");
    std::uint32_t w;
    std::memcpy(&w, &v, 4);
    u = w;
  } else {
    u = static_cast<std::uint64_t>(v);
  }
  for (std::size_t i = 0; i < sizeof(T); ++i)
    s[i] = static_cast<char>((u >> (8 * i)) & 0xFF);
  return s;
}

// `text` in a field of n bytes, zero-padded.
std::string Fixed(const std::string& text, std::size_t n) {
  std::string s = text.substr(0, n);
  s.resize(n, '\0');
  return s;
}

std::string Fmt(int type, int length, const std::string& name,
                const std::string& format, const std::string& labels) {
  return std::string(1, static_cast<char>(type)) +
         std::string(1, static_cast<char>(length)) + Fixed(name, 4) +
         Fixed(format, 16) + Fixed(labels, 64);
}

}  // namespace

DataFlashWriter::DataFlashWriter(
    std::ostream& out,
    const std::vector<std::pair<std::string, float>>& parameters,
    double rate_hz, bool with_gps)
    : out_(out),
      dt_s_(rate_hz > 0 ? 1.0 / rate_hz : 0.01),
      with_gps_(with_gps) {
  Message(kFmt,
          Fmt(kFmt, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns"));
  Message(kFmt, Fmt(kParm, 31, "PARM", "QNf", "TimeUS,Name,Value"));
  Message(kFmt,
          Fmt(kMag, 35, "MAG", "QBhhhhhhhhhBI",
              "TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOX,MOY,MOZ,Health,S"));
  Message(kFmt, Fmt(kImu, 36, "IMU", "QBffffff",
                    "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ"));
  Message(kFmt, Fmt(kBat, 20, "BAT", "QBff", "TimeUS,Inst,Volt,Curr"));
  if (with_gps_) {
    Message(kFmt, Fmt(kGps, 32, "GPS", "QBBIHBLLe",
                      "TimeUS,I,Status,GMS,GWk,NSats,Lat,Lng,Alt"));
  }
  for (const auto& [name, value] : parameters) {
    if (name.size() > 16)
      throw std::invalid_argument("DataFlashWriter: parameter name too long");
    Message(kParm, Le<std::uint64_t>(0) + Fixed(name, 16) + Le<float>(value));
  }
}

void DataFlashWriter::Message(int type, const std::string& payload) {
  out_ << "\xA3\x95" << static_cast<char>(type) << payload;
}

void DataFlashWriter::WriteMag(int instance, const Eigen::Vector3d& b_mg) {
  if (instance < 0 || instance > 2) {
    throw std::invalid_argument("DataFlashWriter: MAG instances are 0-2");
  }
  if (instance == 0) {
    if (!first_) t_s_ += dt_s_;
    first_ = false;
  }
  std::string p =
      Le<std::uint64_t>(static_cast<std::uint64_t>(std::llround(t_s_ * 1e6))) +
      Le<std::uint8_t>(static_cast<std::uint8_t>(instance));
  for (int j = 0; j < 3; ++j) {
    const double v = std::round(b_mg(j));
    if (!(std::abs(v) <= 32767.0)) {
      throw std::invalid_argument(
          "DataFlashWriter: a MAG reading beyond int16 milligauss");
    }
    p += Le<std::int16_t>(static_cast<std::int16_t>(v));
  }
  for (int j = 0; j < 6; ++j)
    p += Le<std::int16_t>(0);                       // offsets, motor offsets
  p += Le<std::uint8_t>(1) + Le<std::uint32_t>(0);  // healthy; S
  Message(kMag, p);
}

void DataFlashWriter::WriteImu(const Eigen::Vector3d& accel_ms2) {
  std::string p =
      Le<std::uint64_t>(static_cast<std::uint64_t>(std::llround(t_s_ * 1e6))) +
      Le<std::uint8_t>(0);
  for (int j = 0; j < 3; ++j) p += Le<float>(0.0f);
  for (int j = 0; j < 3; ++j) p += Le<float>(static_cast<float>(accel_ms2(j)));
  Message(kImu, p);
}

void DataFlashWriter::WriteBattery(double current_a) {
  Message(kBat, Le<std::uint64_t>(
                    static_cast<std::uint64_t>(std::llround(t_s_ * 1e6))) +
                    Le<std::uint8_t>(0) + Le<float>(0.0f) +
                    Le<float>(static_cast<float>(current_a)));
}

void DataFlashWriter::WriteGps(const GpsFix& fix) {
  if (!with_gps_)
    throw std::logic_error(
        "DataFlashWriter: a writer without GPS writes no fix");
  std::uint32_t ms = 0;
  std::uint16_t week = 0;
  if (std::isfinite(fix.utc_year)) {
    // GPS time: from 1980-01-06 (Unix 315964800 s), 18 leap seconds ahead
    // of UTC.
    const double gps = UnixTimeOfDecimalYear(fix.utc_year) - 315964800.0 + 18.0;
    const double w = std::floor(gps / 604800.0);
    week = static_cast<std::uint16_t>(w);
    ms = static_cast<std::uint32_t>(std::llround((gps - w * 604800.0) * 1e3));
  }
  Message(kGps, Le<std::uint64_t>(
                    static_cast<std::uint64_t>(std::llround(fix.t_s * 1e6))) +
                    Le<std::uint8_t>(0) +
                    Le<std::uint8_t>(static_cast<std::uint8_t>(fix.fix_type)) +
                    Le<std::uint32_t>(ms) + Le<std::uint16_t>(week) +
                    Le<std::uint8_t>(12) +
                    Le<std::int32_t>(static_cast<std::int32_t>(
                        std::lround(fix.latitude_deg * 1e7))) +
                    Le<std::int32_t>(static_cast<std::int32_t>(
                        std::lround(fix.longitude_deg * 1e7))) +
                    Le<std::int32_t>(static_cast<std::int32_t>(
                        std::lround(fix.height_km * 1e5))));
}

}  // namespace magcal
