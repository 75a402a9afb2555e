// Sensors and datasets shared by the ellipsoid-fit and fit tests.
#ifndef MAGCAL_TESTS_FIT_TEST_UTIL_H_
#define MAGCAL_TESTS_FIT_TEST_UTIL_H_

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "magcal/calibration.h"
#include "magcal/simulator.h"
#include "magcal/sweep_data.h"
#include "magcal/units.h"

namespace magcal::testing {

// A hard sensor: scale factors 1.287, 0.7213, 1.0461 (+-30 %), sensor axes
// non-orthogonal by gamma_xy = 4.3 deg, gamma_xz = -3.1 deg, gamma_yz =
// 4.85 deg, mounted turned by 0.37 rad about a skew axis (soft iron makes
// the matrix full), offsets of about 14x the 48.5 field.
//   W = diag(s) A R, rows of A the unit sensor axes.
inline SensorModel HardSensor() {
  const double d = kDegToRad;
  const double gxy = 4.3 * d, gxz = -3.1 * d, gyz = 4.85 * d;
  // a_x = e_x; a_y in the xy plane at 90 - gxy from a_x; a_z with
  // a_x . a_z = sin(gxz), a_y . a_z = sin(gyz), unit length.
  const Eigen::Vector3d ax(1.0, 0.0, 0.0);
  const Eigen::Vector3d ay(std::sin(gxy), std::cos(gxy), 0.0);
  const double z0 = std::sin(gxz);
  const double z1 = (std::sin(gyz) - ay(0) * z0) / ay(1);
  const Eigen::Vector3d az(z0, z1, std::sqrt(1.0 - z0 * z0 - z1 * z1));
  Eigen::Matrix3d a;
  a.row(0) = ax.transpose();
  a.row(1) = ay.transpose();
  a.row(2) = az.transpose();
  const Eigen::Matrix3d rot =
      Eigen::AngleAxisd(0.37, Eigen::Vector3d(0.31, -0.72, 0.55).normalized())
          .toRotationMatrix();
  SensorModel s;
  s.w = Eigen::Vector3d(1.287, 0.7213, 1.0461).asDiagonal() * a * rot;
  s.offset << 512.3, -371.9, 228.4;
  return s;
}

inline std::vector<Eigen::Vector3d> SamplePoints(const Dataset& data) {
  std::vector<Eigen::Vector3d> p;
  for (const Sample& s : data.samples) p.push_back(s.b);
  return p;
}

inline std::vector<Eigen::Vector3d> StepPoints(const Dataset& data) {
  std::vector<Eigen::Vector3d> p;
  for (const Step& s : data.steps) p.push_back(s.mean);
  return p;
}

// The seed design of docs/MATH.md section 5: three 360-step sweeps, axis
// east-west, F = 48.5, inclination 64 deg.
inline SimulatorOptions SeedDesign(const SensorModel& sensor,
                                   int samples_per_step = 1) {
  SimulatorOptions o;
  o.sensor = sensor;
  o.samples_per_step = samples_per_step;
  return o;
}

// The design with Gaussian noise sigma on every observation (step means,
// or samples); steps carry stddev sigma and count 1 (one observation each:
// no within-step spread, so the norm fit has unit weights).
inline Dataset WithObservationNoise(const Dataset& clean, double sigma,
                                    std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, sigma);
  Dataset d = clean;
  for (Step& s : d.steps) {
    for (int j = 0; j < 3; ++j) s.mean(j) += normal(rng);
    s.stddev.setConstant(sigma);
    s.count = 1;
  }
  for (Sample& s : d.samples) {
    for (int j = 0; j < 3; ++j) s.b(j) += normal(rng);
  }
  return d;
}

}  // namespace magcal::testing

#endif  // MAGCAL_TESTS_FIT_TEST_UTIL_H_
