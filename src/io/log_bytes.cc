// The shared part of the two log readers (log_bytes.h): reading every
// byte of a stream, errors at a byte offset, the series collector and the
// LogBytes base.
#include "io/log_bytes.h"

#include <cmath>
#include <exception>
#include <utility>

#include "magcal/error.h"

namespace magcal::internal {

std::string ReadAllBytes(std::istream& in, const std::string& name) {
  // Blocks straight from the stream's buffer (no per-character iterator).
  std::string bytes;
  std::vector<char> block(std::size_t{1} << 16);
  try {
    std::streambuf* buffer = in.rdbuf();
    // A file or string stream tells its size: the bytes are held once,
    // without the copies and the twice-touched memory of a growing string.
    // A pipe does not (-1), and the string grows.
    if (buffer != nullptr) {
      const auto here = buffer->pubseekoff(0, std::ios::cur, std::ios::in);
      if (here != std::streampos(-1)) {
        const auto end = buffer->pubseekoff(0, std::ios::end, std::ios::in);
        buffer->pubseekpos(here, std::ios::in);
        if (end != std::streampos(-1) && end > here) {
          bytes.reserve(static_cast<std::size_t>(end - here));
        }
      }
    }
    while (buffer != nullptr) {
      const std::streamsize got =
          buffer->sgetn(block.data(), static_cast<std::streamsize>(block.size()));
      if (got <= 0) break;
      bytes.append(block.data(), static_cast<std::size_t>(got));
    }
  } catch (const std::exception& e) {
    throw InputError(name, 0, 0,
                     "read failed after " + std::to_string(bytes.size()) +
                         " bytes: " + e.what());
  }
  return bytes;
}

void ThrowAtByte(const std::string& name, std::size_t offset,
                 const std::string& what) {
  throw InputError(name, 0, 0, "byte " + std::to_string(offset) + ": " + what);
}

LogSeries* SeriesCollector::Get(int rank, const std::string& name, int instance,
                                const std::string& units) {
  LogSeries& s = series_[{rank, name, instance}];
  if (s.name.empty()) {
    s.name = name;
    s.instance = instance;
    s.units = units;
  }
  return &s;
}

void SeriesCollector::Add(LogSeries* s, double t_s, double x, double y,
                          double z) {
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z) ||
      !std::isfinite(t_s)) {
    ++non_finite_;
    return;
  }
  Sample sample;
  sample.b = Eigen::Vector3d(x, y, z);
  sample.t_s = t_s;
  s->samples.push_back(sample);
}

std::vector<LogSeries> SeriesCollector::Take(std::vector<Warning>* warnings) {
  std::vector<LogSeries> out;
  // A topic subscribed but never logged is no series.
  for (auto& [key, s] : series_) {
    if (!s.samples.empty()) out.push_back(std::move(s));
  }
  series_.clear();
  if (non_finite_ > 0) {
    warnings->push_back(
        {WarningCode::kSamplesDropped,
         std::to_string(non_finite_) +
             " samples with a non-finite value or time skipped"});
    non_finite_ = 0;
  }
  return out;
}

LogBytes::LogBytes(std::string bytes, std::string name, LogFormat format)
    : bytes_(std::move(bytes)), name_(std::move(name)) {
  data_ = reinterpret_cast<const unsigned char*>(bytes_.data());
  log_.format = format;
  log_.source = name_;
}

void LogBytes::CutShort(std::size_t at, const std::string& failure,
                        const std::string& warning) {
  if (data_messages_ == 0) Fail(at, failure);
  log_.warnings.push_back({WarningCode::kLogTruncated, warning});
}

FlightLog LogBytes::Finish(const std::map<std::string, std::size_t>& counts) {
  log_.magnetometers = mags_.Take(&log_.warnings);
  log_.accelerometers = accels_.Take(&log_.warnings);
  for (const auto& [name, count] : counts)
    log_.messages.push_back({name, count});
  return std::move(log_);
}

}  // namespace magcal::internal
