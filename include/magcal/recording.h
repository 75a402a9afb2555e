// Rest and motion along a free-rotation recording, and the test for a mixed
// recording: static positions and turns in one file (the layout of a
// six-face accelerometer test with turns between the faces), whose fit
// leaves residuals while moving far above those at rest. A norm fit of such
// a file mixes two kinds of data with different errors and can be far off
// (several degrees of non-orthogonality) with residuals that look small on
// average; the remedy is to split the file or to calibrate the static
// positions alone. docs/MATH.md section 3.3.
#ifndef MAGCAL_RECORDING_H_
#define MAGCAL_RECORDING_H_

#include <string>
#include <vector>

#include <Eigen/Core>

#include "magcal/calibration.h"

namespace magcal {

struct RecordingOptions {
  // Samples per window: the recording is cut into consecutive windows of
  // this many samples, each at rest or moving.
  int window = 25;
  // A window is at rest when every channel's standard deviation within it is
  // at most this many times the channel's sample noise (estimated from
  // consecutive differences, see RecordingStructure::sample_noise). For
  // white noise the within-window deviation of 25 samples stays within
  // about 1 +- 0.15 of the noise, so 3 leaves rest well inside and any
  // real motion outside.
  double rest_threshold = 3.0;
  // A static position is a run of windows at rest holding at least this
  // fraction of the samples (and at least two windows).
  double min_position_fraction = 0.05;
  // Two static positions are distinct when their calibrated mean fields
  // differ in direction by more than this, degrees.
  double min_position_separation_deg = 20.0;
  // Mixed when there are at least min_positions distinct static positions,
  // at least min_moving_fraction of the samples are in motion, and the RMS
  // residual of the calibrated norm while moving is at least
  // max_residual_ratio times that at rest. A magnetometer turned by hand has
  // the same residual moving and at rest (0.95 to 1.35 on the four real
  // hand-held magnetometer recordings the tests read); imucal's Ferraris
  // session has 12.3 (under the program's default fit) to 14.2 (without
  // the bias correction).
  int min_positions = 3;
  double min_moving_fraction = 0.10;
  double max_residual_ratio = 4.0;
};

// A run of consecutive samples at rest: [begin, end) in recording order.
struct RestSegment {
  int begin = 0;
  int end = 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();  // raw units
  int position = 0;  // which distinct static position (0-based)
};

struct RecordingStructure {
  // False when the recording is too short to cut into windows (fewer than
  // 10 windows) or no calibration was given; nothing below is set then.
  bool analyzed = false;
  int samples = 0;
  // Per-channel white noise of one sample, raw units: the median absolute
  // difference of consecutive samples over 0.954 (the median of |d| for
  // d ~ N(0, 2 sigma^2) is 0.954 sigma); where more than half of the
  // differences are 0 (coarse quantisation), mean |d| sqrt(pi) / 2.
  Eigen::Vector3d sample_noise = Eigen::Vector3d::Zero();
  double rest_fraction = 0.0;    // samples in windows at rest
  double moving_fraction = 0.0;  // samples in windows in motion
  // The static positions: the runs at rest long enough to count.
  std::vector<RestSegment> positions;
  int distinct_positions = 0;
  // RMS of |M (b - o)| - F over the samples at rest and in motion (F the
  // mean calibrated norm; NaN where there are none), and their ratio.
  double residual_rms_rest = 0.0;
  double residual_rms_moving = 0.0;
  double residual_ratio = 0.0;
  bool mixed = false;
  // Why the recording is mixed and what to do (empty when it is not).
  std::string message;
};

// Cuts `samples` (raw readings, in the order they were recorded) into rest
// and motion and tests for a mixed recording under `calibration`.
RecordingStructure AnalyzeRecording(const std::vector<Eigen::Vector3d>& samples,
                                    const Calibration& calibration,
                                    const RecordingOptions& options = {});

}  // namespace magcal

#endif  // MAGCAL_RECORDING_H_
