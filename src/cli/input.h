// The program's input file: a CSV file or a flight-controller log (PX4
// ULog, ArduPilot DataFlash; magcal/flight_log.h), told apart by its first
// bytes.
#ifndef MAGCAL_CLI_INPUT_H_
#define MAGCAL_CLI_INPUT_H_

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "magcal/csv.h"
#include "magcal/flight_log.h"

namespace magcal::cli {

// A log: the free-rotation Dataset of its magnetometer series `instance`
// (the index --list shows; DatasetFromLog), the CSV options unused. Else
// ReadCsv(path, read). Throws InputError.
Dataset ReadInput(const std::string& path, const ReadOptions& read,
                  int instance);
// What a log holds beside the series read: its GNSS fixes and its
// magnetometer series by --list's index ("sensor_mag instance 0"). Empty
// for a CSV file.
struct LogContents {
  LogFormat format = LogFormat::kNotALog;
  std::vector<GpsFix> gps;
  std::vector<BatteryReading> battery;  // the battery's current
  std::vector<std::string> magnetometers;
  // Per magnetometer series, by --list's index: LogSeries::device_id,
  // instance and external.
  std::vector<std::uint32_t> device_ids;
  std::vector<int> instances;
  std::vector<int> external;
  // The compasses (CompassSeries) and the log's parameters.
  std::vector<int> compasses;
  std::vector<std::pair<std::string, double>> parameters;
  // The accelerometer series (FlightLog::accelerometers), for AccelerometerAt.
  std::vector<LogSeries> accelerometers;
};
// The same, and what the log holds into *contents.
Dataset ReadInput(const std::string& path, const ReadOptions& read,
                  int instance, LogContents* contents);
// Which of a log's magnetometer series to read: one by its index, or every
// compass (CompassSeries); by default every compass where the log has
// more than one, else series 0.
struct InstanceChoice {
  int index = 0;
  bool all = false;    // --instance all
  bool given = false;  // --instance N or all was given
};
// The datasets the choice names, in CompassSeries order for several, and
// the log into *contents (as ReadInput); *indices gets each dataset's series
// index. A CSV file: its one dataset (index 0). Throws InputError.
std::vector<Dataset> ReadInputs(const std::string& path,
                                const ReadOptions& read,
                                const InstanceChoice& choice,
                                LogContents* contents,
                                std::vector<int>* indices);
// "NAME instance N" of a series.
std::string SeriesLabel(const LogSeries& series);
// The note on a log of several magnetometer series: which one --instance
// chose and what the others are; "" for one series or none.
std::string OtherSeriesNote(const std::vector<std::string>& magnetometers,
                            int chosen);

// Throws InputError where --units (read.units) names other units than the
// log's magnetometer series `data` has.
void CheckLogUnits(const std::string& path, const Dataset& data,
                   const ReadOptions& read);

// What --list prints: the format and, for a log, each magnetometer and
// accelerometer series (index, name, instance, samples, rate, units), the
// topics or messages with their counts, and the magnetometer calibration
// parameters (CAL_MAG*, COMPASS_*). For a CSV file, the samples read.
// Throws InputError.
std::string ListInput(const std::string& path, const ReadOptions& read);

// A log's accelerometer at the times of `data`'s samples (the log's
// magnetometer series read by ReadInput), for --static-detect and the
// mounting check: of `accelerometers` (LogContents::accelerometers) the
// series with the most samples, each magnetometer sample paired with the
// nearest accelerometer sample in time; *name gets the series' name. Empty
// for none (a CSV file), or samples without time stamps or outside the
// accelerometer's time span (by more than one of its intervals).
std::vector<Eigen::Vector3d> AccelerometerAt(
    const std::vector<LogSeries>& accelerometers, const Dataset& data,
    std::string* name);
// The same from the log itself.
std::vector<Eigen::Vector3d> AccelerometerAt(const FlightLog& log,
                                             const Dataset& data,
                                             std::string* name);
// The readings of `series` at the times of `data`'s samples, each the
// nearest in time; empty where a sample has no time stamp or lies outside
// the series' span by more than one of its intervals.
std::vector<Eigen::Vector3d> SeriesAt(const LogSeries& series,
                                      const Dataset& data);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_INPUT_H_
