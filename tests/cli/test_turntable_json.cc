#include <gtest/gtest.h>

#include <string>

#include "cli/calibrate.h"
#include "cli/views/json_view.h"
#include "magcal/simulator.h"
#include "test_util.h"

namespace magcal {
namespace {

TEST(TurntableJson, CalibrateWithTurntableWritesTheDocumentedKeys) {
  SimulatorOptions sim;
  sim.sensor = testing::NonDiagonalSensor();
  sim.field.axis_azimuth_deg = 37.0;
  sim.samples_per_step = 1;
  const Dataset data = SimulateTurntable(sim);
  cli::CalibrateOptions options;
  options.method = CalibrationMethod::kTurntable;
  options.field_magnitude = sim.field.magnitude;
  const cli::CalibrateOutput out = cli::RunCalibrate(data, options);
  const nlohmann::json& t = out.json.at("turntable");
  for (const char* key :
       {"matrix", "sensor_matrix", "offset", "offset_std", "misalignment_deg",
        "field_elevation_deg", "residual_rms_per_sweep", "failure", "status"}) {
    EXPECT_TRUE(t.contains(key)) << key;
  }
  EXPECT_TRUE(t.at("failure").is_null());
  EXPECT_EQ(t.at("status"), "converged");
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(t.at("offset")[j].get<double>(), sim.sensor.offset(j), 1e-9);
    for (int l = 0; l < 3; ++l) {
      EXPECT_NEAR(t.at("sensor_matrix")[j][l].get<double>(), sim.sensor.w(j, l),
                  1e-9);
    }
  }
  EXPECT_EQ(t.at("residual_rms_per_sweep").size(), 3u);
  // The known-angle fit is the best estimator run: it becomes the
  // calibration, with the norm fit beside it.
  EXPECT_EQ(out.json.at("calibration").at("method"), "turntable");
  EXPECT_EQ(out.json.at("calibration").at("matrix"), t.at("matrix"));
  EXPECT_TRUE(out.json.contains("fit"));
  EXPECT_NE(out.report.find("Known-angle turntable fit"), std::string::npos);
  // With the default method there is no turntable key.
  EXPECT_FALSE(cli::RunCalibrate(data, {}).json.contains("turntable"));
}

TEST(TurntableJson, FreeRotationDataGetANamedFailure) {
  cli::CalibrateOptions options;
  options.method = CalibrationMethod::kTurntable;
  const cli::CalibrateOutput out = cli::RunCalibrate(
      SimulateFreeRotation(SensorModel(), 48.0, 100, 3), options);
  EXPECT_TRUE(out.json.at("turntable").at("failure").is_string());
  EXPECT_EQ(out.json.at("calibration").at("method"), "fit");  // the fallback
}

}  // namespace
}  // namespace magcal
