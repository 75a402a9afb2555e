// Simulated multi-position static test (docs/MATH.md section 2) and free rotation.
#ifndef MAGCAL_SIMULATOR_H_
#define MAGCAL_SIMULATOR_H_

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magcal/sweep_data.h"

namespace magcal {

// The sensor: b = W B + o, then per channel j the nonlinearity
// y_j + k2_j y_j^2 + k3_j y_j^3 of the linear response y = W B, then white
// Gaussian noise of standard deviation noise_ut_j on every sample.
struct SensorModel {
  Eigen::Matrix3d w = Eigen::Matrix3d::Identity();  // scale, non-orthogonality, soft iron
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // o, raw units
  Eigen::Vector3d k2 = Eigen::Vector3d::Zero();      // per raw unit
  Eigen::Vector3d k3 = Eigen::Vector3d::Zero();      // per raw unit^2
  Eigen::Vector3d noise = Eigen::Vector3d::Zero();   // 1 sigma per sample, raw units

  // The noise-free reading of a true field B (sensor axes).
  Eigen::Vector3d Reading(const Eigen::Vector3d& field) const;
};

// The local field: magnitude, inclination (dip, positive down) and the
// azimuth of the turntable axis from magnetic north (90 = east-west, where
// the field has no component along the axis).
struct FieldModel {
  double magnitude = 48.5;         // field units (uT in the examples)
  double inclination_deg = 64.0;
  double axis_azimuth_deg = 90.0;

  // The field in table axes: t1 = turntable axis (horizontal), t2 =
  // horizontal across it, t3 = down.
  Eigen::Vector3d InTable() const;
};

struct SimulatorOptions {
  SensorModel sensor;
  FieldModel field;
  std::string sweeps = "xyz";   // which sweeps to run, in this order
  double sweep_deg = 360.0;     // the paper's experiments used 450
  double step_deg = 1.0;
  double start_deg = 0.0;
  bool repeat_end_point = false;  // also record start + sweep_deg
  int samples_per_step = 100;
  // Each sweep's angle zero: the table angle reads theta while the true
  // rotation is theta + angle_zero_deg[k].
  std::array<double, 3> angle_zero_deg = {0.0, 0.0, 0.0};
  bool keep_samples = false;   // fill Dataset::samples
  std::uint64_t seed = 1;
};

// B_sensor at table angle theta of sweep k (docs/MATH.md section 2): the mount C_k
// puts sensor axis k along t1 (cyclic order), and turning the sensor by
// +theta about that axis turns the field by -theta in sensor axes.
Eigen::Vector3d FieldInSensor(const FieldModel& field, Sweep sweep,
                              double theta_deg);
// The mount: B_sensor(0) = C_k f_table.
Eigen::Matrix3d MountMatrix(Sweep sweep);

// The consumer of simulated samples, called once per sample in order.
using SampleSink = std::function<void(const Sample&)>;

// The turntable experiment sample by sample: for each sweep of
// options.sweeps in order, each table angle start_deg + i step_deg, each of
// its samples_per_step samples, passed to `sink` as it is drawn (sweep,
// table angle, reading; no time stamp). Memory does not grow with the number
// of samples; options.keep_samples is ignored. Throws std::invalid_argument,
// before the first sample, for a step_deg or sweep_deg that is not positive,
// samples_per_step below 1 or an unknown sweep letter. An exception thrown
// by `sink` stops the simulation and is passed on.
void SimulateTurntableSamples(const SimulatorOptions& options,
                              const SampleSink& sink);

// The turntable experiment: steps (and samples if asked) of each sweep. The
// same samples, from the same random numbers, as SimulateTurntableSamples.
Dataset SimulateTurntable(const SimulatorOptions& options);

// Free rotation sample by sample: `count` readings in uniformly random
// orientations (no sweep, angle or time stamp), passed to `sink` as they are
// drawn; nothing for count <= 0. Memory does not grow with `count`.
void SimulateFreeRotationSamples(const SensorModel& sensor,
                                 double field_magnitude, long long count,
                                 std::uint64_t seed, const SampleSink& sink);

// Free rotation: `count` samples in uniformly random orientations, the
// samples of SimulateFreeRotationSamples.
Dataset SimulateFreeRotation(const SensorModel& sensor, double field_magnitude,
                             int count, std::uint64_t seed);

// A vehicle of several compasses and an accelerometer turned together
// (magcal simulate --compasses): `count` attitudes drawn uniformly on
// SO(3), still (the accelerometer reads gravity alone). The Earth's field
// in north-east-down axes is F (cos I cos D, cos I sin D, sin I); in the
// body's axes (x forward, y right, z down) B = R^T B_ned for the attitude R
// (body to NED); compass k, mounted as mounts[k] (v_body = mounts[k]
// v_sensor; the identity where absent), reads compasses[k] of
// mounts[k]^T B. The accelerometer reads the specific force in the body's
// axes, -9.80665 R^T (0, 0, 1) m/s^2, with `accel_noise_ms2` per axis.
struct VehicleOptions {
  std::vector<SensorModel> compasses;
  std::vector<Eigen::Matrix3d> mounts;
  double field_magnitude = 0.5;
  double inclination_deg = 64.0, declination_deg = 0.0;
  double accel_noise_ms2 = 0.0;
  long long count = 0;
  std::uint64_t seed = 1;
  // The battery's current at sample i, I_i = current_max_a (0.5 + 0.3
  // sin(2 pi i / 487) + 0.2 sin(2 pi i / 61.7)) (A; 0 to current_max_a), and
  // the field it adds to compass k's reading, current_per_amp[k] I_i
  // (readings' units per A, the sensor's axes; none where absent).
  double current_max_a = 0.0;
  std::vector<Eigen::Vector3d> current_per_amp;
};
struct VehicleSample {
  std::vector<Eigen::Vector3d> compasses;  // each compass's reading
  Eigen::Vector3d accel_ms2 = Eigen::Vector3d::Zero();
  double current_a = 0.0;  // the battery's current
};
using VehicleSink = std::function<void(const VehicleSample&)>;
// `sink` gets each attitude's readings as drawn; memory does not grow with
// options.count.
void SimulateVehicleSamples(const VehicleOptions& options,
                            const VehicleSink& sink);
// Compass k of a simulated vehicle: compass 0 is `base`; compass k > 0 has
// W_k = W (I + k E) and o_k = o + k F d, with E = [0.031 -0.012 0.007;
// 0.018 -0.024 0.011; -0.009 0.015 0.027] and d = (0.13, -0.21, 0.08)
// (F the field magnitude), its nonlinearity and noise those of `base`.
SensorModel VehicleCompass(const SensorModel& base, int k,
                           double field_magnitude);

// A hand-held multi-position static test: the paper's positions without a
// turntable. `positions` orientations drawn uniformly on SO(3) from `seed`
// (normalized 4-D Gaussian quaternions), each held still for
// samples_per_position samples (the first for initial_samples where that is
// larger: the still period a static detector takes its quiet level from),
// consecutive ones joined by transition_samples samples of rotation along
// the shortest arc (slerp) with the smooth-step profile 3u^2 - 2u^3, so that
// the motion starts and stops at rest. Every sample, held or moving, gets
// the sensor model's noise; t_s = i / rate_hz.
struct HandHeldOptions {
  SensorModel sensor;
  double field_magnitude = 48.5;   // field units
  int positions = 24;
  int samples_per_position = 200;
  int initial_samples = 0;
  int transition_samples = 100;
  double rate_hz = 100.0;
  std::uint64_t seed = 1;
};

// One held orientation: samples [begin, end) of the recording are still in
// it, where the sensor reads `reading` (noise-free) of the field `field`
// (sensor axes).
struct HandHeldPosition {
  int begin = 0;
  int end = 0;
  Eigen::Vector3d field = Eigen::Vector3d::Zero();
  Eigen::Vector3d reading = Eigen::Vector3d::Zero();
};

// The hand-held recording as free-rotation samples (no sweep or angle, t_s
// filled); *positions (when not null) receives the truth of each held
// orientation. Throws std::invalid_argument for positions below 1,
// samples_per_position below 1, transition_samples below 0 or a rate that
// is not positive.
Dataset SimulateHandHeld(const HandHeldOptions& options,
                         std::vector<HandHeldPosition>* positions = nullptr);
// The same samples, in the same order, handed to `sink` as they are drawn
// (memory does not grow with the recording's length).
void SimulateHandHeldSamples(const HandHeldOptions& options, const SampleSink& sink,
                             std::vector<HandHeldPosition>* positions = nullptr);

}  // namespace magcal

#endif  // MAGCAL_SIMULATOR_H_
