// Turntable and free-rotation data: the multi-position static test of
// Hudak et al. (2010) as samples grouped into sweeps and steps.
#ifndef MAGCAL_SWEEP_DATA_H_
#define MAGCAL_SWEEP_DATA_H_

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "magcal/direction_cells.h"
#include "magcal/units.h"
#include "magcal/warning.h"

namespace magcal {

// The sensor axis that lies along the turntable axis during a sweep
// (docs/MATH.md section 2). kNone marks a sample with no sweep label.
enum class Sweep : std::int8_t { kNone = -1, kX = 0, kY = 1, kZ = 2 };

// "x", "y", "z" ("none" for kNone).
const char* ToString(Sweep sweep);
// Accepts x, y, z in either case; false (and *sweep untouched) for any
// other text, "none" among them.
bool SweepFromString(const std::string& text, Sweep* sweep);
// 0, 1, 2 for kX, kY, kZ. Precondition: sweep != kNone.
int SweepIndex(Sweep sweep);
// The three sweeps in order, for loops.
inline constexpr Sweep kAllSweeps[3] = {Sweep::kX, Sweep::kY, Sweep::kZ};

// The two sensor axes that turn in sweep `axis`, in the cyclic order of
// docs/MATH.md section 2: (y, z) for x, (z, x) for y, (x, y) for z.
void TurningAxes(Sweep axis, int* p, int* q);

// One raw reading.
struct Sample {
  Sweep sweep = Sweep::kNone;
  double angle_deg = std::numeric_limits<double>::quiet_NaN();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();  // raw reading, input units
  // Time stamp, s (the CSV's time column when present; NaN otherwise).
  double t_s = std::numeric_limits<double>::quiet_NaN();
  // 1-based line of the sample's row in its file (0 when simulated or from
  // a log; saturated at 2^32 - 1).
  std::uint32_t line = 0;
};

// One turntable position: the samples taken at one angle of one sweep,
// averaged (the paper takes 100 samples at every 1 degree step).
struct Step {
  Sweep sweep = Sweep::kNone;
  double angle_deg = 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  // Sample standard deviation within the step (divisor count - 1); zero when
  // count == 1.
  Eigen::Vector3d stddev = Eigen::Vector3d::Zero();
  int count = 0;
  // 1-based line of the step's first row in its file (0 when simulated).
  std::size_t first_line = 0;

  // Standard error of the mean, stddev / sqrt(count).
  Eigen::Vector3d StandardError() const;
};

enum class DataKind {
  kTurntable,     // samples labelled with sweep and turntable angle
  kFreeRotation,  // samples in many orientations, no angles
};
const char* ToString(DataKind kind);

// A whole recording.
struct Dataset {
  DataKind kind = DataKind::kFreeRotation;
  // Where the data came from (file name, or "simulated").
  std::string source;
  // The units of the readings (a column-name suffix such as bx_ut, the log
  // format, or kRaw where nothing says).
  FieldUnits units = FieldUnits::kRaw;
  // Turntable data: steps in the order they were recorded. Consecutive rows
  // with the same sweep and angle form one step.
  std::vector<Step> steps;
  // Free rotation: every sample, or, for a file read with more than
  // kMaxKeptSamples rows (ReadOptions::binning), an evenly decimated series
  // of at most kMaxKeptSamples of them (every sample_stride-th, in recording
  // order: magcal/direction_cells.h) beside `cells`. Turntable: the raw
  // samples only when asked for (ReadOptions::keep_samples,
  // SimulatorOptions::keep_samples).
  std::vector<Sample> samples;
  std::size_t sample_stride = 1;
  // Free rotation: every sample binned into direction cells, when binned
  // while reading (empty otherwise; the fit then bins `samples` itself where
  // FitOptions::binning asks for cells).
  DirectionCells cells;
  // Non-fatal remarks made while reading.
  std::vector<Warning> warnings;

  // The sweeps that have at least one step, in x, y, z order.
  std::vector<Sweep> SweepsPresent() const;
  // The steps of one sweep, in recording order.
  std::vector<Step> StepsOf(Sweep sweep) const;
  // Total number of samples behind the steps (turntable), the cells (free
  // rotation binned: the true count, not that of the decimated `samples`) or
  // the samples.
  std::size_t SampleCount() const;
};

// Averages consecutive samples of the same (sweep, angle) into steps with
// Welford's algorithm; memory grows with the number of steps only.
class StepAccumulator {
 public:
  // Adds one sample; `line` is its 1-based file line (0 if none).
  void Add(Sweep sweep, double angle_deg, const Eigen::Vector3d& b,
           std::size_t line = 0);
  // Closes the open step and returns all steps; the accumulator is emptied.
  std::vector<Step> Finish();

 private:
  void Close();
  std::vector<Step> steps_;
  bool open_ = false;
  Step current_;  // its mean in units of 2^exponent_ while open
  Eigen::Vector3d m2_ = Eigen::Vector3d::Zero();
  int exponent_ = 0;
};

// Per-channel noise of one sample (1 sigma, raw units) pooled from the
// scatter within steps: sigma_j^2 = sum_s (n_s - 1) s_sj^2 / sum_s (n_s - 1),
// s_sj = Step::stddev. Unbiased for the variance when the field is constant
// within each step.
struct NoiseEstimate {
  // NaN when no step has two or more samples (free rotation, single-sample
  // steps).
  Eigen::Vector3d per_channel =
      Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  long degrees_of_freedom = 0;  // sum_s (n_s - 1)
  int steps_used = 0;           // steps with n_s >= 2
  bool valid() const { return degrees_of_freedom > 0; }
};
NoiseEstimate EstimateStepNoise(const Dataset& data);

}  // namespace magcal

#endif  // MAGCAL_SWEEP_DATA_H_
