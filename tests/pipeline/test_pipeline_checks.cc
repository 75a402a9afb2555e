// The pipeline's checks of free-rotation data: the coverage hints and the
// mixed-recording warning reach CalibrateResults, its warnings, the reason
// when there is no calibration, and the JSON.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <fstream>
#include <string>
#include <vector>

#include "cli/views/json_view.h"
#include "magcal/csv.h"
#include "magcal/pipeline.h"
#include "magcal/simulator.h"
#include "test_util.h"

namespace magcal {
namespace {

// A warning with `code` whose message begins with `prefix`.
bool HasWarning(const CalibrateResults& r, WarningCode code,
                const std::string& prefix) {
  for (const Warning& w : r.warnings) {
    if (w.code == code && w.message.rfind(prefix, 0) == 0) return true;
  }
  return false;
}

// Any warning with `code`, or whose message begins with `prefix`.
bool AnyWarning(const CalibrateResults& r, WarningCode code,
                const std::string& prefix) {
  for (const Warning& w : r.warnings) {
    if (w.code == code || w.message.rfind(prefix, 0) == 0) return true;
  }
  return false;
}

SensorModel TestSensor() {
  SensorModel s;
  s.w << 1.037, 0.021, -0.013,  //
      0.0, 0.962, 0.028,         //
      0.0, 0.0, 1.011;
  s.offset << 13.7, -6.1, 9.3;
  s.noise = Eigen::Vector3d::Constant(0.05);
  return s;
}

TEST(PipelineChecks, FullSphereHasCoverageAndNoHints) {
  const Dataset data = SimulateFreeRotation(TestSensor(), 48.5, 3000, 20261215);
  const CalibrateResults r = Calibrate(data);
  ASSERT_TRUE(r.calibration.has_value()) << r.no_calibration_reason;
  ASSERT_TRUE(r.coverage.has_value());
  EXPECT_TRUE(r.coverage->hints.empty()) << r.coverage->Summary();
  EXPECT_FALSE(AnyWarning(r, WarningCode::kCoverageGap, "coverage: "));
  // Random orientations in time order: no rest at all, so not mixed.
  ASSERT_TRUE(r.recording.has_value());
  EXPECT_FALSE(r.recording->mixed);
  EXPECT_FALSE(AnyWarning(r, WarningCode::kMixedRecording, "recording: "));
  const nlohmann::json j = cli::ToJson(r);
  EXPECT_EQ(j["coverage"]["hints"].size(), 0u);
  EXPECT_DOUBLE_EQ(j["coverage"]["cell_fraction"].get<double>(), r.coverage->cell_fraction);
  EXPECT_FALSE(j["recording"]["mixed"].get<bool>());
}

TEST(PipelineChecks, OneSidedCoverageSaysWhatToAdd) {
  // Keep only the samples whose true field has a sensor z component above
  // 0.2 F: the -z cap is empty, and the warning names it.
  const SensorModel sensor = TestSensor();
  Dataset data = SimulateFreeRotation(sensor, 48.5, 6000, 7);
  std::vector<Sample> kept;
  const Eigen::Matrix3d m = sensor.w.inverse();
  for (const Sample& s : data.samples) {
    if ((m * (s.b - sensor.offset)).z() > 0.2 * 48.5) kept.push_back(s);
  }
  data.samples = kept;
  const CalibrateResults r = Calibrate(data);
  ASSERT_TRUE(r.coverage.has_value());
  EXPECT_TRUE(HasWarning(
      r, WarningCode::kCoverageGap,
      "coverage: no samples with the field along the sensor's -z axis"))
      << (r.warnings.empty() ? "" : r.warnings.back().message);
  const nlohmann::json j = cli::ToJson(r);
  ASSERT_EQ(j["coverage"]["hints"].size(), 1u);
  // The JSON's codes stand beside its warnings, one each.
  ASSERT_EQ(j["warning_codes"].size(), j["warnings"].size());
  EXPECT_NE(std::find(j["warning_codes"].begin(), j["warning_codes"].end(),
                      "coverage_gap"),
            j["warning_codes"].end());
  EXPECT_EQ(j["coverage"]["axis_fraction"]["-z"].get<double>(), 0.0);
  if (!r.calibration) {
    EXPECT_NE(r.no_calibration_reason.find("coverage: "), std::string::npos);
  }
}

TEST(PipelineChecks, FerrarisSessionWarnsOfAMixedRecording) {
  const std::string path =
      testing::RealDataPath("imucal-ferraris/annotated_session.csv");
  if (!std::ifstream(path).good()) GTEST_SKIP() << "shared data not found: " << path;
  ReadOptions read;
  read.field_columns = {"acc_x", "acc_y", "acc_z"};
  CalibrateOptions options;
  options.fit.bias_correction = BiasCorrection::kNone;
  const CalibrateResults r = Calibrate(ReadCsv(path, read), options);
  ASSERT_TRUE(r.recording.has_value());
  EXPECT_TRUE(r.recording->mixed);
  EXPECT_TRUE(
      HasWarning(r, WarningCode::kMixedRecording,
                 "recording: a mixed recording: 6 distinct static positions"));
  const nlohmann::json j = cli::ToJson(r);
  EXPECT_TRUE(j["recording"]["mixed"].get<bool>());
  EXPECT_EQ(j["recording"]["distinct_positions"].get<int>(), 6);
}

}  // namespace
}  // namespace magcal
