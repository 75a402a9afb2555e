// The planar (2-D) calibration (magcal/planar_fit.h): a level vehicle
// turning in yaw. Noise-free the calibrated heading follows the true one to
// 1e-9 but for a constant (the in-plane rotation no norm determines) and
// the held axis reads the vertical field; in noise the heading's
// deviations lie within the predicted standard error; a volume, a line and
// too few readings are named failures.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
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
    // In the frame R = [e1 e2 n]: the heading of the horizontal part, which
    // turns as -psi (the field turns against the vehicle).
    const Eigen::Vector2d h = f.basis.transpose() * b;
    double e = std::atan2(h(1), h(0)) + t.heading_rad[i];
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
    EXPECT_NEAR(f.normal.dot(c), kField * std::sin(kInclination / kRadToDeg),
                1e-9);
  }
  EXPECT_LT(f.residual_rms, 1e-12);
}

// sigma 5e-4 gauss per axis, 720 readings over a full turn, H = F cos I =
// 0.216 gauss: the heading's deviations from the truth less their mean,
// over 6 seeds, stay within 4 of the predicted 1-sigma calibration error
// plus 4 of one reading's noise, atan(sigma / H) = 0.13 deg.
TEST(PlanarFit, NoisyHeadingDeviationsLieWithinThePrediction) {
  for (unsigned seed = 3; seed < 9; ++seed) {
    const Turns t = LevelTurns(720, 360.0, 5e-4, seed);
    const PlanarFitResult f = FitPlanar(t.readings, Known());
    ASSERT_EQ(f.status, PlanarFitStatus::kSuccess) << f.message;
    EXPECT_GT(f.heading_error_deg, 0.0);
    EXPECT_LT(f.heading_error_deg, 0.05);  // sqrt(2/720) of 0.13 deg, about
    const double bound = 4.0 * (f.heading_error_deg + f.heading_noise_deg);
    for (double d : HeadingDeviations(f, t)) EXPECT_LT(std::abs(d), bound);
    // The noise of one reading across the field, sigma / H in rad.
    EXPECT_NEAR(f.heading_noise_deg, std::atan(5e-4 / f.horizontal) * kRadToDeg,
                0.2 * f.heading_noise_deg);
  }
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
    EXPECT_NEAR(f.normal.dot(c), 0.0, 1e-9);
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
