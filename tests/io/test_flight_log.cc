// Flight-controller logs (magcal/flight_log.h): synthetic ULog and DataFlash
// logs written byte by byte from the formats' documents, with exact values
// to recover and hostile variants; the three real PX4 logs of shared/data;
// the program's --list and --instance.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/LU>

#include "magcal/error.h"
#include "magcal/flight_log.h"
#include "magcal/static_detect.h"
#include "test_util.h"

namespace magcal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// Little-endian bytes of an integer or a float/double.
template <typename T>
std::string Le(T v) {
  unsigned char raw[sizeof(T)];
  std::memcpy(raw, &v, sizeof(T));
  std::uint64_t u = 0;
  std::memcpy(&u, raw, sizeof(T));  // host order, then written LSB first
  std::string s;
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    s += static_cast<char>((u >> (8 * i)) & 0xFF);
  }
  return s;
}

// `text` in a fixed field of n bytes, NUL padded.
std::string Fixed(const std::string& text, std::size_t n) {
  std::string s = text.substr(0, n);
  s.resize(n, '\0');
  return s;
}

// A ULog file as the specification lays it out: the 16-byte header, then
// messages {uint16_t size; uint8_t type; body}.
class ULogBuilder {
 public:
  explicit ULogBuilder(bool flag_bits = true) {
    bytes_ =
        std::string("ULog\x01\x12\x35", 7) + '\x01' + Le<std::uint64_t>(1000);
    if (flag_bits) Message('B', std::string(40, '\0'));
  }
  void Message(char type, const std::string& body) {
    bytes_ += Le<std::uint16_t>(static_cast<std::uint16_t>(body.size()));
    bytes_ += type;
    bytes_ += body;
  }
  void Param(const std::string& name, float v) {
    const std::string key = "float " + name;
    Message('P', std::string(1, static_cast<char>(key.size())) + key + Le(v));
  }
  void Param(const std::string& name, std::int32_t v) {
    const std::string key = "int32_t " + name;
    Message('P', std::string(1, static_cast<char>(key.size())) + key + Le(v));
  }
  void Subscribe(int multi_id, std::uint16_t msg_id, const std::string& topic) {
    Message('A',
            std::string(1, static_cast<char>(multi_id)) + Le(msg_id) + topic);
  }
  void Data(std::uint16_t msg_id, const std::string& payload) {
    Message('D', Le(msg_id) + payload);
  }
  std::string& bytes() { return bytes_; }

 private:
  std::string bytes_;
};

// PX4's newer sensor_mag: 41 bytes of fields and 7 of trailing padding.
constexpr char kSensorMagFormat[] =
    "sensor_mag:uint64_t timestamp;uint64_t timestamp_sample;uint32_t "
    "device_id;float x;float y;float z;float temperature;uint32_t "
    "error_count;bool is_external;uint8_t[7] _padding0;";

std::string SensorMag(std::uint64_t t_us, float x, float y, float z,
                      bool padding) {
  std::string p = Le(t_us) + Le(t_us - 7) + Le<std::uint32_t>(263178) + Le(x) +
                  Le(y) + Le(z) + Le(31.5f) + Le<std::uint32_t>(0) + '\x01';
  if (padding) p += std::string(7, '\0');
  return p;
}

FlightLog ReadULogBytes(const std::string& bytes,
                        const std::string& name = "t.ulg") {
  std::istringstream in(bytes);
  return ReadULog(in, name);
}

// The log of the ULog tests: two sensor_mag instances (one written without
// its trailing padding, as the specification allows), an older
// sensor_combined with a nested type ahead of its vectors, and parameters.
ULogBuilder SyntheticULog() {
  ULogBuilder b;
  b.Message('I', std::string(1, '\x10') + "char[3] sys_namePX4");
  b.Message('F', kSensorMagFormat);
  b.Message('F', "vec2:float a;int16_t b;uint8_t[2] _padding0;");
  b.Message('F',
            "sensor_combined:uint64_t timestamp;vec2[2] nested;float[3] "
            "magnetometer_ga;float[3] accelerometer_m_s2;");
  b.Param("CAL_MAG0_XOFF", 0.03125f);
  b.Param("CAL_MAG0_ID", std::int32_t{263178});
  b.Subscribe(0, 3, "sensor_mag");
  b.Subscribe(1, 4, "sensor_mag");
  b.Subscribe(0, 9, "sensor_combined");
  b.Data(3, SensorMag(1000000, 0.25f, -0.125f, 0.5f, true));
  b.Data(4, SensorMag(1000500, -0.375f, 0.0625f, 0.4375f, false));
  b.Data(3, SensorMag(1100000, 0.2578125f, -0.1171875f, 0.4921875f, false));
  b.Message('L', std::string(1, '6') + Le<std::uint64_t>(1100001) + "hello");
  const std::string nested =
      Le(1.5f) + Le<std::int16_t>(-2) + std::string(2, '\0');
  b.Data(9, Le<std::uint64_t>(2500000) + nested + nested + Le(0.1875f) +
                Le(0.3125f) + Le(-0.40625f) + Le(0.5f) + Le(-0.25f) +
                Le(-9.75f));
  return b;
}

TEST(ULogReader, RecoversSeriesParametersAndCountsExactly) {
  const FlightLog log = ReadULogBytes(SyntheticULog().bytes());
  EXPECT_EQ(log.format, LogFormat::kULog);
  EXPECT_TRUE(log.warnings.empty()) << log.warnings.front().message;
  ASSERT_EQ(log.magnetometers.size(), 3u);
  const LogSeries& m0 = log.magnetometers[0];
  EXPECT_EQ(m0.name, "sensor_mag");
  EXPECT_EQ(m0.instance, 0);
  EXPECT_EQ(m0.units, "gauss");
  ASSERT_EQ(m0.samples.size(), 2u);
  // Binary fractions: exact in float and double.
  EXPECT_EQ(m0.samples[0].b, Eigen::Vector3d(0.25, -0.125, 0.5));
  EXPECT_EQ(m0.samples[0].t_s, 1.0);
  EXPECT_EQ(m0.samples[1].b, Eigen::Vector3d(0.2578125, -0.1171875, 0.4921875));
  EXPECT_EQ(m0.samples[1].t_s, 1.1);
  const LogSeries& m1 = log.magnetometers[1];
  EXPECT_EQ(m1.instance, 1);
  ASSERT_EQ(m1.samples.size(), 1u);
  EXPECT_EQ(m1.samples[0].b, Eigen::Vector3d(-0.375, 0.0625, 0.4375));
  EXPECT_EQ(m1.samples[0].t_s, 1.0005);
  // The nested vec2[2] (2 x 8 bytes) moves the vectors to byte 24.
  const LogSeries& c = log.magnetometers[2];
  EXPECT_EQ(c.name, "sensor_combined.magnetometer_ga");
  ASSERT_EQ(c.samples.size(), 1u);
  EXPECT_EQ(c.samples[0].b, Eigen::Vector3d(0.1875, 0.3125, -0.40625));
  EXPECT_EQ(c.samples[0].t_s, 2.5);
  ASSERT_EQ(log.accelerometers.size(), 1u);
  EXPECT_EQ(log.accelerometers[0].name, "sensor_combined.accelerometer_m_s2");
  EXPECT_EQ(log.accelerometers[0].units, "m/s^2");
  EXPECT_EQ(log.accelerometers[0].samples[0].b,
            Eigen::Vector3d(0.5, -0.25, -9.75));
  ASSERT_EQ(log.parameters.size(), 2u);
  EXPECT_EQ(log.parameters[0].first, "CAL_MAG0_XOFF");
  EXPECT_EQ(log.parameters[0].second, 0.03125);
  EXPECT_EQ(log.parameters[1].first, "CAL_MAG0_ID");
  EXPECT_EQ(log.parameters[1].second, 263178.0);
  const std::vector<std::pair<std::string, std::size_t>> messages = {
      {"sensor_combined", 1}, {"sensor_mag", 2}, {"sensor_mag/1", 1}};
  EXPECT_EQ(log.messages, messages);

  const Dataset d = DatasetFromLog(log, 1);
  EXPECT_EQ(d.kind, DataKind::kFreeRotation);
  EXPECT_EQ(d.samples.size(), 1u);
  EXPECT_THAT(d.source, HasSubstr("sensor_mag instance 1"));
  try {
    DatasetFromLog(log, 3);
    ADD_FAILURE() << "no series 3";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no magnetometer series 3"));
    EXPECT_THAT(e.what(), HasSubstr("1 = sensor_mag instance 1 (1 samples)"));
  }
}

// The InputError of a reader on `bytes`, or "" if it read them.
template <typename Reader>
std::string ErrorOf(Reader read, const std::string& bytes) {
  std::istringstream in(bytes);
  try {
    read(in, "bad.log");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

std::string ULogError(const std::string& bytes) {
  return ErrorOf(
      [](std::istream& in, const std::string& n) { return ReadULog(in, n); },
      bytes);
}

TEST(ULogReader, CorruptLogsAreInputErrorsAtTheirByteOffset) {
  const std::string good = SyntheticULog().bytes();
  EXPECT_THAT(ULogError(good.substr(0, 10)),
              HasSubstr("bad.log: byte 0: expected the 16-byte ULog header"));
  std::string magic = good;
  magic[3] = 'x';
  EXPECT_THAT(ULogError(magic), HasSubstr("byte 0: expected the ULog magic"));

  // A data message for a msg_id nobody subscribed: its offset is named.
  ULogBuilder b = SyntheticULog();
  const std::size_t at = b.bytes().size();
  b.Data(77, SensorMag(3000000, 0.f, 0.f, 0.f, true));
  EXPECT_THAT(ULogError(b.bytes()), HasSubstr("byte " + std::to_string(at) +
                                              ": data message for msg_id 77"));

  // A data message whose size is not its format's.
  ULogBuilder s = SyntheticULog();
  const std::size_t short_at = s.bytes().size();
  s.Data(3, SensorMag(3000000, 0.f, 0.f, 0.f, false).substr(0, 40));
  EXPECT_THAT(ULogError(s.bytes()),
              HasSubstr("byte " + std::to_string(short_at) +
                        ": data message of 40 bytes for \"sensor_mag\", whose "
                        "format has 48 (41 without trailing padding)"));

  // Format strings that do not parse, a nested type never defined, a
  // format that nests itself.
  const auto with_format = [](const std::string& f, bool subscribe) {
    ULogBuilder u;
    u.Message('F', f);
    if (subscribe) u.Subscribe(0, 1, f.substr(0, f.find(':')));
    return ULogError(u.bytes());
  };
  EXPECT_THAT(with_format("no colon here", false),
              HasSubstr("byte 59: expected a format"));
  EXPECT_THAT(with_format("t:float", false),
              HasSubstr("expected \"type name\""));
  EXPECT_THAT(with_format("t:float[x] a;", false),
              HasSubstr("expected an array"));
  EXPECT_THAT(with_format("t:float[0] a;", false),
              HasSubstr("array length out of range"));
  EXPECT_THAT(
      with_format("t:uint64_t timestamp;mystery m;", true),
      HasSubstr("names the type \"mystery\", which no format message defines"));
  EXPECT_THAT(with_format("t:uint64_t timestamp;t inner;", true),
              HasSubstr("nests itself"));
  EXPECT_THAT(with_format("t:uint8_t[65535] a;uint8_t b;", true),
              HasSubstr("larger than a message can be"));

  // Unknown incompatible flags: the file cannot be read.
  ULogBuilder f(false);
  std::string flags(40, '\0');
  flags[8] = 2;
  f.Message('B', flags);
  EXPECT_THAT(ULogError(f.bytes()),
              HasSubstr("byte 16: incompatible flag bits"));

  // Cut before any data message: an error, not a warning.
  ULogBuilder d;
  d.Message('F', kSensorMagFormat);
  const std::string defs = d.bytes();
  EXPECT_THAT(ULogError(defs.substr(0, defs.size() - 5)),
              HasSubstr("byte 59: message 'F' of 176 bytes runs past the end"));
}

TEST(ULogReader, ALastMessageCutShortIsAWarning) {
  const std::string good = SyntheticULog().bytes();
  // The last data message (sensor_combined: 3 bytes of header, 2 of msg_id,
  // 8 + 16 + 12 + 12 of fields) cut after 20 of its 53 bytes: the rest is
  // read.
  const FlightLog log = ReadULogBytes(good.substr(0, good.size() - 33));
  ASSERT_EQ(log.warnings.size(), 1u);
  EXPECT_THAT(log.warnings[0].message,
              HasSubstr("is cut short at the end of the file"));
  EXPECT_THAT(log.warnings[0].message,
              HasSubstr("byte " + std::to_string(good.size() - 53)));
  EXPECT_EQ(log.warnings[0].code, WarningCode::kLogTruncated);
  // sensor_combined, without a sample, is not listed.
  ASSERT_EQ(log.magnetometers.size(), 2u);
  EXPECT_EQ(log.magnetometers[0].samples.size(), 2u);
  EXPECT_EQ(log.accelerometers.size(), 0u);
  // Two bytes of a next header: a warning too.
  const FlightLog two = ReadULogBytes(good + "\x05");
  ASSERT_EQ(two.warnings.size(), 1u);
  EXPECT_THAT(two.warnings[0].message, HasSubstr("cut message header"));
  EXPECT_EQ(two.warnings[0].code, WarningCode::kLogTruncated);
}

TEST(ULogReader, AppendedDataIsReadAndAMessageRunningIntoItSkipped) {
  // incompat_flags[0] bit 0 and one appended offset: the main part's last
  // message was cut (its size says 10 more bytes) where the appended data
  // starts.
  ULogBuilder b(false);
  const std::size_t flags_at = b.bytes().size();
  b.Message('B', std::string(40, '\0'));
  b.Message('F', kSensorMagFormat);
  b.Subscribe(0, 3, "sensor_mag");
  b.Data(3, SensorMag(1000000, 0.25f, -0.125f, 0.5f, true));
  const std::size_t cut_at = b.bytes().size();
  b.bytes() += Le<std::uint16_t>(50) + "D" + std::string(5, '\0');
  const std::size_t appended = b.bytes().size();
  b.Data(3, SensorMag(2000000, 0.5f, 0.125f, -0.25f, true));
  std::string& bytes = b.bytes();
  bytes[flags_at + 3 + 8] = 1;  // DATA_APPENDED
  const std::string offset = Le<std::uint64_t>(appended);
  bytes.replace(flags_at + 3 + 16, 8, offset);
  const FlightLog log = ReadULogBytes(bytes);
  ASSERT_EQ(log.magnetometers.size(), 1u);
  ASSERT_EQ(log.magnetometers[0].samples.size(), 2u);
  EXPECT_EQ(log.magnetometers[0].samples[1].b,
            Eigen::Vector3d(0.5, 0.125, -0.25));
  ASSERT_EQ(log.warnings.size(), 1u);
  EXPECT_EQ(log.warnings[0].code, WarningCode::kLogSkipped);
  EXPECT_THAT(log.warnings[0].message,
              HasSubstr("message at byte " + std::to_string(cut_at) +
                        " runs into the appended data at byte " +
                        std::to_string(appended)));
  // An appended offset beyond the file is corrupt.
  bytes.replace(flags_at + 3 + 16, 8, Le<std::uint64_t>(bytes.size() + 1));
  EXPECT_THAT(ULogError(bytes), HasSubstr("byte 16: appended data offset"));
}

// A DataFlash log as ArduPilot writes it: 0xA3 0x95, the type, the fields.
class DataFlashBuilder {
 public:
  DataFlashBuilder() {
    Fmt(128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
  }
  void Fmt(int type, int length, const std::string& name,
           const std::string& format, const std::string& labels) {
    Begin(128);
    bytes_ += static_cast<char>(type);
    bytes_ += static_cast<char>(length);
    bytes_ += Fixed(name, 4) + Fixed(format, 16) + Fixed(labels, 64);
  }
  void Begin(int type) {
    bytes_ += "\xA3\x95";
    bytes_ += static_cast<char>(type);
  }
  template <typename T>
  void Put(T v) {
    bytes_ += Le(v);
  }
  void Text(const std::string& s, std::size_t n) { bytes_ += Fixed(s, n); }
  std::string& bytes() { return bytes_; }

 private:
  std::string bytes_;
};

// The ArduPilot 3.x MAG layout (MAG, MAG2: no instance field) or the newer
// one with the instance `I`.
void DefineMag(DataFlashBuilder* b, int type, const std::string& name,
               bool instance) {
  if (instance) {
    b->Fmt(type, 35, name, "QBhhhhhhhhhBI",
           "TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOX,MOY,MOZ,Health,S");
  } else {
    b->Fmt(type, 34, name, "QhhhhhhhhhBI",
           "TimeUS,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOfsX,MOfsY,MOfsZ,Health,S");
  }
}
void PutMag(DataFlashBuilder* b, int type, std::uint64_t t_us, int instance,
            std::int16_t x, std::int16_t y, std::int16_t z) {
  b->Begin(type);
  b->Put(t_us);
  if (instance >= 0) b->Put(static_cast<std::uint8_t>(instance));
  b->Put(x), b->Put(y), b->Put(z);
  for (std::int16_t ofs : {12, -34, 56, 0, 0, 0}) b->Put(ofs);
  b->Put<std::uint8_t>(1);
  b->Put<std::uint32_t>(t_us / 1000);
}

// A log with every format character (the sizes must add up for the
// messages after it to be found), PARM, IMU and MAG of the given layout.
DataFlashBuilder SyntheticDataFlash(bool instance_field) {
  DataFlashBuilder b;
  b.Fmt(200, 129, "XTRA", "bBhHiIfdnNZcCeEL",
        "b,B,h,H,i,I,f,d,n,N,Z,c,C,e,E,L");
  b.Fmt(201, 84, "XTR2", "MqQa", "M,q,Q,a");
  b.Fmt(64, 31, "PARM", "QNf", "TimeUS,Name,Value");
  b.Fmt(29, 54, "IMU", "QBffffffIIfBBHH",
        "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz");
  if (instance_field) {
    DefineMag(&b, 30, "MAG", true);
  } else {
    DefineMag(&b, 30, "MAG", false);
    DefineMag(&b, 31, "MAG2", false);
  }
  b.Begin(64), b.Put<std::uint64_t>(500), b.Text("COMPASS_OFS_X", 16),
      b.Put(12.5f);
  b.Begin(64), b.Put<std::uint64_t>(501), b.Text("COMPASS_DEV_ID", 16),
      b.Put(97539.0f);
  b.Begin(200);
  b.bytes() += std::string(126, '\x7F');
  b.Begin(201);
  b.bytes() += std::string(81, '\x01');
  b.Begin(29), b.Put<std::uint64_t>(2000000), b.Put<std::uint8_t>(0);
  for (float v : {0.f, 0.f, 0.f, 0.375f, -0.5f, -9.8125f}) b.Put(v);
  b.Put<std::uint32_t>(0), b.Put<std::uint32_t>(0), b.Put(25.f);
  b.Put<std::uint8_t>(1), b.Put<std::uint8_t>(1), b.Put<std::uint16_t>(1000),
      b.Put<std::uint16_t>(1000);
  if (instance_field) {
    PutMag(&b, 30, 2000000, 0, 221, -37, 412);
    PutMag(&b, 30, 2000250, 1, -150, 98, 377);
    PutMag(&b, 30, 2100000, 0, 223, -35, 410);
  } else {
    PutMag(&b, 30, 2000000, -1, 221, -37, 412);
    PutMag(&b, 31, 2000250, -1, -150, 98, 377);
    PutMag(&b, 30, 2100000, -1, 223, -35, 410);
  }
  return b;
}

FlightLog ReadDataFlashBytes(const std::string& bytes) {
  std::istringstream in(bytes);
  return ReadDataFlash(in, "t.bin");
}

std::string DataFlashError(const std::string& bytes) {
  return ErrorOf([](std::istream& in,
                    const std::string& n) { return ReadDataFlash(in, n); },
                 bytes);
}

TEST(DataFlashReader, RecoversBothMagLayoutsExactly) {
  for (bool instance_field : {false, true}) {
    SCOPED_TRACE(instance_field ? "MAG with I" : "MAG, MAG2");
    const FlightLog log =
        ReadDataFlashBytes(SyntheticDataFlash(instance_field).bytes());
    EXPECT_EQ(log.format, LogFormat::kDataFlash);
    // The logged MAG field is ArduPilot's corrected one: each instance says
    // it was turned back into the raw field, and nothing else is warned.
    ASSERT_EQ(log.warnings.size(), 2u);
    EXPECT_THAT(
        log.warnings[0].message,
        HasSubstr("MAG instance 0: ArduPilot logs the corrected field"));
    EXPECT_THAT(log.warnings[1].message, HasSubstr("MAG instance 1"));
    EXPECT_THAT(magcal::testing::Codes(log.warnings),
                ::testing::ElementsAre(WarningCode::kRawReconstructed,
                                       WarningCode::kRawReconstructed));
    ASSERT_EQ(log.magnetometers.size(), 2u);
    const LogSeries& m0 = log.magnetometers[0];
    const LogSeries& m1 = log.magnetometers[1];
    EXPECT_EQ(m0.name, "MAG");
    EXPECT_EQ(m1.name, instance_field ? "MAG" : "MAG2");
    EXPECT_EQ(m0.instance, 0);
    EXPECT_EQ(m1.instance, 1);
    EXPECT_EQ(m0.units, "mG");
    ASSERT_EQ(m0.samples.size(), 2u);
    ASSERT_EQ(m1.samples.size(), 1u);
    // The logged fields less the message's offsets (12, -34, 56): no
    // COMPASS_DIA in the log, so no matrix, and no motor offsets.
    const Eigen::Vector3d ofs(12, -34, 56);
    EXPECT_EQ(m0.samples[0].b, Eigen::Vector3d(221, -37, 412) - ofs);
    EXPECT_EQ(m0.samples[0].t_s, 2.0);
    EXPECT_EQ(m0.samples[1].b, Eigen::Vector3d(223, -35, 410) - ofs);
    EXPECT_EQ(m0.samples[1].t_s, 2.1);
    EXPECT_EQ(m1.samples[0].b, Eigen::Vector3d(-150, 98, 377) - ofs);
    EXPECT_EQ(m1.samples[0].t_s, 2.00025);
    ASSERT_EQ(log.accelerometers.size(), 1u);
    EXPECT_EQ(log.accelerometers[0].name, "IMU");
    EXPECT_EQ(log.accelerometers[0].samples[0].b,
              Eigen::Vector3d(0.375, -0.5, -9.8125));
    ASSERT_EQ(log.parameters.size(), 2u);
    EXPECT_EQ(log.parameters[0],
              std::make_pair(std::string("COMPASS_OFS_X"), 12.5));
    EXPECT_EQ(log.parameters[1],
              std::make_pair(std::string("COMPASS_DEV_ID"), 97539.0));
    std::vector<std::pair<std::string, std::size_t>> messages = {
        {"IMU", 1},
        {"MAG", instance_field ? 3u : 2u},
        {"PARM", 2},
        {"XTR2", 1},
        {"XTRA", 1}};
    if (!instance_field) messages.insert(messages.begin() + 2, {"MAG2", 1});
    EXPECT_EQ(log.messages, messages);
  }
}

// The scaled characters are read back divided by their factor: an exact
// integer over 100 or 1e7, correctly rounded, is the double nearest the
// decimal written here.
TEST(DataFlashReader, ScaledFormatCharactersAreReadBackDivided) {
  struct Case {
    char format;
    std::string raw;
    double value;
  };
  const std::vector<Case> cases = {
      {'c', Le<std::int16_t>(-1234), -12.34},
      {'C', Le<std::uint16_t>(65535), 655.35},
      {'e', Le<std::int32_t>(-123456), -1234.56},
      {'E', Le<std::uint32_t>(4000000001u), 40000000.01},
      {'L', Le<std::int32_t>(-353456789), -35.3456789},
      {'d', Le(0.1), 0.1},
      {'b', Le<std::int8_t>(-7), -7.0}};
  for (const Case& c : cases) {
    DataFlashBuilder b;
    b.Fmt(64, static_cast<int>(3 + 8 + 16 + c.raw.size()), "PARM",
          std::string("QN") + c.format, "TimeUS,Name,Value");
    b.Begin(64), b.Put<std::uint64_t>(1), b.Text("COMPASS_X", 16);
    b.bytes() += c.raw;
    const FlightLog log = ReadDataFlashBytes(b.bytes());
    ASSERT_EQ(log.parameters.size(), 1u) << c.format;
    EXPECT_EQ(log.parameters[0].second, c.value) << c.format;
  }
}

TEST(DataFlashReader, CorruptLogsAreInputErrorsAtTheirByteOffset) {
  const std::string good = SyntheticDataFlash(true).bytes();
  EXPECT_THAT(DataFlashError("\xA3\x95\x81"),
              HasSubstr("bad.log: byte 0: expected a DataFlash log"));
  // FMT whose sizes do not add up; an unknown format character; labels
  // that do not match the characters.
  const auto fmt_error = [](int length, const std::string& format,
                            const std::string& labels) {
    DataFlashBuilder b;
    b.Fmt(50, length, "TEST", format, labels);
    return DataFlashError(b.bytes());
  };
  EXPECT_THAT(
      fmt_error(12, "Qf", "TimeUS,V"),
      HasSubstr("byte 89: FMT for TEST: the fields \"Qf\" take 12 bytes + 3 of "
                "header, but the length is 12"));
  EXPECT_THAT(fmt_error(15, "Qx", "TimeUS,V"),
              HasSubstr("unknown format character 'x'"));
  EXPECT_THAT(fmt_error(15, "Qf", "TimeUS"),
              HasSubstr("2 format characters \"Qf\" but 1 labels"));
  DataFlashBuilder self;
  self.Fmt(128, 90, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
  EXPECT_THAT(DataFlashError(self.bytes()),
              HasSubstr("byte 89: FMT defines itself with length 90"));
  // A message of a type no FMT defines, and bytes where a header should be.
  DataFlashBuilder u = SyntheticDataFlash(true);
  const std::size_t at = u.bytes().size();
  u.Begin(77);
  u.bytes() += std::string(20, '\x01');
  EXPECT_THAT(DataFlashError(u.bytes()),
              HasSubstr("byte " + std::to_string(at) +
                        ": message of type 77, which no FMT"));
  EXPECT_THAT(DataFlashError(good + "\x12\x34\x56\x78"),
              HasSubstr("byte " + std::to_string(good.size()) +
                        ": expected a message header"));
  // Cut inside the definitions (no data yet): an error.
  EXPECT_THAT(
      DataFlashError(good.substr(0, 89 + 40)),
      HasSubstr("byte 89: message of type 128 (89 bytes) runs past the end"));
}

TEST(DataFlashReader, CutLastMessageAndErasedTailAreWarnings) {
  const std::string good = SyntheticDataFlash(true).bytes();
  const FlightLog cut = ReadDataFlashBytes(good.substr(0, good.size() - 10));
  // The cut first, then the two MAG instances' raw-field notes.
  ASSERT_EQ(cut.warnings.size(), 3u);
  EXPECT_THAT(cut.warnings[0].message,
              HasSubstr("(type 30 at byte " + std::to_string(good.size() - 35) +
                        ") is cut short"));
  EXPECT_EQ(cut.warnings[0].code, WarningCode::kLogTruncated);
  EXPECT_EQ(cut.magnetometers[0].samples.size(), 1u);
  const FlightLog erased = ReadDataFlashBytes(good + std::string(512, '\xFF'));
  ASSERT_EQ(erased.warnings.size(), 3u);
  EXPECT_THAT(erased.warnings[0].message,
              HasSubstr("512 bytes (from byte " + std::to_string(good.size()) +
                        ") are erased flash"));
  EXPECT_EQ(erased.warnings[0].code, WarningCode::kLogTruncated);
  EXPECT_EQ(erased.magnetometers[0].samples.size(), 2u);
}

TEST(FlightLog, FormatIsToldByContentNotName) {
  const fs::path dir = testing::ScratchDir();
  const fs::path ulog = dir / "looks_like.csv", df = dir / "log.ulg",
                 csv = dir / "data.bin";
  testing::WriteText(ulog, SyntheticULog().bytes());
  testing::WriteText(df, SyntheticDataFlash(false).bytes());
  testing::WriteText(csv, "bx,by,bz\n1,2,3\n");
  EXPECT_EQ(DetectLogFormat(ulog.string()), LogFormat::kULog);
  EXPECT_EQ(DetectLogFormat(df.string()), LogFormat::kDataFlash);
  EXPECT_EQ(DetectLogFormat(csv.string()), LogFormat::kNotALog);
  EXPECT_EQ(ReadFlightLog(ulog.string()).magnetometers.size(), 3u);
  EXPECT_EQ(ReadFlightLog(df.string()).magnetometers.size(), 2u);
  EXPECT_THROW(ReadFlightLog(csv.string()), InputError);
  EXPECT_THROW(DetectLogFormat((dir / "absent").string()), InputError);
}

// The committed fuzz seeds (tests/fuzz_corpus/*.ulg, *.bin) are these
// logs; MAGCAL_WRITE_FUZZ_SEEDS=1 rewrites them.
TEST(FlightLog, FuzzSeedsAreTheSyntheticLogs) {
  const fs::path corpus = fs::path(MAGCAL_TEST_DATA_DIR) / ".." / "fuzz_corpus";
  const std::vector<std::pair<std::string, std::string>> seeds = {
      {"synthetic.ulg", SyntheticULog().bytes()},
      {"synthetic_mag_mag2.bin", SyntheticDataFlash(false).bytes()},
      {"synthetic_mag_instance.bin", SyntheticDataFlash(true).bytes()}};
  for (const auto& [name, bytes] : seeds) {
    if (std::getenv("MAGCAL_WRITE_FUZZ_SEEDS") != nullptr)
      testing::WriteText(corpus / name, bytes);
    EXPECT_EQ(testing::ReadText(corpus / name), bytes) << name;
  }
}

// The real logs ------------------------------------------------------------

std::string SharedLog(const std::string& name) {
  return testing::RealDataPath("px4-ulog-pyulog/" + name);
}

#define SKIP_IF_ABSENT(path)                                            \
  if (!fs::exists(path)) {                                              \
    GTEST_SKIP() << "shared data not found: " << (path)                 \
                 << " (set up ../shared/data, MAGCAL_SHARED_DATA_DIR)"; \
  }

double Parameter(const FlightLog& log, const std::string& name) {
  for (const auto& [n, v] : log.parameters) {
    if (n == name) return v;
  }
  ADD_FAILURE() << "no parameter " << name;
  return std::nan("");
}

// Times increase and the field's magnitude lies within [lo, hi] gauss for
// every sample.
void ExpectPlausible(const LogSeries& s, double lo, double hi) {
  for (std::size_t i = 1; i < s.samples.size(); ++i) {
    ASSERT_GT(s.samples[i].t_s, s.samples[i - 1].t_s)
        << s.name << " sample " << i;
  }
  for (const Sample& x : s.samples) {
    ASSERT_GE(x.b.norm(), lo) << s.name;
    ASSERT_LE(x.b.norm(), hi) << s.name;
  }
}

// Expected numbers: read independently with a 40-line python3 script (struct
// module, the specification's layout) that walks the messages, decodes 'P'
// (struct '<f' / '<i', so each float's exact double) and counts the 'D'
// messages of each subscription and decodes the first one; not pyulog's
// test expectations.
TEST(RealULog, AuavX21FlightHasTheFieldInSensorCombined) {
  const std::string path = SharedLog("sample.ulg");
  SKIP_IF_ABSENT(path);
  const FlightLog log = ReadFlightLog(path);
  ASSERT_EQ(log.magnetometers.size(), 1u);
  const LogSeries& m = log.magnetometers[0];
  EXPECT_EQ(m.name, "sensor_combined.magnetometer_ga");
  ASSERT_EQ(m.samples.size(), 17070u);
  EXPECT_EQ(m.samples[0].t_s, 112.614307);
  EXPECT_EQ(m.samples[0].b,
            Eigen::Vector3d(0.1216617226600647, 0.1450379192829132,
                            0.44688117504119873));
  EXPECT_EQ(m.samples.back().t_s, 181.493506);
  ExpectPlausible(m, 0.2, 0.7);
  EXPECT_EQ(Parameter(log, "CAL_MAG0_ID"), 262144);
  EXPECT_EQ(Parameter(log, "CAL_MAG0_XOFF"), 0.02824728563427925);
  EXPECT_EQ(Parameter(log, "CAL_MAG0_YOFF"), -0.2002083659172058);
  EXPECT_EQ(Parameter(log, "CAL_MAG0_ZOFF"), -0.13690485060214996);
  EXPECT_EQ(log.parameters.size(), 499u);
  ASSERT_EQ(log.accelerometers.size(), 1u);
  EXPECT_EQ(log.accelerometers[0].samples.size(), 17070u);
  const Dataset d = DatasetFromLog(log, 0);
  EXPECT_EQ(d.samples.size(), 17070u);
}

TEST(RealULog, Px4FmuV4ProWithAppendedDataReadsThrough) {
  const std::string path = SharedLog("sample_appended_multiple.ulg");
  SKIP_IF_ABSENT(path);
  const FlightLog log = ReadFlightLog(path);
  EXPECT_TRUE(log.warnings.empty()) << log.warnings.front().message;
  ASSERT_EQ(log.magnetometers.size(), 1u);
  const LogSeries& m = log.magnetometers[0];
  EXPECT_EQ(m.name, "sensor_combined.magnetometer_ga");
  ASSERT_EQ(m.samples.size(), 2373u);
  EXPECT_EQ(m.samples[0].t_s, 12.262822);
  EXPECT_EQ(m.samples.back().t_s, 21.880422);
  EXPECT_EQ(m.samples[0].b,
            Eigen::Vector3d(0.15530741214752197, -1.0815479755401611,
                            0.43016546964645386));
  // About 1.17 G: this board's readings carry a hard-iron offset of the
  // order of its CAL_MAG0_XOFF (1.15 G), so the bound is wider.
  ExpectPlausible(m, 0.2, 1.5);
  EXPECT_EQ(Parameter(log, "CAL_MAG0_ID"), 263178);
  EXPECT_EQ(Parameter(log, "CAL_MAG0_XOFF"), 1.1511715650558472);
  EXPECT_EQ(Parameter(log, "CAL_MAG0_XSCALE"), 0.8055909276008606);
  EXPECT_EQ(log.parameters.size(), 750u);
}

TEST(RealULog, CubeOrangeBenchLogHasTwoSensorMagInstances) {
  const std::string path = SharedLog("sample_log_small.ulg");
  SKIP_IF_ABSENT(path);
  const FlightLog log = ReadFlightLog(path);
  ASSERT_EQ(log.magnetometers.size(), 3u);
  for (int i = 0; i < 2; ++i) {
    const LogSeries& m = log.magnetometers[i];
    EXPECT_EQ(m.name, "sensor_mag");
    EXPECT_EQ(m.instance, i);
    EXPECT_EQ(m.samples.size(), 6u);
    ExpectPlausible(m, 0.2, 0.7);
  }
  EXPECT_EQ(log.magnetometers[0].samples[0].t_s, 21.326876);
  EXPECT_EQ(log.magnetometers[0].samples[0].b,
            Eigen::Vector3d(-0.033389125019311905, 0.12808050215244293,
                            0.5963928699493408));
  EXPECT_EQ(log.magnetometers[1].samples[0].t_s, 21.310848);
  EXPECT_EQ(log.magnetometers[1].samples.back().b,
            Eigen::Vector3d(0.4351249933242798, -0.11717604845762253,
                            -0.053323324769735336));
  EXPECT_EQ(log.magnetometers[2].name, "vehicle_magnetometer.magnetometer_ga");
  EXPECT_EQ(log.magnetometers[2].samples.size(), 319u);
  ExpectPlausible(log.magnetometers[2], 0.2, 0.7);
  // sensor_accel 0, 1, 2 (6 each; its sensor_combined has no magnetometer).
  ASSERT_EQ(log.accelerometers.size(), 4u);
  EXPECT_EQ(log.accelerometers[2].samples[0].b,
            Eigen::Vector3d(0.6771600842475891, 0.272938996553421,
                            -9.899026870727539));
  EXPECT_EQ(Parameter(log, "CAL_MAG0_ID"), 589858);
  EXPECT_EQ(Parameter(log, "CAL_MAG0_XOFF"), -0.0025363301392644644);
  EXPECT_EQ(Parameter(log, "CAL_MAG1_YOFF"), 0.5555028319358826);
  EXPECT_EQ(log.parameters.size(), 980u);
  // Its vehicle_gps_position: 32 messages on the bench.
  ASSERT_EQ(log.gps.size(), 32u);
  GeoPosition where;
  double year = 0.0;
  std::size_t fixes = 0;
  bool ellipsoid = false;
  const bool located = LogPosition(log.gps, &where, &year, &fixes, &ellipsoid);
  std::printf(
      "sample_log_small.ulg: %zu fixes, %zu 3-D; first fix type %d; "
      "at %.7f %.7f %.4f km, year %.6f\n",
      log.gps.size(), fixes, log.gps.front().fix_type, where.latitude_deg,
      where.longitude_deg, where.height_km, year);
  (void)located;
}

TEST(RealULog, LogCutAtAnyPointIsReadOrRejectedByName) {
  const std::string path = SharedLog("sample_log_small.ulg");
  SKIP_IF_ABSENT(path);
  const std::string bytes = testing::ReadText(path);
  // Cuts through the definitions (errors) and through the data (warnings).
  for (std::size_t cut : {10, 100, 5000, 300001, 600013, 900007}) {
    std::istringstream in(bytes.substr(0, cut));
    try {
      const FlightLog log = ReadULog(in, "cut.ulg");
      ASSERT_EQ(log.warnings.size(), 1u) << cut;
      EXPECT_THAT(log.warnings[0].message, HasSubstr("cut")) << cut;
    } catch (const InputError& e) {
      EXPECT_THAT(e.what(), HasSubstr("cut.ulg: byte ")) << cut;
    }
  }
}

// The program ---------------------------------------------------------------

TEST(FlightLogCli, ListPrintsSeriesAndCalMagParameters) {
  const std::string path = SharedLog("sample_log_small.ulg");
  SKIP_IF_ABSENT(path);
  const auto run = testing::RunMagcal("calibrate '" + path + "' --list");
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("ulog log"));
  EXPECT_THAT(run.out, HasSubstr("[1] sensor_mag instance 1: 6 samples"));
  EXPECT_THAT(run.out, HasSubstr("CAL_MAG0_XOFF = -0.00253633014"));
  EXPECT_THAT(run.out, HasSubstr("CAL_MAG0_ID = 589858"));
  EXPECT_THAT(run.out, HasSubstr("sensor_mag/1: 6"));
}

TEST(FlightLogCli, ListOfACsvFileSaysCsv) {
  const fs::path dir = testing::ScratchDir();
  const fs::path csv = dir / "data.csv";
  testing::WriteText(csv, "bx,by,bz\n1,2,3\n2,3,4\n");
  const auto run =
      testing::RunMagcal("calibrate '" + csv.string() + "' --list");
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("csv, free_rotation, 2 samples"));
}

TEST(FlightLogCli, CalibratesAnInstanceWithANamedStatus) {
  const std::string path = SharedLog("sample_log_small.ulg");
  SKIP_IF_ABSENT(path);
  // A bench log: the calibration may well be undetermined (status 3); the
  // JSON is written either way.
  for (int instance : {1, 2}) {
    const auto run = testing::RunMagcal("calibrate '" + path + "' --instance " +
                                        std::to_string(instance) + " --json -");
    EXPECT_TRUE(run.status == 0 || run.status == 3) << run.status << run.err;
    const nlohmann::json j = nlohmann::json::parse(run.out);
    if (run.status == 0) {
      EXPECT_TRUE(j.at("calibration").is_object()) << instance;
    } else {
      // Named: 6 samples of instance 1 are too few for the fit.
      EXPECT_TRUE(j.at("calibration").is_null()) << instance;
      EXPECT_FALSE(j.at("no_calibration_reason").get<std::string>().empty());
    }
    EXPECT_THAT(j.at("warnings").dump(), HasSubstr("fit failed")) << instance;
  }
  const auto absent =
      testing::RunMagcal("calibrate '" + path + "' --instance 7 --json -");
  EXPECT_EQ(absent.status, 1);
  EXPECT_THAT(absent.err,
              HasSubstr("no magnetometer series 7; present: 0 = sensor_mag"));
}

}  // namespace
}  // namespace magcal

namespace magcal {
namespace {

// ULogWriter's files read back by the ULog reader: every sample's time and
// field (float) exactly, the parameters, the units.
TEST(ULogWriter, WrittenLogReadsBackExactly) {
  std::ostringstream out;
  std::vector<Sample> samples;
  {
    ULogWriter w(out, {{"CAL_MAG0_XOFF", 0.125f}}, 50.0);
    for (int i = 0; i < 7; ++i) {
      Sample s;
      s.b = Eigen::Vector3d(0.25 + i * 0.015625, -0.375, 0.5 - i * 0.03125);
      if (i >= 3) s.t_s = 1.0 + 0.5 * i;  // the first three without time stamps
      samples.push_back(s);
      w.Write(s);
    }
  }
  std::istringstream in(out.str());
  const FlightLog log = ReadULog(in, "written.ulg");
  EXPECT_TRUE(log.warnings.empty());
  ASSERT_EQ(log.magnetometers.size(), 1u);
  const LogSeries& m = log.magnetometers[0];
  EXPECT_EQ(m.name, "sensor_mag");
  EXPECT_EQ(m.units, "gauss");
  ASSERT_EQ(m.samples.size(), samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) {
    EXPECT_EQ(m.samples[i].b, samples[i].b);  // binary fractions: exact in float
    // 0, 0.02, 0.04 s at 50 Hz, then the given times (us resolution).
    const double t = i < 3 ? 0.02 * static_cast<double>(i) : 1.0 + 0.5 * static_cast<double>(i);
    EXPECT_NEAR(m.samples[i].t_s, t, 1e-6);
  }
  ASSERT_EQ(log.parameters.size(), 1u);
  EXPECT_EQ(log.parameters[0].first, "CAL_MAG0_XOFF");
  EXPECT_EQ(log.parameters[0].second, 0.125);
  const Dataset d = DatasetFromLog(log, 0);
  EXPECT_EQ(d.units, FieldUnits::kGauss);
}

// With an accelerometer, both sensors at one time stamp: each reads back
// as its own series (sensor_accel, m/s^2).
TEST(ULogWriter, BothSensorsReadBackExactly) {
  std::ostringstream out;
  {
    ULogWriter w(out, {}, 100.0, true);
    for (int i = 0; i < 5; ++i) {
      Sample s;
      s.b = Eigen::Vector3d(0.25, -0.375 + i * 0.0625, 0.5);
      w.Write(s, Eigen::Vector3d(0.5 * i, -9.75, 1.125));
    }
    Sample s;
    EXPECT_THROW(w.Write(s), std::logic_error);  // both, or none
  }
  std::istringstream in(out.str());
  const FlightLog log = ReadULog(in, "both.ulg");
  ASSERT_EQ(log.magnetometers.size(), 1u);
  ASSERT_EQ(log.accelerometers.size(), 1u);
  const LogSeries& a = log.accelerometers[0];
  EXPECT_EQ(a.name, "sensor_accel");
  EXPECT_EQ(a.units, "m/s^2");
  ASSERT_EQ(a.samples.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(a.samples[i].b, Eigen::Vector3d(0.5 * i, -9.75, 1.125));
    EXPECT_EQ(a.samples[i].t_s, log.magnetometers[0].samples[i].t_s);
    EXPECT_EQ(log.magnetometers[0].samples[i].b,
              Eigen::Vector3d(0.25, -0.375 + i * 0.0625, 0.5));
  }
}

// A stream buffer over a string that cannot seek (std::streambuf's
// seekoff and seekpos fail), as a pipe.
class PipeBuffer : public std::streambuf {
 public:
  explicit PipeBuffer(std::string bytes) : bytes_(std::move(bytes)) {
    setg(bytes_.data(), bytes_.data(), bytes_.data() + bytes_.size());
  }

 private:
  std::string bytes_;
};

// The reader sizes its memory from what the stream and the log tell: the
// file's bytes from a seekable stream's size, each series from the data
// messages counted ahead. From a stream that cannot seek, or one already
// partly read, it reads the same log.
TEST(ULogReader, SeriesAreAllocatedOnceAndPipesReadTheSame) {
  std::ostringstream out;
  {
    ULogWriter w(out, {}, 50.0);
    for (int i = 0; i < 1000; ++i) {
      Sample s;
      s.b = Eigen::Vector3d(0.25 + i * 0.0009765625, -0.375, 0.5);
      w.Write(s);
    }
  }
  const std::string bytes = out.str();
  std::istringstream file(bytes);
  const FlightLog log = ReadULog(file, "written.ulg");
  ASSERT_EQ(log.magnetometers.size(), 1u);
  const std::vector<Sample>& read = log.magnetometers[0].samples;
  ASSERT_EQ(read.size(), 1000u);
  EXPECT_EQ(read.capacity(), read.size());  // counted, not grown (1024)

  PipeBuffer pipe_buffer(bytes);
  std::istream pipe(&pipe_buffer);
  const FlightLog piped = ReadULog(pipe, "pipe");
  ASSERT_EQ(piped.magnetometers.size(), 1u);
  ASSERT_EQ(piped.magnetometers[0].samples.size(), read.size());

  std::istringstream after_prefix("junk" + bytes);
  after_prefix.ignore(4);
  const FlightLog rest = ReadULog(after_prefix, "rest");
  ASSERT_EQ(rest.magnetometers.size(), 1u);
  ASSERT_EQ(rest.magnetometers[0].samples.size(), read.size());
  for (std::size_t i = 0; i < read.size(); ++i) {
    ASSERT_EQ(piped.magnetometers[0].samples[i].b, read[i].b);
    ASSERT_EQ(piped.magnetometers[0].samples[i].t_s, read[i].t_s);
    ASSERT_EQ(rest.magnetometers[0].samples[i].b, read[i].b);
  }
}

}  // namespace
}  // namespace magcal

namespace magcal {
namespace {

// --static-detect on a log with an accelerometer: the magnetometer is still
// throughout (the sensor turned about the field, which leaves it still)
// while the accelerometer moves in the middle third, so the recording holds
// two positions, not one; the field alone finds one.
TEST(ULogStaticDetect, TheLogsAccelerometerSplitsWhatTheFieldCannotSee) {
  ULogBuilder b;
  b.Message('F', "sensor_mag:uint64_t timestamp;float x;float y;float z;");
  b.Message('F', "sensor_accel:uint64_t timestamp;float x;float y;float z;");
  b.Subscribe(0, 1, "sensor_mag");
  b.Subscribe(0, 2, "sensor_accel");
  std::mt19937_64 rng(1219);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<Sample> mags;
  for (int i = 0; i < 900; ++i) {
    const std::uint64_t t_us = 1000000 + 10000 * static_cast<std::uint64_t>(i);  // 100 Hz
    Sample m;
    m.b = Eigen::Vector3d(0.2137, -0.1412, 0.4173) +
          0.0004 * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    m.t_s = 1.0 + 0.01 * i;
    mags.push_back(m);
    b.Data(1, Le(t_us) + Le(static_cast<float>(m.b(0))) + Le(static_cast<float>(m.b(1))) +
                  Le(static_cast<float>(m.b(2))));
    // Gravity: still, turning (a quarter turn about the field's direction,
    // as a smooth step), still again.
    const double phase = std::clamp((i - 300) / 300.0, 0.0, 1.0);
    const double a = 0.5 * 3.14159265358979 * (3 * phase * phase - 2 * phase * phase * phase);
    const Eigen::Vector3d g = 9.81 * Eigen::Vector3d(std::sin(a), 0.0, std::cos(a)) +
                              0.01 * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    b.Data(2, Le(t_us + 2500) + Le(static_cast<float>(g(0))) + Le(static_cast<float>(g(1))) +
                  Le(static_cast<float>(g(2))));
  }
  EXPECT_EQ(DetectStaticIntervals(mags, nullptr).intervals.size(), 1u);
  const auto dir = testing::ScratchDir();
  const auto log = dir / "turn_about_field.ulg";
  {
    std::ofstream out(log, std::ios::binary);
    out << b.bytes();
  }
  const auto run = testing::RunMagcal("calibrate '" + log.string() +
                                      "' --static-detect -q --json -");
  // Two positions determine no calibration (exit 3); the detection is in
  // the JSON all the same.
  EXPECT_EQ(run.status, 3) << run.err;
  EXPECT_THAT(run.err, HasSubstr("with the accelerometer sensor_accel instance 0"));
  const nlohmann::json j = nlohmann::json::parse(run.out);
  EXPECT_EQ(j.at("static_detect").at("intervals").get<int>(), 2);
}

}  // namespace
}  // namespace magcal

namespace magcal {
namespace {

// ArduPilot 4.1 on: MAG instance n is the compass of priority n+1
// (COMPASS_PRIO<n+1>_ID), whose calibration is, while the log runs, in the
// slot whose COMPASS_DEV_ID* holds that ID (priorities changed since the
// boot; the next boot reorders the slots by priority). Here priority 1 is
// the second slot's device: MAG instance 0 is undone with COMPASS_DIA2_*,
// and carries its ID.
TEST(DataFlashReader, MagInstancesAreCompassesByPriorityBoundToSlotsById) {
  DataFlashBuilder b;
  b.Fmt(64, 31, "PARM", "QNf", "TimeUS,Name,Value");
  DefineMag(&b, 30, "MAG", true);
  const std::pair<const char*, float> params[] = {
      {"COMPASS_DEV_ID", 97539.0f},    {"COMPASS_DEV_ID2", 131874.0f},
      {"COMPASS_PRIO1_ID", 131874.0f}, {"COMPASS_PRIO2_ID", 97539.0f},
      {"COMPASS_DIA2_X", 1.25f},       {"COMPASS_DIA2_Y", 0.75f},
      {"COMPASS_DIA2_Z", 1.125f}};
  for (const auto& [name, value] : params) {
    b.Begin(64), b.Put<std::uint64_t>(100), b.Text(name, 16), b.Put(value);
  }
  PutMag(&b, 30, 2000000, 0, 250, -150, 450);
  PutMag(&b, 30, 2000100, 1, 250, -150, 450);
  const FlightLog log = ReadDataFlashBytes(b.bytes());
  ASSERT_EQ(log.magnetometers.size(), 2u);
  EXPECT_EQ(log.magnetometers[0].device_id, 131874u);
  EXPECT_EQ(log.magnetometers[1].device_id, 97539u);
  // PutMag's offsets 12, -34, 56; no motor offsets; COMPASS_SCALE2 unset (1).
  const Eigen::Vector3d ofs(12, -34, 56);
  const Eigen::Vector3d slot1 =
      Eigen::Vector3d(250 / 1.25, -150 / 0.75, 450 / 1.125) - ofs;
  const Eigen::Vector3d slot0 = Eigen::Vector3d(250, -150, 450) - ofs;
  EXPECT_LE((log.magnetometers[0].samples[0].b - slot1).norm(), 1e-12);
  EXPECT_LE((log.magnetometers[1].samples[0].b - slot0).norm(), 1e-12);
  // Before 4.1 (no COMPASS_PRIOn_ID): instance n is slot n, COMPASS_DEV_ID
  // of that slot its ID.
  DataFlashBuilder old;
  old.Fmt(64, 31, "PARM", "QNf", "TimeUS,Name,Value");
  DefineMag(&old, 30, "MAG", true);
  old.Begin(64), old.Put<std::uint64_t>(100), old.Text("COMPASS_DEV_ID2", 16),
      old.Put(131874.0f);
  PutMag(&old, 30, 2000000, 1, 250, -150, 450);
  const FlightLog before = ReadDataFlashBytes(old.bytes());
  ASSERT_EQ(before.magnetometers.size(), 1u);
  EXPECT_EQ(before.magnetometers[0].device_id, 131874u);
  EXPECT_EQ(CompassSeries(before), std::vector<int>{0});
}

// ArduPilot logs MAG after correct_field: mag += OFS; mag *= SCALE; mag =
// D mag; + motor offsets. The reader turns it back into the raw field with
// the message's offsets and the logged COMPASS_DIA/ODI/SCALE of the
// compass (here compass 2, instance 1: COMPASS_DIA2_X, ...).
TEST(DataFlashReader, LoggedCorrectedFieldIsTurnedBackIntoTheRawField) {
  DataFlashBuilder b;
  b.Fmt(64, 31, "PARM", "QNf", "TimeUS,Name,Value");
  DefineMag(&b, 30, "MAG", true);
  const std::pair<const char*, float> params[] = {
      {"COMPASS_DIA2_X", 1.0625f}, {"COMPASS_DIA2_Y", 0.9375f}, {"COMPASS_DIA2_Z", 1.125f},
      {"COMPASS_ODI2_X", 0.03125f}, {"COMPASS_ODI2_Y", -0.0625f}, {"COMPASS_ODI2_Z", 0.015625f},
      {"COMPASS_SCALE2", 1.125f}};
  for (const auto& [name, value] : params) {
    b.Begin(64), b.Put<std::uint64_t>(100), b.Text(name, 16), b.Put(value);
  }
  Eigen::Matrix3d d;
  d << 1.0625, 0.03125, -0.0625, 0.03125, 0.9375, 0.015625, -0.0625, 0.015625, 1.125;
  const double k = 1.125;
  const Eigen::Vector3d ofs(-23, 41, -7), mot(3, -2, 5);
  const std::int16_t logged[2][3] = {{231, -118, 402}, {-305, 77, 190}};
  for (int i = 0; i < 2; ++i) {
    b.Begin(30);
    b.Put<std::uint64_t>(3000000 + 10000 * i);
    b.Put<std::uint8_t>(1);
    for (std::int16_t v : logged[i]) b.Put(v);
    for (int j = 0; j < 3; ++j) b.Put(static_cast<std::int16_t>(ofs(j)));
    for (int j = 0; j < 3; ++j) b.Put(static_cast<std::int16_t>(mot(j)));
    b.Put<std::uint8_t>(1);
    b.Put<std::uint32_t>(3000);
  }
  const FlightLog log = ReadDataFlashBytes(b.bytes());
  ASSERT_EQ(log.magnetometers.size(), 1u);
  const LogSeries& m = log.magnetometers[0];
  ASSERT_EQ(m.samples.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    const Eigen::Vector3d field(logged[i][0], logged[i][1], logged[i][2]);
    const Eigen::Vector3d raw = d.inverse() * (field - mot) / k - ofs;
    EXPECT_LE((m.samples[i].b - raw).norm(), 1e-9 * raw.norm());
    // Corrected again as correct_field does, it is the logged field.
    Eigen::Vector3d again = m.samples[i].b + ofs;
    again *= k;
    again = d * again + mot;
    EXPECT_LE((again - field).norm(), 1e-9 * field.norm());
  }
  ASSERT_FALSE(log.warnings.empty());
  EXPECT_THAT(log.warnings[0].message,
              HasSubstr("turned back into the raw sensor field"));
  EXPECT_THAT(log.warnings[0].message,
              HasSubstr("2 samples had motor compensation"));
}

}  // namespace
}  // namespace magcal

namespace magcal {
namespace {

// A series PX4 calibrated before logging says so where it is calibrated:
// vehicle_magnetometer always, sensor_combined's field as its releases did.
TEST(FlightLogSeries, CalibratedSeriesSayWhatAnExportIsRelativeTo) {
  const std::string small = testing::RealDataPath("px4-ulog-pyulog/sample_log_small.ulg");
  const std::string older = testing::RealDataPath("px4-ulog-pyulog/sample.ulg");
  if (!fs::exists(small) || !fs::exists(older)) GTEST_SKIP() << "no PX4 logs";
  const FlightLog log = ReadFlightLog(small);
  for (std::size_t i = 0; i < log.magnetometers.size(); ++i) {
    const Dataset d = DatasetFromLog(log, static_cast<int>(i));
    const bool calibrated = log.magnetometers[i].name.rfind("vehicle_magnetometer", 0) == 0;
    bool said = false;
    for (const std::string& w : magcal::testing::Messages(d.warnings))
      said = said || w.find("PX4's calibrated field") != std::string::npos;
    EXPECT_EQ(said, calibrated) << log.magnetometers[i].name;
  }
  const Dataset combined = DatasetFromLog(ReadFlightLog(older), 0);
  ASSERT_FALSE(combined.warnings.empty());
  EXPECT_THAT(combined.warnings.back().message,
              HasSubstr("sensor_combined.magnetometer_ga"));
  EXPECT_EQ(combined.warnings.back().code, WarningCode::kCalibratedInput);
}

}  // namespace
}  // namespace magcal

// The GNSS fixes -------------------------------------------------------------

namespace magcal {
namespace {

// Fixes written as PX4 logs them (int32 1e-7 deg, mm, time_utc_usec) read
// back: the angles to their 1e-7 deg step, the heights to the mm, the UTC
// time to the us (1e-6 s is 3e-14 of a year).
// Two fixes (a 3-D one, then one without a fix) and one field sample.
std::string GpsULogBytes() {
  std::ostringstream bytes;
  ULogWriter w(bytes, {}, 50.0, false, true);
  GpsFix a;
  a.t_s = 1.25;
  a.latitude_deg = -33.8567844;
  a.longitude_deg = 151.2152967;
  a.height_km = 0.0427;
  a.utc_year = DecimalYear(2026, 3, 14) + 0.3 / 365.0;
  a.fix_type = 3;
  w.WriteGps(a);
  GpsFix none = a;  // no fix yet: no time, no position
  none.t_s = 0.5;
  none.fix_type = 0;
  none.utc_year = std::nan("");
  w.WriteGps(none);
  Sample s;
  s.b = Eigen::Vector3d(0.21, -0.03, 0.44);
  s.t_s = 1.3;
  w.Write(s);
  return bytes.str();
}

TEST(ULogGps, FixesReadBackAtTheLoggedResolution) {
  std::istringstream in(GpsULogBytes());
  const FlightLog log = ReadULog(in, "gps.ulg");
  ASSERT_EQ(log.gps.size(), 2u);
  const GpsFix& f = log.gps[0];
  EXPECT_EQ(f.t_s, 1.25);
  EXPECT_NEAR(f.latitude_deg, -33.8567844, 0.5e-7);
  EXPECT_NEAR(f.longitude_deg, 151.2152967, 0.5e-7);
  EXPECT_NEAR(f.height_km, 0.0427, 0.5e-6);
  EXPECT_TRUE(f.height_above_ellipsoid);
  EXPECT_EQ(f.fix_type, 3);
  EXPECT_NEAR(f.utc_year, DecimalYear(2026, 3, 14) + 0.3 / 365.0, 1e-12);
  EXPECT_EQ(log.gps[1].fix_type, 0);
  EXPECT_TRUE(std::isnan(log.gps[1].utc_year));
  ASSERT_EQ(log.magnetometers.size(), 1u);
}

TEST(LogPosition, MedianOfTheThreeDimensionalFixesAndTheFirstTime) {
  std::vector<GpsFix> gps(5);
  const double lats[] = {10.0, 47.1, 47.3, 47.2, 80.0};
  const int types[] = {0, 3, 4, 3, 2};  // the first and last not 3-D
  for (int i = 0; i < 5; ++i) {
    gps[i].latitude_deg = lats[i];
    gps[i].longitude_deg = 8.5 + 0.01 * i;
    gps[i].height_km = 0.4 + 0.001 * i;
    gps[i].fix_type = types[i];
  }
  gps[2].utc_year = 2027.25;
  gps[3].utc_year = 2027.5;
  GeoPosition where;
  double year = 0.0;
  std::size_t fixes = 0;
  bool ellipsoid = true;
  ASSERT_TRUE(LogPosition(gps, &where, &year, &fixes, &ellipsoid));
  EXPECT_EQ(fixes, 3u);
  EXPECT_DOUBLE_EQ(where.latitude_deg, 47.2);
  EXPECT_DOUBLE_EQ(where.longitude_deg, 8.52);
  EXPECT_DOUBLE_EQ(where.height_km, 0.402);
  EXPECT_EQ(year, 2027.25);
  EXPECT_FALSE(ellipsoid);
  // Across the antimeridian the median stays on this side.
  std::vector<GpsFix> pacific(3);
  const double lons[] = {179.9, -179.9, 179.8};
  for (int i = 0; i < 3; ++i) {
    pacific[i].longitude_deg = lons[i];
    pacific[i].fix_type = 3;
  }
  ASSERT_TRUE(LogPosition(pacific, &where, &year, &fixes, &ellipsoid));
  EXPECT_NEAR(where.longitude_deg, 179.9, 1e-9);
  EXPECT_TRUE(std::isnan(year));
  // No 3-D fix: no position.
  EXPECT_FALSE(
      LogPosition({gps[0], gps[4]}, &where, &year, &fixes, &ellipsoid));
  EXPECT_EQ(fixes, 0u);
}

// ArduPilot's GPS message (the 4.x layout with the instance I): Lat, Lng
// 'L' (1e-7 deg), Alt 'e' (cm, metres above mean sea level), the GPS week
// and its milliseconds; GPS time is UTC + 18 s.
std::string GpsDataFlashBytes() {
  DataFlashBuilder b;
  b.Fmt(130, 3 + 8 + 1 + 1 + 4 + 2 + 1 + 2 + 4 + 4 + 4 + 4 * 4 + 1, "GPS",
        "QBBIHBcLLeffffB",
        "TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,Yaw,U");
  // 2026-01-01 00:00:00 UTC: Unix 1767225600 s; GPS week 2399 begins
  // 2025-12-28 (Sunday); 4 days and 18 s into it.
  const std::uint32_t gms = (4 * 86400 + 18) * 1000u;
  for (int instance : {1, 0}) {
    b.Begin(130);
    b.Put<std::uint64_t>(7000000);
    b.Put<std::uint8_t>(static_cast<std::uint8_t>(instance));
    b.Put<std::uint8_t>(3);
    b.Put<std::uint32_t>(gms);
    b.Put<std::uint16_t>(2399);
    b.Put<std::uint8_t>(14);
    b.Put<std::int16_t>(80);
    b.Put<std::int32_t>(instance == 0 ? 515007300 : 0);
    b.Put<std::int32_t>(instance == 0 ? -1246000 : 0);
    b.Put<std::int32_t>(instance == 0 ? 4512 : 0);
    for (float v : {0.1f, 12.f, 0.f, 0.f}) b.Put(v);
    b.Put<std::uint8_t>(1);
  }
  return b.bytes();
}

TEST(DataFlashGps, FixesOfTheFirstReceiverWithTheirUtcTime) {
  const FlightLog log = ReadDataFlashBytes(GpsDataFlashBytes());
  ASSERT_EQ(log.gps.size(), 1u);  // instance 1 not read
  const GpsFix& f = log.gps[0];
  EXPECT_EQ(f.t_s, 7.0);
  EXPECT_DOUBLE_EQ(f.latitude_deg, 51.50073);
  EXPECT_DOUBLE_EQ(f.longitude_deg, -0.1246);
  EXPECT_DOUBLE_EQ(f.height_km, 0.04512);
  EXPECT_FALSE(f.height_above_ellipsoid);
  EXPECT_EQ(f.fix_type, 3);
  EXPECT_NEAR(f.utc_year, 2026.0, 1e-12);
}

TEST(FlightLog, GpsFuzzSeedsAreTheSyntheticGpsLogs) {
  const fs::path corpus = fs::path(MAGCAL_TEST_DATA_DIR) / ".." / "fuzz_corpus";
  const std::vector<std::pair<std::string, std::string>> seeds = {
      {"synthetic_gps.ulg", GpsULogBytes()},
      {"synthetic_gps.bin", GpsDataFlashBytes()}};
  for (const auto& [name, bytes] : seeds) {
    if (std::getenv("MAGCAL_WRITE_FUZZ_SEEDS") != nullptr)
      testing::WriteText(corpus / name, bytes);
    EXPECT_EQ(testing::ReadText(corpus / name), bytes) << name;
  }
}

TEST(DecimalYearOfUnixTime, RoundTripsAndKnownDates) {
  EXPECT_EQ(DecimalYearOfUnixTime(1767225600.0), 2026.0);  // 2026-01-01
  // 2028-07-02 00:00 UTC is 2028.5 (a leap year: day 184 of 366).
  EXPECT_NEAR(DecimalYearOfUnixTime(1846108800.0), 2028.5, 1e-12);
  for (double y : {2025.0, 2025.123456, 2027.999, 2029.5}) {
    EXPECT_NEAR(DecimalYearOfUnixTime(UnixTimeOfDecimalYear(y)), y, 1e-12);
  }
  // A time no log holds (a hostile field's) is no date, not a cast beyond
  // the integers.
  for (double t : {HUGE_VAL, -HUGE_VAL, std::nan(""), 1e300, -4e13}) {
    EXPECT_TRUE(std::isnan(DecimalYearOfUnixTime(t))) << t;
  }
  EXPECT_TRUE(std::isnan(UnixTimeOfDecimalYear(1e300)));
}

}  // namespace
}  // namespace magcal
