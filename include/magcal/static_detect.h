// Hand-held multi-position static tests: the paper's method without a
// turntable. The sensor is held still in many orientations and moved by hand
// between them; the static intervals of the recording are found from the
// moving variance of the readings (and of an accelerometer where one was
// recorded with them), and each becomes one position, its mean fitted with
// its standard error as a turntable step's is (Dataset steps of sweep kNone:
// StaticDataset).
#ifndef MAGCAL_STATIC_DETECT_H_
#define MAGCAL_STATIC_DETECT_H_

#include <string>
#include <vector>

#include <Eigen/Core>

#include "magcal/sweep_data.h"

namespace magcal {

struct StaticDetectOptions {
  // Samples in the moving window: 1 s at 100 Hz, short against a hand's
  // pause of a few seconds. The window's variance, summed over the three
  // channels, has 3 (window - 1) degrees of freedom: its relative scatter in
  // a still sensor with white noise is sqrt(2 / 297) = 8 %.
  int window = 100;
  // The quiet level: the mean window variance of the first init_samples
  // samples, when positive (a recording that starts with the sensor at rest,
  // as imu_tk's calibration does); otherwise the quiet_quantile quantile of
  // all window variances. A hand-held test is still most of the time, so
  // that its 10 % quantile is a still window's variance: for white noise
  // 1 - 1.28 * 8 % = 0.9 of the still mean (0.87 on imu_tk's Xsens record,
  // whose noise is not quite white).
  int init_samples = 0;
  double quiet_quantile = 0.1;
  // A window is still when its variance is below threshold_factor times the
  // quiet level (for the field and, where given, the accelerometer, each
  // against its own). 6 is about 5.4 times the still mean, 50 of the still
  // variance's standard deviations above it, so noise alone never crosses
  // it; on imu_tk's Xsens record every factor from 3 to 20 finds the same
  // 38 intervals with this window, and 6 lies near the geometric middle of
  // that range (tests/test_static_detect.cc).
  double threshold_factor = 6.0;
  // The ends of each still run are trimmed, sample by sample from the
  // outside in, while a sample lies farther from the run's core (the run
  // without half a window at each end) than edge_chi2 in the core's own
  // noise (sum over channels of ((b_j - mean_j) / sd_j)^2). A window whose
  // variance passes the threshold may hold the slow start of a move (a
  // smooth move deviates by the square of the time into it); the trim
  // removes its samples down to those within the noise. 18 is the
  // chi-square (3 degrees of freedom) quantile of 1 - 4.4e-4: a still
  // sample at the end of a run is trimmed once in 2,300, and trimming stops
  // at the first one kept.
  double edge_chi2 = 18.0;
  // The variance floor, relative to the squared mean reading: below it a
  // window is still whatever the quiet level (noise-free data, whose quiet
  // level is zero; 1e-18 is rounding: a relative change of 1e-9).
  double relative_floor = 1e-18;
  // The shortest interval kept: at least min_samples samples and, where the
  // samples have time stamps, at least min_duration_s seconds. 100 samples
  // give the mean a standard error of a tenth of the noise; a still run is
  // never shorter than one window, so this drops runs only with a shorter
  // window.
  int min_samples = 100;
  double min_duration_s = 0.0;

  // False (with *why) for a window below 2, a quantile outside (0, 1), a
  // factor not above 1, an edge_chi2 that is not positive, a negative
  // floor, init_samples below 0 or min_samples below 2.
  bool IsValid(std::string* why = nullptr) const;
};

// One static interval: samples [begin, end) of the recording.
struct StaticInterval {
  int begin = 0;
  int end = 0;
  int count = 0;  // end - begin
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  // Sample standard deviation per channel (divisor count - 1).
  Eigen::Vector3d stddev = Eigen::Vector3d::Zero();
  // t_s of the last sample minus t_s of the first plus one sample period
  // (the median interval of the record's time stamps); NaN without them.
  double duration_s = 0.0;
};

// A still run that was not kept, and why.
struct DroppedInterval {
  int begin = 0;
  int end = 0;
  double duration_s = 0.0;
  std::string reason;
};

struct StaticDetection {
  std::vector<StaticInterval> intervals;
  // Still runs shorter than the minimum (in dropped).
  int dropped_short = 0;
  std::vector<DroppedInterval> dropped;
  // Samples in no interval: the moves between the positions and the dropped
  // runs.
  int moving_samples = 0;
  // Gaps between consecutive intervals (the moves between positions).
  int transitions = 0;
  // The quiet levels (window variance summed over the channels, squared
  // input units) and the thresholds used; accelerometer ones NaN without
  // one.
  double quiet_level = 0.0;
  double threshold = 0.0;
  double accel_quiet_level = 0.0;
  double accel_threshold = 0.0;
  // Each interval as a step (sweep kNone, angle 0, mean, stddev, count;
  // first_line the 0-based index of its first sample plus 1).
  std::vector<Step> steps;
  // One line: how many intervals, their lengths, what was dropped and why.
  std::string summary;
};

// The static intervals of `samples` (in recording order) and, where
// `accel` is not null, of the accelerometer readings recorded with them
// (one per sample; an interval must be still in both). A sample is still
// when it lies in a still window (StaticDetectOptions), so that in
// noise-free data the intervals are exactly the held samples. Throws
// std::invalid_argument for invalid options, an accelerometer series of
// another length, or fewer samples than one window.
StaticDetection DetectStaticIntervals(const std::vector<Sample>& samples,
                                      const std::vector<Eigen::Vector3d>* accel,
                                      const StaticDetectOptions& options = {});

// The dataset of the positions: free rotation whose steps are the
// intervals (fitted as step means with their standard errors, stddev /
// sqrt(count), by FitCalibration and Calibrate) and whose samples are the
// interval means (one per position, t_s its first sample's), for the
// diagnostics that read samples. Source and warnings of `recording` are
// kept. The turntable estimators and the closed forms do not run on it (no
// angles).
Dataset StaticDataset(const Dataset& recording, const StaticDetection& detection);

}  // namespace magcal

#endif  // MAGCAL_STATIC_DETECT_H_
