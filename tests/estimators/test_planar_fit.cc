// The planar (2-D) calibration (magcal/planar_fit.h): a level vehicle
// turning in yaw. Noise-free the calibrated heading follows the true one to
// 1e-9 but for a constant (the in-plane rotation no norm determines) and
// the held axis reads the vertical field; in noise the heading's
// deviations lie within the predicted standard error; a volume, a line and
// too few readings are named failures.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "magcal/planar_fit.h"
#include "magcal/simulator.h"
#include "magcal/units.h"
#include "test_util.h"

namespace magcal {
namespace {

constexpr double kField = 0.48371, kInclination = 63.5;

struct Turns {
  std::vector<Eigen::Vector3d> readings;
  std::vector<double> heading_rad;  // the true heading of each
};

// A level vehicle turning through `turn_deg` in `count` readings, its
// compass W (B_body) + o + noise, B_body = R_z(psi)^T F (cos I, 0, sin I).
Turns LevelTurns(int count, double turn_deg, double noise, unsigned seed) {
  const SensorModel s = testing::NonDiagonalSensor();
  const Eigen::Vector3d offset(0.137, -0.213, 0.0745);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, noise);
  const double inc = kInclination / kRadToDeg;
  const Eigen::Vector3d ned =
      kField * Eigen::Vector3d(std::cos(inc), 0.0, std::sin(inc));
  Turns t;
  for (int i = 0; i < count; ++i) {
    const double psi = (turn_deg / count) * (i + 0.37) / kRadToDeg;
    const Eigen::Matrix3d rz =
        Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    Eigen::Vector3d b = s.w * (rz.transpose() * ned) + offset;
    if (noise > 0.0) {
      for (int j = 0; j < 3; ++j) b(j) += normal(rng);
    }
    t.readings.push_back(b);
    t.heading_rad.push_back(psi);
  }
  return t;
}

PlanarFitOptions Known() {
  PlanarFitOptions o;
  o.field_magnitude = kField;
  o.inclination_deg = kInclination;
  return o;
}

// The calibrated heading of each reading minus the true one, wrapped, less
// its mean (the constant the fit cannot see), deg.
std::vector<double> HeadingDeviations(const PlanarFitResult& f,
                                      const Turns& t) {
  std::vector<double> d;
  double mean = 0.0;
  for (std::size_t i = 0; i < t.readings.size(); ++i) {
    const Eigen::Vector3d b = f.calibration.Apply(t.readings[i]);
    // In the sensor's axes, as a firmware reads the level heading: the
    // field's x-y part, which turns as -psi (against the vehicle).
    double e = std::atan2(b(1), b(0)) + t.heading_rad[i];
    e = std::remainder(e, 2.0 * kPi);
    d.push_back(e * kRadToDeg);
    mean += d.back();
  }
  mean /= static_cast<double>(d.size());
  for (double& x : d) x -= mean;
  return d;
}

TEST(PlanarFit, NoiseFreeLevelTurnsGiveTheHeadingAndTheVerticalField) {
  const Turns t = LevelTurns(360, 360.0, 0.0, 1);
  const PlanarFitResult f = FitPlanar(t.readings, Known());
  ASSERT_EQ(f.status, PlanarFitStatus::kSuccess) << f.message;
  EXPECT_EQ(f.nearest_axis, 2);
  EXPECT_LT(f.flatness, 1e-9);
  EXPECT_TRUE(f.vertical_known);
  EXPECT_NEAR(f.horizontal, kField * std::cos(kInclination / kRadToDeg), 1e-15);
  for (double d : HeadingDeviations(f, t)) EXPECT_NEAR(d, 0.0, 1e-9);
  for (const Eigen::Vector3d& b : t.readings) {
    const Eigen::Vector3d c = f.calibration.Apply(b);
    EXPECT_NEAR(c.norm(), kField, 1e-9);
    // The held axis reads V = F sin I.
    EXPECT_NEAR(c(f.nearest_axis), kField * std::sin(kInclination / kRadToDeg),
                1e-9);
  }
  EXPECT_LT(f.residual_rms, 1e-12);
}

// The calibration's heading error against its prediction: over 24 seeds
// (sigma 5e-4 gauss per axis, 720 readings over a full turn, H = F cos I =
// 0.216 gauss), each fit applied to the noise-free readings; the RMS over
// seeds of the heading's deviation (less its mean over headings), at its
// largest over headings, against the mean predicted 1 sigma. An RMS of 24
// draws is within 1/sqrt(48) = 14 % of its expectation (1 sigma): 45 %
// allows 3 of them and the largest-of-360 selection.
TEST(PlanarFit, TheHeadingErrorIsThePredictedOne) {
  const Turns clean = LevelTurns(720, 360.0, 0.0, 1);
  std::vector<double> sum2(clean.readings.size(), 0.0);
  double predicted = 0.0;
  const int seeds = 24;
  for (int seed = 0; seed < seeds; ++seed) {
    const Turns t = LevelTurns(720, 360.0, 5e-4, 100 + seed);
    const PlanarFitResult f = FitPlanar(t.readings, Known());
    ASSERT_EQ(f.status, PlanarFitStatus::kSuccess) << f.message;
    predicted += f.heading_error_deg / seeds;
    const std::vector<double> d = HeadingDeviations(f, clean);
    for (std::size_t i = 0; i < d.size(); ++i) sum2[i] += d[i] * d[i] / seeds;
    // One reading's noise across the field, atan(sigma / H): the residual
    // RMS is sigma to within its 1/sqrt(2 * 720) = 2.6 %.
    EXPECT_NEAR(f.heading_noise_deg, std::atan(5e-4 / f.horizontal) * kRadToDeg,
                0.1 * f.heading_noise_deg);
  }
  double worst = 0.0;
  for (double s2 : sum2) worst = std::max(worst, std::sqrt(s2));
  EXPECT_GT(predicted, 0.0);
  EXPECT_NEAR(worst, predicted, 0.45 * predicted)
      << "empirical " << worst << " deg, predicted " << predicted << " deg";
}

// The readings' plane tilted by the sensor's cross-axis terms (z reads
// -0.0262 x + 0.0175 y): the calibration still gives the level field in
// the sensor's x-y plane (HeadingDeviations, to 1e-9 above) and the
// vertical on z; M holds the rotation that does it, not symmetric.
TEST(PlanarFit, TheTiltedPlanesFieldIsLevelInTheSensorsAxes) {
  const Turns t = LevelTurns(360, 360.0, 0.0, 7);
  const PlanarFitResult f = FitPlanar(t.readings, Known());
  ASSERT_EQ(f.status, PlanarFitStatus::kSuccess) << f.message;
  EXPECT_GT(f.axis_tilt_deg, 1.0);  // 1.78 deg for this sensor
  for (const Eigen::Vector3d& b : t.readings) {
    EXPECT_NEAR(f.calibration.Apply(b)(2),
                kField * std::sin(kInclination / kRadToDeg), 1e-9);
  }
  const Eigen::Matrix3d m = f.calibration.matrix;
  EXPECT_GT((m - m.transpose()).norm(), 1e-3);
}

TEST(PlanarFit, WithoutTheInclinationTheFitIsRelativeAndTheAxisHeld) {
  const Turns t = LevelTurns(200, 360.0, 0.0, 2);
  const PlanarFitResult f = FitPlanar(t.readings);
  ASSERT_EQ(f.status, PlanarFitStatus::kSuccess) << f.message;
  EXPECT_FALSE(f.horizontal_known);
  EXPECT_FALSE(f.vertical_known);
  for (const Eigen::Vector3d& b : t.readings) {
    const Eigen::Vector3d c = f.calibration.Apply(b);
    EXPECT_NEAR(c.norm(), 1.0, 1e-9);
    EXPECT_NEAR(c(f.nearest_axis), 0.0, 1e-9);
  }
  for (double d : HeadingDeviations(f, t)) EXPECT_NEAR(d, 0.0, 1e-9);
}

TEST(PlanarFit, AVolumeALineAndTooFewReadingsAreNamedFailures) {
  // Free rotation fills the sphere.
  std::vector<Eigen::Vector3d> volume;
  for (const Sample& s :
       SimulateFreeRotation(testing::NonDiagonalSensor(), kField, 500, 6)
           .samples)
    volume.push_back(s.b);
  EXPECT_EQ(FitPlanar(volume).status, PlanarFitStatus::kNotPlanar);
  // A turn of 0.5 deg: the readings along a line.
  const Turns arc = LevelTurns(50, 0.5, 0.0, 4);
  const PlanarFitResult a = FitPlanar(arc.readings, Known());
  EXPECT_EQ(a.status, PlanarFitStatus::kNotDetermined) << a.message;
  const Turns few = LevelTurns(7, 360.0, 0.0, 5);
  EXPECT_EQ(FitPlanar(few.readings).status, PlanarFitStatus::kTooFewPoints);
  EXPECT_EQ(std::string(ToString(PlanarFitStatus::kNotPlanar)), "not_planar");
}

}  // namespace
}  // namespace magcal
