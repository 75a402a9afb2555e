// The program's input: CSV or a flight-controller log, and its listing.
#include "cli/input.h"

#include "magcal/error.h"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace magcal::cli {
namespace {

// "%.*g" of a double.
std::string Number(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

// Mean rate of a series, (N - 1) / (t_N - t_1), Hz; "-" when not defined.
std::string Rate(const LogSeries& s) {
  if (s.samples.size() < 2) return "-";
  const double span = s.samples.back().t_s - s.samples.front().t_s;
  if (!(span > 0.0)) return "-";
  return Number(static_cast<double>(s.samples.size() - 1) / span, 4) + " Hz";
}

void ListSeries(std::ostringstream& out, const char* what,
                const std::vector<LogSeries>& series) {
  out << what << ":";
  if (series.empty()) out << " none";
  out << "\n";
  for (std::size_t i = 0; i < series.size(); ++i) {
    const LogSeries& s = series[i];
    out << "  [" << i << "] " << s.name << " instance " << s.instance << ": "
        << s.samples.size() << " samples, " << Rate(s) << ", " << s.units
        << "\n";
  }
}

bool IsMagParameter(const std::string& name) {
  return name.rfind("CAL_MAG", 0) == 0 || name.rfind("COMPASS_", 0) == 0;
}

}  // namespace

Dataset ReadInput(const std::string& path, const ReadOptions& read,
                  int instance) {
  return ReadInput(path, read, instance, nullptr);
}

namespace {

// What `log` holds beside its series' samples.
LogContents ContentsOf(FlightLog* log) {
  LogContents c;
  c.format = log->format;
  c.gps = std::move(log->gps);
  c.battery = std::move(log->battery);
  for (const LogSeries& s : log->magnetometers) {
    c.magnetometers.push_back(SeriesLabel(s));
    c.device_ids.push_back(s.device_id);
    c.instances.push_back(s.instance);
    c.external.push_back(s.external);
  }
  c.compasses = CompassSeries(*log);
  c.parameters = std::move(log->parameters);
  c.accelerometers = std::move(log->accelerometers);
  return c;
}

}  // namespace

Dataset ReadInput(const std::string& path, const ReadOptions& read,
                  int instance, LogContents* contents) {
  InstanceChoice choice;
  choice.index = instance;
  choice.given = true;
  std::vector<int> indices;
  std::vector<Dataset> data =
      ReadInputs(path, read, choice, contents, &indices);
  return std::move(data.front());
}

std::vector<Dataset> ReadInputs(const std::string& path,
                                const ReadOptions& read,
                                const InstanceChoice& choice,
                                LogContents* contents,
                                std::vector<int>* indices) {
  if (contents != nullptr) *contents = LogContents();
  indices->clear();
  std::vector<Dataset> out;
  if (DetectLogFormat(path) == LogFormat::kNotALog) {
    out.push_back(ReadCsv(path, read));
    indices->push_back(0);
    return out;
  }
  FlightLog log = ReadFlightLog(path);
  const std::vector<int> compasses = CompassSeries(log);
  if (choice.all || (!choice.given && compasses.size() > 1)) {
    *indices = compasses;
  } else {
    indices->push_back(choice.index);
  }
  if (indices->empty()) indices->push_back(0);  // DatasetFromLog says why
  for (int index : *indices) {
    out.push_back(DatasetFromLog(log, index));
    CheckLogUnits(path, out.back(), read);
  }
  if (contents != nullptr) *contents = ContentsOf(&log);
  return out;
}

std::string SeriesLabel(const LogSeries& series) {
  return series.name + " instance " + std::to_string(series.instance);
}

std::string OtherSeriesNote(const std::vector<std::string>& magnetometers,
                            int chosen) {
  if (magnetometers.size() < 2) return "";
  std::string others;
  for (std::size_t i = 0; i < magnetometers.size(); ++i) {
    if (static_cast<int>(i) == chosen) continue;
    others += (others.empty() ? "" : ", ") + std::to_string(i) + " " +
              magnetometers[i];
  }
  return "log: " + std::to_string(magnetometers.size()) +
         " magnetometer series; this is --instance " + std::to_string(chosen) +
         " (" + magnetometers[static_cast<std::size_t>(chosen)] +
         "); the others: " + others + " (--instance N calibrates another)";
}

void CheckLogUnits(const std::string& path, const Dataset& data,
                   const ReadOptions& read) {
  if (read.units != FieldUnits::kRaw && data.units != read.units) {
    throw InputError(path, 0, 0,
                     std::string("the log's magnetometer is in ") + ToString(data.units) +
                         ", not " + ToString(read.units) + " (--units)");
  }
}

std::string ListInput(const std::string& path, const ReadOptions& read) {
  std::ostringstream out;
  if (DetectLogFormat(path) == LogFormat::kNotALog) {
    const Dataset data = ReadCsv(path, read);
    out << path << ": csv, " << ToString(data.kind) << ", "
        << data.SampleCount() << " samples\n";
    return out.str();
  }
  const FlightLog log = ReadFlightLog(path);
  out << path << ": " << ToString(log.format) << " log\n";
  ListSeries(out, "magnetometers (--instance N)", log.magnetometers);
  ListSeries(out, "accelerometers", log.accelerometers);
  if (!log.battery.empty()) {
    out << "battery current: " << log.battery.size() << " readings\n";
  }
  out << "magnetometer calibration parameters:";
  std::size_t listed = 0;
  for (const auto& [name, value] : log.parameters) {
    if (!IsMagParameter(name)) continue;
    out << (listed++ == 0 ? "\n" : "") << "  " << name << " = "
        << Number(value, 9) << "\n";
  }
  if (listed == 0) out << " none\n";
  out << (log.format == LogFormat::kULog ? "topics" : "messages") << " ("
      << log.messages.size() << "):\n";
  for (const auto& [name, count] : log.messages) {
    out << "  " << name << ": " << count << "\n";
  }
  for (const Warning& w : log.warnings) out << "warning: " << w.message << "\n";
  return out.str();
}

std::vector<Eigen::Vector3d> AccelerometerAt(
    const std::vector<LogSeries>& accelerometers, const Dataset& data,
    std::string* name) {
  if (data.samples.empty()) return {};
  const LogSeries* best = nullptr;
  for (const LogSeries& a : accelerometers) {
    if (best == nullptr || a.samples.size() > best->samples.size()) best = &a;
  }
  if (best == nullptr) return {};
  std::vector<Eigen::Vector3d> out = SeriesAt(*best, data);
  if (!out.empty())
    *name = best->name + " instance " + std::to_string(best->instance);
  return out;
}

std::vector<Eigen::Vector3d> AccelerometerAt(const FlightLog& log,
                                             const Dataset& data,
                                             std::string* name) {
  return AccelerometerAt(log.accelerometers, data, name);
}

std::vector<Eigen::Vector3d> SeriesAt(const LogSeries& series,
                                      const Dataset& data) {
  if (series.samples.size() < 2 || data.samples.empty()) return {};
  const std::vector<Sample>& acc = series.samples;
  const double slack = (acc.back().t_s - acc.front().t_s) / static_cast<double>(acc.size() - 1);
  std::vector<Eigen::Vector3d> out;
  out.reserve(data.samples.size());
  std::size_t j = 0;
  for (const Sample& s : data.samples) {
    if (!std::isfinite(s.t_s) || s.t_s < acc.front().t_s - slack ||
        s.t_s > acc.back().t_s + slack) {
      return {};
    }
    // Both series increase in time: the nearest moves forward only.
    while (j + 1 < acc.size() && std::abs(acc[j + 1].t_s - s.t_s) <= std::abs(acc[j].t_s - s.t_s)) {
      ++j;
    }
    out.push_back(acc[j].b);
  }
  return out;
}

}  // namespace magcal::cli
