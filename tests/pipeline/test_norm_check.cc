// The calibrated norm against F and the noise (CalibrateResults::norm_check,
// src/pipeline/norm_check.cc): the numbers the report's verdict shows, made
// by the pipeline so that the views only render them; and the design
// threshold the text view names, the one the fit was held to.
#include <cmath>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cli/calibrate.h"
#include "magcal/pipeline.h"
#include "magcal/simulator.h"
#include "pipeline/norm_check.h"
#include "test_util.h"

namespace magcal {
namespace {

// M = diag(2, 3, 4), o = (0.7, -1.3, 2.1), F = 3: a reading one unit from o
// along each axis calibrates to 2, 3 and 4 along it.
CalibrateResults DiagonalCalibration() {
  CalibrateResults r;
  ChosenCalibration c;
  c.calibration.matrix = Eigen::Vector3d(2.0, 3.0, 4.0).asDiagonal();
  c.calibration.offset = Eigen::Vector3d(0.7, -1.3, 2.1);
  c.field_magnitude = 3.0;
  c.field_given = true;
  r.calibration = c;
  return r;
}

Dataset AxisReadings(DataKind kind) {
  Dataset d;
  d.kind = kind;
  const Eigen::Vector3d o(0.7, -1.3, 2.1);
  for (int j = 0; j < 3; ++j) {
    const Eigen::Vector3d b = o + Eigen::Vector3d::Unit(j);
    if (kind == DataKind::kTurntable) {
      Step s;
      s.sweep = Sweep::kZ;
      s.angle_deg = 10.0 * j;
      s.mean = b;
      s.count = 1;
      d.steps.push_back(s);
    } else {
      Sample s;
      s.b = b;
      d.samples.push_back(s);
    }
  }
  return d;
}

TEST(NormCheck, ResidualsAndTheStaticRecordsNoiseThroughTheCalibration) {
  // Residuals |M (b - o)| - F: -1, 0, 1: RMS sqrt(2/3), max 1. The noise:
  // at u = e_j, M^T u = m_j e_j, so sum_j (M^T u)_j^2 sigma_j^2 = m_j^2
  // sigma_j^2, averaged over the three: (4 sx^2 + 9 sy^2 + 16 sz^2) / 3.
  const Dataset data = AxisReadings(DataKind::kFreeRotation);
  CalibrateResults r = DiagonalCalibration();
  r.allan = AllanResult();
  r.allan->white_noise = Eigen::Vector3d(0.011, 0.023, 0.037);
  internal::AddNormCheck(data, &r);
  ASSERT_TRUE(r.norm_check.has_value());
  EXPECT_EQ(r.norm_check->points, 3u);
  EXPECT_NEAR(r.norm_check->rms, std::sqrt(2.0 / 3.0), 1e-15);
  EXPECT_NEAR(r.norm_check->max, 1.0, 1e-15);
  const double expected = std::sqrt(
      (4.0 * 0.011 * 0.011 + 9.0 * 0.023 * 0.023 + 16.0 * 0.037 * 0.037) / 3.0);
  EXPECT_NEAR(r.norm_check->noise, expected, 1e-15);
  EXPECT_TRUE(r.norm_check->noise_from_static_record);
}

TEST(NormCheck, TurntableStepsAndTheWithinStepNoise) {
  // Turntable data: the steps, and the sphere's radial noise from the
  // within-step scatter even where a static record is given.
  const Dataset data = AxisReadings(DataKind::kTurntable);
  CalibrateResults r = DiagonalCalibration();
  r.nonlinearity = NonlinearityResult();
  r.nonlinearity->sphere.radial_noise = 0.0137;
  r.allan = AllanResult();
  r.allan->white_noise = Eigen::Vector3d(0.5, 0.5, 0.5);
  internal::AddNormCheck(data, &r);
  ASSERT_TRUE(r.norm_check.has_value());
  EXPECT_EQ(r.norm_check->points, 3u);
  EXPECT_NEAR(r.norm_check->rms, std::sqrt(2.0 / 3.0), 1e-15);
  EXPECT_EQ(r.norm_check->noise, 0.0137);
  EXPECT_FALSE(r.norm_check->noise_from_static_record);
}

TEST(NormCheck, NoNoiseKnownAndNoCalibration) {
  const Dataset data = AxisReadings(DataKind::kFreeRotation);
  CalibrateResults r = DiagonalCalibration();
  internal::AddNormCheck(data, &r);
  ASSERT_TRUE(r.norm_check.has_value());
  EXPECT_TRUE(std::isnan(r.norm_check->noise));
  CalibrateResults none;
  internal::AddNormCheck(data, &none);
  EXPECT_FALSE(none.norm_check.has_value());
}

TEST(NormCheck, CalibrateFillsItForTheChosenCalibration) {
  // Noise-free free rotation: the chosen calibration maps every sample onto
  // F, so the RMS is at the rounding level of F.
  const double F = 48.5;
  const Dataset data = SimulateFreeRotation(testing::NonDiagonalSensor(), F, 400, 7);
  CalibrateOptions options;
  options.field_magnitude = F;
  const CalibrateResults r = Calibrate(data, options);
  ASSERT_TRUE(r.calibration.has_value()) << r.no_calibration_reason;
  ASSERT_TRUE(r.norm_check.has_value());
  EXPECT_EQ(r.norm_check->points, data.samples.size());
  EXPECT_LT(r.norm_check->rms, 1e-9 * F);
  EXPECT_LT(r.norm_check->max, 1e-9 * F);
}

TEST(NormCheck, TheTextViewNamesTheDesignThresholdTheFitWasHeldTo) {
  const Dataset data =
      SimulateFreeRotation(testing::NonDiagonalSensor(), 48.5, 400, 7);
  CalibrateOptions options;
  options.fit.determinacy.max_design_std_ratio = 12.5;
  const cli::CalibrateOutput out = cli::RunCalibrate(data, options);
  ASSERT_TRUE(out.results.fit.has_value());
  EXPECT_EQ(out.results.fit->summary.max_design_std_ratio, 12.5);
  EXPECT_THAT(out.report, ::testing::HasSubstr("above 12.5 is weak"));
}

}  // namespace
}  // namespace magcal
