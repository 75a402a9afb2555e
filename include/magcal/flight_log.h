// Flight-controller logs as input: PX4 ULog (.ulg) and ArduPilot DataFlash
// (.bin) files, read for their magnetometer and accelerometer series and
// their parameters. The format is told by the file's first bytes, never by
// its name. The readers follow the formats' own descriptions, not another
// reader's code: https://docs.px4.io/main/en/dev_log/ulog_file_format.html
// and https://ardupilot.org/dev/docs/code-overview-adding-a-new-log-message.html
// (the FMT message, AP_Logger/LogStructure.h); the series, units and
// parameters read: docs/cli.md, "Flight-controller logs". Errors: InputError
// naming the file, the byte offset and what was expected; a last message cut
// at the end of the file (a log cut at power-off), or in DataFlash a tail of
// erased flash, is a warning (FlightLog::warnings). Memory: the file's bytes
// and the series read; no allocation is sized by an unchecked length field.
#ifndef MAGCAL_FLIGHT_LOG_H_
#define MAGCAL_FLIGHT_LOG_H_

#include <cstddef>
#include <cstdint>
#include <istream>
#include <limits>
#include <ostream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "magcal/geomagnetic.h"
#include "magcal/sweep_data.h"
#include "magcal/warning.h"

namespace magcal {

enum class LogFormat {
  kNotALog,    // anything else (read as CSV)
  kULog,       // "ULog" 0x01 0x12 0x35
  kDataFlash,  // 0xA3 0x95 then 0x80 (an FMT message, the first of a log)
};
// "csv", "ulog", "dataflash".
const char* ToString(LogFormat format);

// The format of a file from its first bytes. Throws InputError (with the
// system's reason) for a file that cannot be opened.
LogFormat DetectLogFormat(const std::string& path);
// The same from the first bytes themselves (at least 7 for ULog, 3 for
// DataFlash; fewer give kNotALog).
LogFormat DetectLogFormat(std::string_view head);

// One time series of three-axis readings.
struct LogSeries {
  // Topic or message: "sensor_mag", "sensor_combined.magnetometer_ga",
  // "MAG2", "IMU".
  std::string name;
  // ULog multi_id; DataFlash the I field, or 0, 1, 2 for MAG, MAG2, MAG3.
  int instance = 0;
  std::string units;  // "gauss", "mG", "m/s^2"
  // The sensor's device ID, by which the firmware binds a calibration slot
  // to it: PX4 sensor_mag's device_id (the last nonzero logged); ArduPilot
  // the COMPASS_PRIOn_ID of MAG instance n-1 (the compass of that
  // priority), else COMPASS_DEV_ID, _ID2, _ID3 of the instance. 0: not in
  // the log (sensor_combined, vehicle_magnetometer, a log without the
  // parameters).
  std::uint32_t device_id = 0;
  // PX4 sensor_mag's is_external where logged (-1: not logged), for the
  // priority PX4 gives a new slot (75 external, 50 internal).
  int external = -1;
  // b the reading, t_s the log's time stamp in seconds (us / 1e6).
  std::vector<Sample> samples;
};

// One position fix of a GNSS receiver: PX4's vehicle_gps_position or
// sensor_gps, ArduPilot's GPS (instance 0; GPS2, or I > 0, are not read).
struct GpsFix {
  double t_s = 0.0;  // the log's time stamp
  double latitude_deg = 0.0, longitude_deg = 0.0;
  // The height (km): above the WGS84 ellipsoid where the log has it (PX4's
  // alt_ellipsoid), else above mean sea level (ArduPilot's Alt), which the
  // geoid puts within about 0.1 km of it.
  double height_km = 0.0;
  bool height_above_ellipsoid = false;
  // The fix's UTC time as a decimal year; NaN where the log gives none
  // (PX4's time_utc_usec 0, ArduPilot's GPS week 0).
  double utc_year = std::numeric_limits<double>::quiet_NaN();
  // 0-1 no fix, 2 a 2-D fix, 3 a 3-D fix, above: better (both firmwares).
  int fix_type = 0;
};

// One reading of the battery's current: PX4's battery_status current_a
// (instance 0; -1, PX4's "not measured", is left out), ArduPilot's BAT
// Curr (instance 0: its Inst or I column 0, or none). The current the
// firmwares' current-based compass compensation takes (PX4
// CAL_MAG_COMP_TYP 2, ArduPilot COMPASS_MOTCT 2).
struct BatteryReading {
  double t_s = 0.0;        // the log's time stamp
  double current_a = 0.0;  // A
};

struct FlightLog {
  LogFormat format = LogFormat::kNotALog;
  std::string source;  // the name given (the path)
  // Raw sensors first (ULog: sensor_mag by instance, then sensor_combined,
  // then vehicle_magnetometer; DataFlash: by instance). The index in this
  // list is what DatasetFromLog and the program's --instance take.
  std::vector<LogSeries> magnetometers;
  std::vector<LogSeries> accelerometers;
  // The GNSS fixes, in file order (every fix type; LogPosition picks).
  std::vector<GpsFix> gps;
  // The battery's current, in file order.
  std::vector<BatteryReading> battery;
  // Parameter name and value, in file order.
  std::vector<std::pair<std::string, double>> parameters;
  // Every topic (ULog, "name" or "name/instance" for instance > 0) or
  // message type (DataFlash) with its number of data messages, sorted by
  // name.
  std::vector<std::pair<std::string, std::size_t>> messages;
  std::vector<Warning> warnings;
};

// The value of parameter `name` last stored in `parameters` (a log's,
// FlightLog::parameters, in file order); NaN where it is not there.
double LastParameter(
    const std::vector<std::pair<std::string, double>>& parameters,
    const std::string& name);

// Reads a ULog or DataFlash file (DetectLogFormat decides). Throws
// InputError for a file that cannot be read or is neither (kNotALog), and as
// said at the top of this header.
FlightLog ReadFlightLog(const std::string& path);
// The readers of one format from a stream; `name` is used in messages and
// as FlightLog::source.
FlightLog ReadULog(std::istream& in, const std::string& name);
FlightLog ReadDataFlash(std::istream& in, const std::string& name);

// Where and when a log was recorded, from its GNSS fixes of a 3-D fix or
// better: the median latitude, longitude and height of those fixes and the
// UTC time of the first that has one (NaN where none has). False, with
// *fixes 0, where the log has no such fix. *fixes: how many were used.
bool LogPosition(const std::vector<GpsFix>& gps, GeoPosition* where,
                 double* utc_year, std::size_t* fixes,
                 bool* height_above_ellipsoid);

// The series of `log` that are its compasses, the sensors as read (PX4
// sensor_mag by instance; ArduPilot MAG, MAG2, MAG3 or MAG by its I field),
// by their index in log.magnetometers; where a log has none of those, its
// first series (sensor_combined's field, vehicle_magnetometer: one sensor
// as the firmware chose it); empty for a log without series.
std::vector<int> CompassSeries(const FlightLog& log);

// A free-rotation Dataset (DataKind::kFreeRotation; samples with t_s, source
// "FILE (SERIES instance N)") of log.magnetometers[index]; the log's
// warnings are carried over. Throws InputError naming the series present
// when there is no such index or the series has no samples.
Dataset DatasetFromLog(const FlightLog& log, int index);

// A minimal PX4 ULog written as the specification lays it out (the header,
// the flag bits, the format "sensor_mag:uint64_t timestamp;float x;float
// y;float z;", one subscription, float parameters, then one data message per
// sample), for simulated recordings in the form a flight controller logs
// them (magcal simulate --ulog) and for tests. The samples are in gauss;
// a sample without a time stamp gets the previous one plus 1 / rate. With
// an accelerometer, also the format "sensor_accel:uint64_t timestamp;float
// x;float y;float z;" (m/s^2) and its subscription, and each Write takes
// both sensors' readings, logged at one time stamp.
class ULogWriter {
 public:
  // Writes the header, the definitions and the parameters. `out` must
  // outlive the writer.
  // With `mag_device_ids` (1-4 of them), sensor_mag has the layout
  // "sensor_mag:uint64_t timestamp;uint32_t device_id;float x;float y;float
  // z;" and one subscription per ID (multi_id 0, 1, ...), each logged with
  // its ID; without, the layout above, one series without an ID.
  ULogWriter(std::ostream& out,
             const std::vector<std::pair<std::string, float>>& parameters = {},
             double rate_hz = 100.0, bool with_accelerometer = false,
             bool with_gps = false,
             const std::vector<std::uint32_t>& mag_device_ids = {},
             bool with_battery = false);
  // The magnetometer's sample (a writer without an accelerometer).
  void Write(const Sample& sample);
  // Both sensors' readings at the sample's time (a writer with an
  // accelerometer).
  void Write(const Sample& sample, const Eigen::Vector3d& accel_ms2);
  // A GNSS fix of a writer made `with_gps`: "vehicle_gps_position:uint64_t
  // timestamp;uint64_t time_utc_usec;int32_t lat;int32_t lon;int32_t
  // alt;int32_t alt_ellipsoid;uint8_t fix_type;" (lat and lon in 1e-7 deg,
  // the heights in mm, as PX4 logs them) at the log time t_s; fix.utc_year
  // NaN writes time_utc_usec 0 (no time).
  void WriteGps(const GpsFix& fix);
  // Magnetometer `index` > 0 of a writer made with several device IDs, at
  // the time of the last Write (the sample's own t_s is not used).
  void WriteMagnetometer(int index, const Eigen::Vector3d& b);
  // The battery's current (A) of a writer made `with_battery`:
  // "battery_status:uint64_t timestamp;float current_a;" at the time of the
  // last Write.
  void WriteBattery(double current_a);

 private:
  // The next time stamp (us) for a sample at t_s.
  std::uint64_t NextTimeUs(double t_s);
  void Data(std::uint16_t msg_id, std::uint64_t us, const Eigen::Vector3d& v);
  // A sensor_mag sample of magnetometer `index`.
  void Mag(int index, std::uint64_t us, const Eigen::Vector3d& b);
  void Message(char type, const std::string& body);
  std::ostream& out_;
  double dt_s_;
  double last_t_s_ = 0.0;
  bool first_ = true;
  bool with_accelerometer_ = false;
  bool with_gps_ = false;
  bool with_battery_ = false;
  std::vector<std::uint32_t> mag_ids_;
  std::uint64_t last_us_ = 0;
};

// A minimal ArduPilot DataFlash log as ArduPilot 4.1 on lays it out, for
// simulated recordings (magcal simulate --dataflash) and tests: the FMT
// messages (FMT itself; PARM "QNf" TimeUS,Name,Value; MAG "QBhhhhhhhhhBI"
// TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOX,MOY,MOZ,Health,S, the field in
// int16 milligauss; IMU "QBffffff" TimeUS,I,GyrX..GyrZ,AccX..AccZ; with GPS,
// GPS "QBBIHBLLe" TimeUS,I,Status,GMS,GWk, NSats,Lat,Lng,Alt, Lat and Lng in
// 1e-7 deg, Alt in cm), the parameters, then the messages. The field is logged
// with offsets and motor offsets 0 and no COMPASS_DIA parameters, so
// ArduPilot's correction is the identity and the reader's raw field is what was
// written, rounded to 1 mG (ArduPilot truncates, (int16_t)field, a bias of up
// to 1 mG towards zero that this writer leaves out).
class DataFlashWriter {
 public:
  DataFlashWriter(
      std::ostream& out,
      const std::vector<std::pair<std::string, float>>& parameters = {},
      double rate_hz = 100.0, bool with_gps = false);
  // Compass `instance` (MAG's I, 0-2): instance 0 one sample interval after
  // the last (the first at 0), the others at instance 0's time. Throws
  // std::invalid_argument for a reading beyond int16 milligauss.
  void WriteMag(int instance, const Eigen::Vector3d& b_mg);
  // A GNSS fix (GPS instance 0) at the log time t_s: GWk and GMS from
  // fix.utc_year (GPS time, UTC + 18 s), 0 where it is NaN.
  void WriteGps(const GpsFix& fix);
  // The accelerometer (IMU instance 0, "QBffffff" TimeUS,I,GyrX,GyrY,GyrZ,
  // AccX,AccY,AccZ, the rates 0) at MAG instance 0's last time, m/s^2.
  void WriteImu(const Eigen::Vector3d& accel_ms2);
  // The battery's current (BAT instance 0, "QBff" TimeUS,Inst,Volt,Curr,
  // the voltage 0) at MAG instance 0's last time, A.
  void WriteBattery(double current_a);

 private:
  void Message(int type, const std::string& payload);
  std::ostream& out_;
  double dt_s_;
  double t_s_ = 0.0;
  bool first_ = true;
  bool with_gps_ = false;
};

}  // namespace magcal

#endif  // MAGCAL_FLIGHT_LOG_H_
