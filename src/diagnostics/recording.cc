// Rest and motion along a recording, and the mixed-recording test.
#include "magcal/recording.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "magcal/units.h"

namespace magcal {
namespace {

// The per-channel white noise of one sample from consecutive differences
// (see RecordingStructure::sample_noise).
Eigen::Vector3d SampleNoise(const std::vector<Eigen::Vector3d>& samples) {
  Eigen::Vector3d noise;
  std::vector<double> d(samples.size() - 1);
  for (int j = 0; j < 3; ++j) {
    double sum = 0.0;
    for (std::size_t i = 0; i + 1 < samples.size(); ++i) {
      d[i] = std::abs(samples[i + 1](j) - samples[i](j));
      sum += d[i];
    }
    auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
    std::nth_element(d.begin(), mid, d.end());
    noise(j) = *mid > 0.0 ? *mid / 0.954 : sum / static_cast<double>(d.size()) * std::sqrt(kPi) / 2.0;
  }
  return noise;
}

// Whether each window of options.window samples is at rest.
std::vector<bool> WindowsAtRest(const std::vector<Eigen::Vector3d>& samples,
                                const Eigen::Vector3d& noise, const RecordingOptions& options) {
  const int w = options.window;
  const int windows = static_cast<int>(samples.size()) / w;
  std::vector<bool> rest(static_cast<std::size_t>(windows));
  for (int k = 0; k < windows; ++k) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int i = k * w; i < (k + 1) * w; ++i) mean += samples[static_cast<std::size_t>(i)];
    mean /= w;
    Eigen::Vector3d ss = Eigen::Vector3d::Zero();
    for (int i = k * w; i < (k + 1) * w; ++i) {
      ss += (samples[static_cast<std::size_t>(i)] - mean).cwiseAbs2();
    }
    const Eigen::Vector3d sd = (ss / (w - 1)).cwiseSqrt();
    rest[static_cast<std::size_t>(k)] = (sd.array() <= options.rest_threshold * noise.array()).all();
  }
  return rest;
}

// The runs of windows at rest long enough to be static positions, each
// numbered by the distinct position it is (calibrated mean directions
// closer than min_position_separation_deg are one position).
std::vector<RestSegment> StaticPositions(const std::vector<Eigen::Vector3d>& samples,
                                         const std::vector<bool>& rest,
                                         const Calibration& calibration,
                                         const RecordingOptions& options, int* distinct) {
  const int w = options.window;
  const double min_samples = std::max(2.0 * w, options.min_position_fraction *
                                                   static_cast<double>(samples.size()));
  std::vector<RestSegment> segments;
  std::vector<Eigen::Vector3d> directions;  // of each distinct position
  const double cos_min = std::cos(options.min_position_separation_deg * kDegToRad);
  const int windows = static_cast<int>(rest.size());
  for (int k = 0; k < windows;) {
    if (!rest[static_cast<std::size_t>(k)]) {
      ++k;
      continue;
    }
    int e = k;
    while (e < windows && rest[static_cast<std::size_t>(e)]) ++e;
    RestSegment s;
    s.begin = k * w;
    s.end = e * w;
    k = e;
    if (s.end - s.begin < min_samples) continue;
    for (int i = s.begin; i < s.end; ++i) s.mean += samples[static_cast<std::size_t>(i)];
    s.mean /= s.end - s.begin;
    const Eigen::Vector3d u = calibration.Apply(s.mean).normalized();
    s.position = static_cast<int>(directions.size());
    for (std::size_t p = 0; p < directions.size(); ++p) {
      if (u.dot(directions[p]) > cos_min) {
        s.position = static_cast<int>(p);
        break;
      }
    }
    if (s.position == static_cast<int>(directions.size())) directions.push_back(u);
    segments.push_back(s);
  }
  *distinct = static_cast<int>(directions.size());
  return segments;
}

// RMS of the calibrated norm's residual about its mean over the windows at
// rest (rest = true) or in motion.
double ResidualRms(const std::vector<double>& residual, const std::vector<bool>& rest, int w,
                   bool at_rest) {
  double ss = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < rest.size(); ++k) {
    if (rest[k] != at_rest) continue;
    for (std::size_t i = k * static_cast<std::size_t>(w); i < (k + 1) * static_cast<std::size_t>(w); ++i) {
      ss += residual[i] * residual[i];
      ++n;
    }
  }
  return n > 0 ? std::sqrt(ss / n) : std::numeric_limits<double>::quiet_NaN();
}

std::string MixedMessage(const RecordingStructure& r) {
  char buf[768];
  std::snprintf(buf, sizeof buf,
                "a mixed recording: %d distinct static positions (%.0f %% of the samples at "
                "rest) and motion (%.0f %%), and the calibrated norm's residual while moving "
                "is %.1f times that at rest (RMS %.3g against %.3g). Static positions and "
                "turns (or motion that disturbs the readings, such as an accelerometer's own "
                "acceleration) do not belong in one norm fit: split the recording and "
                "calibrate its parts separately, or calibrate the static positions alone",
                r.distinct_positions, 100.0 * r.rest_fraction, 100.0 * r.moving_fraction,
                r.residual_ratio, r.residual_rms_moving, r.residual_rms_rest);
  return buf;
}

}  // namespace

RecordingStructure AnalyzeRecording(const std::vector<Eigen::Vector3d>& samples,
                                    const Calibration& calibration,
                                    const RecordingOptions& options) {
  RecordingStructure r;
  r.samples = static_cast<int>(samples.size());
  const int w = std::max(options.window, 2);
  if (r.samples < 10 * w || !calibration.matrix.allFinite() || !calibration.offset.allFinite()) {
    return r;
  }
  RecordingOptions o = options;
  o.window = w;
  r.analyzed = true;
  r.sample_noise = SampleNoise(samples);
  const std::vector<bool> rest = WindowsAtRest(samples, r.sample_noise, o);
  const double windowed = static_cast<double>(rest.size()) * w;
  const auto at_rest = std::count(rest.begin(), rest.end(), true);
  r.rest_fraction = static_cast<double>(at_rest) * w / windowed;
  r.moving_fraction = 1.0 - r.rest_fraction;
  r.positions = StaticPositions(samples, rest, calibration, o, &r.distinct_positions);

  std::vector<double> residual(samples.size());
  double mean_norm = 0.0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    residual[i] = calibration.Apply(samples[i]).norm();
    mean_norm += residual[i];
  }
  mean_norm /= static_cast<double>(samples.size());
  for (double& x : residual) x -= mean_norm;
  r.residual_rms_rest = ResidualRms(residual, rest, w, true);
  r.residual_rms_moving = ResidualRms(residual, rest, w, false);
  r.residual_ratio = r.residual_rms_rest > 0.0 ? r.residual_rms_moving / r.residual_rms_rest
                                               : std::numeric_limits<double>::quiet_NaN();
  r.mixed = r.distinct_positions >= o.min_positions && r.moving_fraction >= o.min_moving_fraction &&
            r.residual_ratio >= o.max_residual_ratio;
  if (r.mixed) r.message = MixedMessage(r);
  return r;
}

}  // namespace magcal
