// The simulated turntable test and free rotation: readings of a sensor model.
#include "magcal/simulator.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include <Eigen/Geometry>

#include "magcal/turntable_model.h"
#include "magcal/units.h"

namespace magcal {

Eigen::Vector3d SensorModel::Reading(const Eigen::Vector3d& field) const {
  const Eigen::Vector3d y = w * field;
  Eigen::Vector3d b;
  for (int j = 0; j < 3; ++j) {
    b(j) = y(j) + k2(j) * y(j) * y(j) + k3(j) * y(j) * y(j) * y(j);
  }
  return b + offset;
}

Eigen::Vector3d FieldModel::InTable() const {
  const double inc = inclination_deg * kDegToRad;
  const double az = axis_azimuth_deg * kDegToRad;
  const double h = magnitude * std::cos(inc);
  return Eigen::Vector3d(h * std::cos(az), -h * std::sin(az),
                         magnitude * std::sin(inc));
}

Eigen::Matrix3d MountMatrix(Sweep sweep) {
  return MountMatrixOf(SweepIndex(sweep));
}

Eigen::Vector3d FieldInSensor(const FieldModel& field, Sweep sweep,
                              double theta_deg) {
  return TurntableFieldInSensor<double>(SweepIndex(sweep), field.InTable(),
                                        theta_deg * kDegToRad);
}

namespace {

// The sweeps named by the letters of `letters`, in order; throws
// std::invalid_argument for an unknown letter.
std::vector<Sweep> SweepsFromLetters(const std::string& letters) {
  std::vector<Sweep> sweeps;
  for (char c : letters) {
    Sweep sweep = Sweep::kNone;
    if (!SweepFromString(std::string(1, c), &sweep)) {
      throw std::invalid_argument("SimulateTurntable: unknown sweep '" +
                                  std::string(1, c) + "'");
    }
    sweeps.push_back(sweep);
  }
  return sweeps;
}

// Adds the white noise of the sensor model to a noise-free reading: one
// Gaussian draw per channel with a positive sigma, in channel order.
Eigen::Vector3d AddNoise(const SensorModel& sensor, Eigen::Vector3d b,
                         std::mt19937_64& rng,
                         std::normal_distribution<double>& normal) {
  for (int j = 0; j < 3; ++j) {
    if (sensor.noise(j) > 0.0) b(j) += sensor.noise(j) * normal(rng);
  }
  return b;
}

}  // namespace

void SimulateTurntableSamples(const SimulatorOptions& options,
                              const SampleSink& sink) {
  if (!(options.step_deg > 0.0) || !(options.sweep_deg > 0.0) ||
      options.samples_per_step < 1) {
    throw std::invalid_argument(
        "SimulateTurntable: step_deg and sweep_deg must be positive and "
        "samples_per_step at least 1");
  }
  const std::vector<Sweep> sweeps = SweepsFromLetters(options.sweeps);
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const int n = static_cast<int>(std::llround(options.sweep_deg / options.step_deg)) +
                (options.repeat_end_point ? 1 : 0);
  Sample sample;
  for (Sweep sweep : sweeps) {
    const double zero = options.angle_zero_deg[SweepIndex(sweep)];
    sample.sweep = sweep;
    for (int i = 0; i < n; ++i) {
      const double theta = options.start_deg + i * options.step_deg;
      const Eigen::Vector3d clean = options.sensor.Reading(
          FieldInSensor(options.field, sweep, theta + zero));
      sample.angle_deg = theta;
      for (int s = 0; s < options.samples_per_step; ++s) {
        sample.b = AddNoise(options.sensor, clean, rng, normal);
        sink(sample);
      }
    }
  }
}

Dataset SimulateTurntable(const SimulatorOptions& options) {
  Dataset data;
  data.kind = DataKind::kTurntable;
  data.source = "simulated";
  StepAccumulator acc;
  SimulateTurntableSamples(options, [&](const Sample& s) {
    acc.Add(s.sweep, s.angle_deg, s.b, 0);
    if (options.keep_samples) data.samples.push_back(s);
  });
  data.steps = acc.Finish();
  return data;
}

void SimulateFreeRotationSamples(const SensorModel& sensor,
                                 double field_magnitude, long long count,
                                 std::uint64_t seed, const SampleSink& sink) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Sample sample;
  for (long long i = 0; i < count; ++i) {
    // A uniformly random direction: a normalized Gaussian vector.
    Eigen::Vector3d u(normal(rng), normal(rng), normal(rng));
    while (u.norm() < 1e-12) u = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    sample.b = AddNoise(sensor, sensor.Reading(field_magnitude * u.normalized()),
                        rng, normal);
    sink(sample);
  }
}

Dataset SimulateFreeRotation(const SensorModel& sensor, double field_magnitude,
                             int count, std::uint64_t seed) {
  Dataset data;
  data.kind = DataKind::kFreeRotation;
  data.source = "simulated";
  data.samples.reserve(static_cast<std::size_t>(std::max(count, 0)));
  SimulateFreeRotationSamples(sensor, field_magnitude, count, seed,
                              [&](const Sample& s) { data.samples.push_back(s); });
  return data;
}

SensorModel VehicleCompass(const SensorModel& base, int k,
                           double field_magnitude) {
  if (k <= 0) return base;
  Eigen::Matrix3d e;
  e << 0.031, -0.012, 0.007, 0.018, -0.024, 0.011, -0.009, 0.015, 0.027;
  SensorModel s = base;
  s.w = base.w * (Eigen::Matrix3d::Identity() + k * e);
  s.offset =
      base.offset + k * field_magnitude * Eigen::Vector3d(0.13, -0.21, 0.08);
  return s;
}

namespace {

// A rotation drawn uniformly on SO(3): a normalized 4-D Gaussian vector is
// uniform on the unit quaternions' sphere, which covers SO(3) twice evenly.
Eigen::Quaterniond RandomRotation(std::mt19937_64& rng,
                                  std::normal_distribution<double>& normal) {
  Eigen::Vector4d v;
  do {
    v = Eigen::Vector4d(normal(rng), normal(rng), normal(rng), normal(rng));
  } while (v.norm() < 1e-12);
  v.normalize();
  return Eigen::Quaterniond(v(0), v(1), v(2), v(3));
}

}  // namespace

void SimulateVehicleSamples(const VehicleOptions& o, const VehicleSink& sink) {
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double deg = 3.14159265358979323846 / 180.0;
  const double inc = o.inclination_deg * deg, dec = o.declination_deg * deg;
  const Eigen::Vector3d ned =
      o.field_magnitude * Eigen::Vector3d(std::cos(inc) * std::cos(dec),
                                          std::cos(inc) * std::sin(dec),
                                          std::sin(inc));
  VehicleSample sample;
  sample.compasses.resize(o.compasses.size());
  for (long long i = 0; i < o.count; ++i) {
    const Eigen::Matrix3d r = RandomRotation(rng, normal).toRotationMatrix();
    const Eigen::Vector3d body = r.transpose() * ned;
    const double pi2 = 2.0 * 3.14159265358979323846;
    const double t = static_cast<double>(i);
    sample.current_a =
        o.current_max_a * (0.5 + 0.3 * std::sin(pi2 * t / 487.0) +
                           0.2 * std::sin(pi2 * t / 61.7));
    for (std::size_t k = 0; k < o.compasses.size(); ++k) {
      const Eigen::Matrix3d mount =
          k < o.mounts.size() ? o.mounts[k] : Eigen::Matrix3d::Identity();
      Eigen::Vector3d reading =
          o.compasses[k].Reading(mount.transpose() * body);
      if (k < o.current_per_amp.size())
        reading += o.current_per_amp[k] * sample.current_a;
      sample.compasses[k] = AddNoise(o.compasses[k], reading, rng, normal);
    }
    sample.accel_ms2 = -9.80665 * (r.transpose() * Eigen::Vector3d::UnitZ());
    if (o.accel_noise_ms2 > 0.0) {
      for (int j = 0; j < 3; ++j)
        sample.accel_ms2(j) += o.accel_noise_ms2 * normal(rng);
    }
    sink(sample);
  }
}

void SimulateHandHeldSamples(const HandHeldOptions& options, const SampleSink& sink,
                             std::vector<HandHeldPosition>* positions) {
  if (options.positions < 1 || options.samples_per_position < 1 ||
      options.transition_samples < 0 || !(options.rate_hz > 0.0)) {
    throw std::invalid_argument(
        "SimulateHandHeld: positions and samples_per_position must be at least 1, "
        "transition_samples not negative and rate_hz positive");
  }
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  // The field in the room; the orientation q maps sensor axes to room axes,
  // so that the sensor sees q^-1 f. The orientations are drawn first (32
  // bytes each), the samples streamed.
  const Eigen::Vector3d room_field(0.0, 0.0, options.field_magnitude);
  std::vector<Eigen::Quaterniond> q;
  q.reserve(static_cast<std::size_t>(options.positions));
  for (int k = 0; k < options.positions; ++k) q.push_back(RandomRotation(rng, normal));
  if (positions != nullptr) positions->clear();
  long long count = 0;
  auto add = [&](const Eigen::Quaterniond& r) {
    Sample s;
    s.b = AddNoise(options.sensor, options.sensor.Reading(r.conjugate() * room_field), rng,
                   normal);
    s.t_s = static_cast<double>(count++) / options.rate_hz;
    sink(s);
  };
  for (int k = 0; k < options.positions; ++k) {
    if (k > 0) {
      // The move from q[k - 1] to q[k]: samples strictly between the two
      // rests, u = i / (T + 1) for i = 1 .. T, at the smooth-step fraction.
      const int t = options.transition_samples;
      for (int i = 1; i <= t; ++i) {
        const double u = static_cast<double>(i) / (t + 1);
        add(q[k - 1].slerp(u * u * (3.0 - 2.0 * u), q[k]));
      }
    }
    const int held = k == 0 ? std::max(options.samples_per_position, options.initial_samples)
                            : options.samples_per_position;
    HandHeldPosition p;
    p.begin = static_cast<int>(count);
    p.field = q[k].conjugate() * room_field;
    p.reading = options.sensor.Reading(p.field);
    for (int i = 0; i < held; ++i) add(q[k]);
    p.end = static_cast<int>(count);
    if (positions != nullptr) positions->push_back(p);
  }
}

Dataset SimulateHandHeld(const HandHeldOptions& options,
                         std::vector<HandHeldPosition>* positions) {
  Dataset data;
  data.kind = DataKind::kFreeRotation;
  data.source = "simulated hand-held";
  SimulateHandHeldSamples(
      options, [&data](const Sample& s) { data.samples.push_back(s); }, positions);
  return data;
}

}  // namespace magcal
