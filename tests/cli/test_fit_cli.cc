// The fit's part of `magcal calibrate`: JSON keys and values, the method
// switch, failures named in JSON and report.
#include <string>

#include <gtest/gtest.h>

#include "cli/calibrate.h"
#include "fit_test_util.h"
#include "magcal/fit.h"
#include "magcal/simulator.h"
#include "test_util.h"

namespace magcal::cli {
namespace {

Dataset Turntable() {
  SensorModel s = magcal::testing::NonDiagonalSensor();
  s.noise.setConstant(0.2);
  return SimulateTurntable(magcal::testing::SeedDesign(s, 10));
}

TEST(FitCli, DefaultMethodIsTheFit) {
  const Dataset data = Turntable();
  CalibrateOptions options;
  options.field_magnitude = 48.5;
  const CalibrateOutput out = RunCalibrate(data, options);
  const nlohmann::json& j = out.json;
  ASSERT_TRUE(j.contains("fit"));
  ASSERT_TRUE(j.contains("closed_form"));
  EXPECT_FALSE(j.contains("ellipsoid"));
  const nlohmann::json& f = j["fit"];
  for (const char* key :
       {"matrix", "offset", "bias", "field", "sensitivity", "nonorthogonality_deg",
        "offset_std", "residual_rms", "residual_max", "iterations", "converged",
        "gauge", "failure"}) {
    EXPECT_TRUE(f.contains(key)) << key;
  }
  EXPECT_TRUE(f["failure"].is_null());
  EXPECT_EQ(f["gauge"], "triangular");
  EXPECT_EQ(f["field"], 48.5);
  EXPECT_TRUE(f["converged"].get<bool>());
  EXPECT_TRUE(f["nonorthogonality_deg"].contains("xy"));
  EXPECT_EQ(j["calibration"]["method"], "fit");
  // The same numbers as the library call.
  FitOptions fo;
  fo.field_magnitude = 48.5;
  const FitResult r = FitCalibration(data, fo);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(f["offset"][k].get<double>(), r.calibration.offset(k));
    EXPECT_EQ(j["calibration"]["bias"][k].get<double>(), r.calibration.Bias()(k));
    EXPECT_EQ(f["offset_std"][k].get<double>(), r.uncertainty.offset_std(k));
  }
  EXPECT_NE(out.report.find("Fit: least squares"), std::string::npos);
  EXPECT_NE(out.report.find("+-"), std::string::npos);
}

TEST(FitCli, FreeRotationHasFitAndNoClosedForm) {
  const Dataset data =
      SimulateFreeRotation(magcal::testing::HardSensor(), 48.5, 300, 9);
  CalibrateOptions options;
  options.method = CalibrationMethod::kAll;
  options.gauge = Gauge::kSymmetric;
  options.robust = RobustLoss::kCauchy;
  const nlohmann::json j = RunCalibrate(data, options).json;
  EXPECT_FALSE(j.contains("closed_form"));
  ASSERT_TRUE(j.contains("fit"));
  ASSERT_TRUE(j.contains("ellipsoid"));
  EXPECT_EQ(j["fit"]["gauge"], "symmetric");
  EXPECT_EQ(j["fit"]["robust"], "cauchy");
  EXPECT_EQ(j["fit"]["field_given"], false);
  EXPECT_EQ(j["calibration"]["method"], "fit");
}

TEST(FitCli, MethodSelectsTheCalibration) {
  const Dataset data = Turntable();
  for (const char* method : {"sine_fit", "literal", "ellipsoid"}) {
    CalibrateOptions options;
    ASSERT_TRUE(CalibrationMethodFromString(method, &options.method));
    const nlohmann::json j = RunCalibrate(data, options).json;
    EXPECT_EQ(j["calibration"]["method"], method);
    EXPECT_FALSE(j.contains("fit")) << method;
  }
}

TEST(FitCli, FailureIsNamed) {
  SimulatorOptions o = magcal::testing::SeedDesign(magcal::testing::NonDiagonalSensor());
  o.sweeps = "x";
  const CalibrateOutput out = RunCalibrate(SimulateTurntable(o), CalibrateOptions{});
  EXPECT_EQ(out.json["fit"]["failure"], "single_sweep");
  // No calibration: null with the reason, never an identity.
  EXPECT_TRUE(out.json["calibration"].is_null());
  EXPECT_NE(out.json["no_calibration_reason"].get<std::string>().find("single_sweep"),
            std::string::npos);
  EXPECT_NE(out.report.find("NO CALIBRATION"), std::string::npos);
  EXPECT_NE(out.report.find("FAILED (single_sweep)"), std::string::npos);
}

// One sweep, every estimator: what no estimator produced is null in the JSON
// and "not determined" (or absent) in the text, never an identity, zeros or
// a scaled default.
TEST(FitCli, ValuesNoEstimatorProducedAreNull) {
  SimulatorOptions o = magcal::testing::SeedDesign(magcal::testing::NonDiagonalSensor());
  o.sweeps = "x";
  o.step_deg = 5.0;
  CalibrateOptions options;
  options.method = CalibrationMethod::kAll;
  for (const double field : {0.0, 48.5}) {
    options.field_magnitude = field;
    const CalibrateOutput out = RunCalibrate(SimulateTurntable(o), options);
    const nlohmann::json& fit = out.json.at("fit");
    for (const char* key : {"matrix", "offset", "bias", "sensitivity", "nonorthogonality_deg",
                            "offset_std", "residual_rms", "residual_max",
                            "reduced_chi_square", "information_ratio"}) {
      EXPECT_TRUE(fit.at(key).is_null()) << "fit." << key << " " << fit.at(key);
    }
    const nlohmann::json& tt = out.json.at("turntable");
    EXPECT_EQ(tt.at("status"), "too_few_sweeps");
    for (const char* key : {"matrix", "sensor_matrix", "offset", "offset_std", "sensitivity",
                            "sensitivity_std", "misalignment_deg", "field_elevation_deg",
                            "reduced_chi2"}) {
      EXPECT_TRUE(tt.at(key).is_null()) << "turntable." << key << " " << tt.at(key);
    }
    const nlohmann::json& el = out.json.at("ellipsoid");
    for (const char* key : {"matrix", "offset", "residual_rms", "sensitivity"}) {
      EXPECT_TRUE(el.at(key).is_null()) << "ellipsoid." << key << " " << el.at(key);
    }
    for (const char* form : {"literal", "sine_fit"}) {
      const nlohmann::json& cf = out.json.at("closed_form").at(form);
      EXPECT_TRUE(cf.at("additive").is_null()) << form;
      EXPECT_TRUE(cf.at("multiplicative").is_null()) << form;
    }
    EXPECT_TRUE(out.json.at("calibration").is_null());
    EXPECT_EQ(out.report.find("+- 0 "), std::string::npos) << out.report;
  }
}

}  // namespace
}  // namespace magcal::cli
