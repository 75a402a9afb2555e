// Issue 8 item 5 for the fits: the numerical range of real sensors, and 5 %
// outlier samples against the robust loss.
#include <cmath>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "magcal/fit.h"
#include "magcal/simulator.h"
#include "magcal/turntable_fit.h"
#include "test_util.h"

namespace magcal {
namespace {

constexpr double kField = 48.5;

// A rotation about a skew axis, so that the soft-iron matrices below are
// full, not diagonal.
Eigen::Matrix3d Skew(double angle_rad) {
  return Eigen::AngleAxisd(angle_rad, Eigen::Vector3d(0.43, -0.61, 0.66).normalized())
      .toRotationMatrix();
}

struct RangeCase {
  const char* name;
  SensorModel sensor;
};

void PrintTo(const RangeCase& c, std::ostream* os) { *os << c.name; }

std::vector<RangeCase> Cases() {
  std::vector<RangeCase> cases;
  SensorModel big_offset;  // offsets of 10x the field
  big_offset.w = Skew(0.21) * Eigen::Vector3d(1.031, 0.957, 1.012).asDiagonal();
  big_offset.offset << 487.3, -503.1, 466.9;
  cases.push_back({"offset_10x_field", big_offset});
  SensorModel spherical;  // near-spherical: axes within 0.1 %
  spherical.w = Skew(0.07) * Eigen::Vector3d(1.0007, 0.9994, 1.0003).asDiagonal() *
                Skew(-0.05).transpose();
  spherical.offset << 0.713, -0.287, 0.491;
  cases.push_back({"near_spherical", spherical});
  SensorModel elliptical;  // axis ratio 1:5, principal axes skewed
  elliptical.w = Skew(0.6) * Eigen::Vector3d(1.0, 2.37, 5.0).asDiagonal() *
                 Skew(0.6).transpose();
  elliptical.offset << 37.1, -12.9, 64.3;
  cases.push_back({"ratio_1_to_5", elliptical});
  SensorModel counts;  // raw counts up to 2^24 = 16,777,216
  counts.w = Skew(0.13) * Eigen::Vector3d(1.53e5, 1.21e5, 1.68e5).asDiagonal();
  counts.offset << 7.37e6, -5.12e6, 6.91e6;
  cases.push_back({"counts_2_to_24", counts});
  return cases;
}

class FitRange : public ::testing::TestWithParam<RangeCase> {};

void ExpectRecovered(const FitResult& r, const SensorModel& truth) {
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.BriefReport();
  const GaugeFreeParameters t = GaugeFreeFromSensor(truth.w, truth.offset);
  // Noise-free: relative 1e-9 of the sensor's own scale.
  const double scale = t.sensitivity.maxCoeff() * kField;
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(r.gauge_free.offset(j), t.offset(j), 1e-9 * std::max(scale, std::abs(t.offset(j))));
    EXPECT_NEAR(r.gauge_free.sensitivity(j) / t.sensitivity(j), 1.0, 1e-9);
    EXPECT_NEAR(r.gauge_free.nonorthogonality_rad(j), t.nonorthogonality_rad(j), 1e-9);
  }
}

TEST_P(FitRange, TurntableNoiseFree) {
  SimulatorOptions sim;
  sim.sensor = GetParam().sensor;
  sim.samples_per_step = 1;
  sim.field.axis_azimuth_deg = 63.0;
  FitOptions options;
  options.field_magnitude = kField;
  ExpectRecovered(FitCalibration(SimulateTurntable(sim), options), sim.sensor);
}

TEST_P(FitRange, FreeRotationNoiseFree) {
  const SensorModel& s = GetParam().sensor;
  FitOptions options;
  options.field_magnitude = kField;
  ExpectRecovered(FitCalibration(SimulateFreeRotation(s, kField, 600, 41), options), s);
}

TEST_P(FitRange, KnownAngleFitNoiseFree) {
  SimulatorOptions sim;
  sim.sensor = GetParam().sensor;
  sim.samples_per_step = 1;
  sim.field.axis_azimuth_deg = 63.0;
  TurntableFitOptions options;
  options.field_magnitude = kField;
  const TurntableFitResult r = FitTurntable(SimulateTurntable(sim), options);
  ASSERT_TRUE(r.summary.IsSolutionUsable()) << r.summary.BriefReport();
  const Eigen::Matrix3d w = r.calibration.matrix.inverse();
  const double scale = sim.sensor.w.norm();
  EXPECT_TRUE(testing::EigenNear(w / scale, sim.sensor.w / scale, 1e-9));
  const double oscale = std::max(scale * kField, sim.sensor.offset.norm());
  EXPECT_TRUE(testing::EigenNear(r.calibration.offset / oscale,
                                 sim.sensor.offset / oscale, 1e-9));
}

INSTANTIATE_TEST_SUITE_P(Range, FitRange, ::testing::ValuesIn(Cases()),
                         [](const auto& info) { return std::string(info.param.name); });

// 5 % of the samples disturbed (a magnet passing by): with the robust loss
// the fit's offset error stays within 1.5x its error on the same data without
// the disturbance. Monte Carlo over 24 seeds: the RMSE over 24 x 3 offset
// components has a relative standard error of about 1 / sqrt(2 * 72) = 8 %,
// so a true ratio of 1.2 would exceed 1.5 by over 3 standard errors.
TEST(FitOutliers, RobustLossStaysWithinOneAndAHalfTimesTheCleanError) {
  SensorModel s = testing::NonDiagonalSensor();
  s.noise.setConstant(0.3);
  double clean2 = 0, robust2 = 0, plain2 = 0;
  int discounted_min = 1 << 30, disturbed = 0;
  for (int seed = 0; seed < 24; ++seed) {
    const Dataset clean = SimulateFreeRotation(s, kField, 800, 1000 + seed);
    Dataset dirty = clean;
    const Eigen::Vector3d push = 7.3 * Eigen::Vector3d(0.5, -0.7, 0.5).normalized();
    disturbed = 0;
    for (std::size_t i = 0; i < dirty.samples.size(); i += 20, ++disturbed) {
      dirty.samples[i].b += push;  // 7.3 uT = 24 sigma
    }
    FitOptions options;
    options.field_magnitude = kField;
    const FitResult c = FitCalibration(clean, options);
    const FitResult p = FitCalibration(dirty, options);
    options.loss = RobustLoss::kCauchy;
    const FitResult r = FitCalibration(dirty, options);
    ASSERT_TRUE(c.IsSolutionUsable() && p.IsSolutionUsable() && r.IsSolutionUsable());
    clean2 += (c.calibration.offset - s.offset).squaredNorm();
    plain2 += (p.calibration.offset - s.offset).squaredNorm();
    robust2 += (r.calibration.offset - s.offset).squaredNorm();
    discounted_min = std::min(discounted_min, r.points.discounted);
  }
  const double clean_rmse = std::sqrt(clean2 / 72), robust_rmse = std::sqrt(robust2 / 72),
               plain_rmse = std::sqrt(plain2 / 72);
  RecordProperty("clean_rmse", std::to_string(clean_rmse));
  RecordProperty("robust_rmse", std::to_string(robust_rmse));
  RecordProperty("plain_rmse", std::to_string(plain_rmse));
  EXPECT_LT(robust_rmse, 1.5 * clean_rmse)
      << "clean " << clean_rmse << " robust " << robust_rmse << " plain " << plain_rmse;
  EXPECT_GT(plain_rmse, 2.0 * clean_rmse);  // the disturbance matters without it
  // The robust fit counts what it discounted: at least the disturbances
  // that move the norm visibly (most of the 40).
  EXPECT_GE(discounted_min, disturbed / 2);
}

}  // namespace
}  // namespace magcal
