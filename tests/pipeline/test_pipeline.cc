// magcal::Calibrate, the pipeline behind the program: typed results, the
// choice of the calibration, and the JSON view equal to `calibrate --json`.
#include "magcal/pipeline.h"

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "cli/views/json_view.h"
#include "magcal/closed_form.h"
#include "magcal/csv.h"
#include "magcal/simulator.h"
#include "test_util.h"

namespace magcal {
namespace {

std::string SamplePath() {
  return std::string(MAGCAL_EXAMPLES_DATA_DIR) + "/hmc2003_turntable.csv";
}

TEST(Pipeline, MethodNamesRoundTrip) {
  for (CalibrationMethod m :
       {CalibrationMethod::kFit, CalibrationMethod::kSineFit,
        CalibrationMethod::kLiteral, CalibrationMethod::kEllipsoid,
        CalibrationMethod::kTurntable, CalibrationMethod::kAll}) {
    CalibrationMethod parsed = CalibrationMethod::kAll;
    ASSERT_TRUE(CalibrationMethodFromString(ToString(m), &parsed)) << ToString(m);
    EXPECT_EQ(parsed, m);
  }
  CalibrationMethod untouched = CalibrationMethod::kLiteral;
  EXPECT_FALSE(CalibrationMethodFromString("ellipse", &untouched));
  EXPECT_EQ(untouched, CalibrationMethod::kLiteral);
}

TEST(Pipeline, SampleTurntableData) {
  const Dataset data = ReadCsv(SamplePath());
  const CalibrateResults r = Calibrate(data);
  ASSERT_TRUE(r.literal.has_value());
  ASSERT_TRUE(r.sine_fit.has_value());
  EXPECT_TRUE(r.literal->IsSolutionUsable()) << r.literal->message;
  EXPECT_TRUE(r.sine_fit->IsSolutionUsable()) << r.sine_fit->message;
  EXPECT_FALSE(r.ellipsoid.has_value());  // only with method ellipsoid or all
  EXPECT_FALSE(r.turntable.has_value());  // only with method turntable or all
  ASSERT_TRUE(r.fit.has_value());
  EXPECT_TRUE(r.fit->IsSolutionUsable()) << r.fit->summary.message;
  ASSERT_TRUE(r.calibration.has_value());
  EXPECT_EQ(r.calibration->method, CalibrationMethod::kFit);
  EXPECT_FALSE(r.calibration->reason.empty());
  EXPECT_TRUE(r.no_calibration_reason.empty());
  EXPECT_TRUE(r.calibration->calibration.matrix.isApprox(r.fit->calibration.matrix));
  ASSERT_TRUE(r.nonlinearity.has_value());
  EXPECT_EQ(r.nonlinearity->sweeps.size(), 3u);
  EXPECT_FALSE(r.uncalibrated_nonlinearity.has_value());
  EXPECT_TRUE(r.noise.valid());
  EXPECT_EQ(r.sweep_sine_fits.size(), 3u);
  EXPECT_FALSE(r.allan.has_value());

  CalibrateOptions all;
  all.method = CalibrationMethod::kAll;
  const CalibrateResults a = Calibrate(data, all);
  ASSERT_TRUE(a.ellipsoid.has_value());
  ASSERT_TRUE(a.turntable.has_value());
  EXPECT_TRUE(a.turntable->summary.IsSolutionUsable()) << a.turntable->summary.message;
  ASSERT_TRUE(a.calibration.has_value());
  EXPECT_EQ(a.calibration->method, CalibrationMethod::kTurntable);

  CalibrateOptions literal;
  literal.method = CalibrationMethod::kLiteral;
  const CalibrateResults l = Calibrate(data, literal);
  EXPECT_FALSE(l.fit.has_value());
  ASSERT_TRUE(l.calibration.has_value());
  EXPECT_EQ(l.calibration->method, CalibrationMethod::kLiteral);
}

TEST(Pipeline, FreeRotationSimulation) {
  SensorModel s = testing::NonDiagonalSensor();
  s.noise.setConstant(0.05);
  const Dataset data = SimulateFreeRotation(s, 48.5, 3000, 4);
  const CalibrateResults r = Calibrate(data);
  EXPECT_FALSE(r.literal.has_value());
  EXPECT_FALSE(r.sine_fit.has_value());
  EXPECT_TRUE(r.sweep_sine_fits.empty());
  ASSERT_TRUE(r.fit.has_value());
  ASSERT_TRUE(r.fit->IsSolutionUsable()) << r.fit->summary.message;
  ASSERT_TRUE(r.calibration.has_value());
  EXPECT_EQ(r.calibration->method, CalibrationMethod::kFit);
  // F unknown: the calibrated magnitudes are 1.
  double mean_norm = 0.0;
  for (const Sample& x : data.samples) {
    mean_norm += r.calibration->calibration.Apply(x.b).norm();
  }
  mean_norm /= static_cast<double>(data.samples.size());
  EXPECT_NEAR(mean_norm, 1.0, 1e-3);
  EXPECT_TRUE(r.nonlinearity.has_value());
  EXPECT_FALSE(r.noise.valid());  // no steps

  // The known-angle fit needs turntable data: named, not run.
  CalibrateOptions turntable;
  turntable.method = CalibrationMethod::kTurntable;
  const CalibrateResults t = Calibrate(data, turntable);
  ASSERT_TRUE(t.turntable.has_value());
  EXPECT_EQ(t.turntable->summary.status, TurntableFitStatus::kNotRun);
  ASSERT_TRUE(t.calibration.has_value());
  EXPECT_EQ(t.calibration->method, CalibrationMethod::kFit);  // the fallback
}

// The counts-scaled sensor (scales 1170, 1030, 1210 counts per
// gauss, field 0.5 gauss, noise 2 counts, 20 samples a step).
SimulatorOptions CountsSensor(double sweep_deg) {
  SimulatorOptions sim;
  sim.sensor.w = Eigen::Vector3d(1170.0, 1030.0, 1210.0).asDiagonal();
  sim.sensor.offset << 100.0, -50.0, 30.0;
  sim.sensor.noise.setConstant(2.0);
  sim.field.magnitude = 0.5;
  sim.sweep_deg = sweep_deg;
  sim.samples_per_step = 20;
  sim.seed = 11;
  return sim;
}

// With the field given, the closed form maps onto it like every estimator:
// |B| of the calibrated steps is F. Per step |B| has the noise F sigma /
// (A sqrt(20)) ~ 0.5 * 2 / (1030 * 4.5) = 2.2e-4; the closed form's scale
// errs by sigma sqrt(2 / N) / (A sqrt(20)) ~ 3.2e-5 relative (N = 360
// steps a sweep): the mean |B| within 1e-3 of F is over 30 of those.
TEST(Pipeline, ClosedFormMapsOntoTheGivenField) {
  CalibrateOptions options;
  options.method = CalibrationMethod::kSineFit;
  options.field_magnitude = 0.5;
  const Dataset data = SimulateTurntable(CountsSensor(360.0));
  const CalibrateResults r = Calibrate(data, options);
  ASSERT_TRUE(r.calibration.has_value()) << r.no_calibration_reason;
  EXPECT_EQ(r.calibration->method, CalibrationMethod::kSineFit);
  double sum = 0.0;
  for (const Step& step : data.steps) sum += r.calibration->calibration.Apply(step.mean).norm();
  EXPECT_NEAR(sum / static_cast<double>(data.steps.size()), 0.5, 0.5e-3);
}

// The closed form whose own checks fail (30 deg sweeps, the offset's
// standard error 97 times that of whole turns) is not the fallback of a
// weak norm fit: no calibration (null, exit status 3), nothing exported.
TEST(Pipeline, NoFallbackToAClosedFormWhoseChecksFail) {
  CalibrateOptions options;
  options.field_magnitude = 0.5;
  const CalibrateResults r = Calibrate(SimulateTurntable(CountsSensor(30.0)), options);
  ASSERT_TRUE(r.fit.has_value());
  EXPECT_FALSE(r.fit->IsSolutionUsable());
  EXPECT_EQ(r.sine_fit->status, ClosedFormStatus::kWeak) << r.sine_fit->message;
  EXPECT_FALSE(r.calibration.has_value()) << ToString(r.calibration->method);
  EXPECT_NE(r.no_calibration_reason.find("too short for its sinusoid"), std::string::npos)
      << r.no_calibration_reason;

  const std::filesystem::path dir = testing::ScratchDir();
  const std::string csv = (dir / "c.csv").string();
  const testing::ProgramRun sim = testing::RunMagcal(
      "simulate -o '" + csv + "' --scale 1170,1030,1210 --field 0.5 --offset 100,-50,30 "
      "--noise 2 --sweep-deg 30 --samples-per-step 20 -q");
  ASSERT_EQ(sim.status, 0) << sim.err;
  const testing::ProgramRun run = testing::RunMagcal(
      "calibrate '" + csv + "' --field 0.5 --units gauss -q --json '" +
      (dir / "c.json").string() + "' --export px4 --export-file '" +
      (dir / "c.params").string() + "'");
  EXPECT_EQ(run.status, 3) << run.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "c.params"));
}

// 30 deg sweeps at 89 deg inclination: the sweeps' amplitudes disagree (and
// the sweeps are short); the closed form is weak, never a success.
TEST(Pipeline, ClosedFormOfDisagreeingSweepsIsWeak) {
  SimulatorOptions sim;
  sim.field.inclination_deg = 89.0;
  sim.sweep_deg = 30.0;
  sim.sensor.noise.setConstant(2.0);
  sim.samples_per_step = 20;
  const ClosedFormResult r =
      ComputeClosedForm(SimulateTurntable(sim), ClosedFormMethod::kSineFit);
  EXPECT_EQ(r.status, ClosedFormStatus::kWeak) << r.message;
}

TEST(Pipeline, SingleSweepHasNoCalibrationAndSaysWhy) {
  SimulatorOptions o;
  o.sweeps = "x";
  o.samples_per_step = 4;
  const Dataset data = SimulateTurntable(o);
  const CalibrateResults r = Calibrate(data);
  EXPECT_FALSE(r.calibration.has_value());
  EXPECT_NE(r.no_calibration_reason.find("single_sweep"), std::string::npos)
      << r.no_calibration_reason;
  EXPECT_FALSE(r.nonlinearity.has_value());
  EXPECT_TRUE(r.uncalibrated_nonlinearity.has_value());  // the raw figures
  const nlohmann::json j = cli::ToJson(r);
  EXPECT_TRUE(j.at("calibration").is_null());
  EXPECT_EQ(j.at("no_calibration_reason"), r.no_calibration_reason);
  EXPECT_TRUE(j.at("nonlinearity").is_null());
}

TEST(Pipeline, JsonViewEqualsTheProgramsJson) {
  const std::filesystem::path out = testing::ScratchDir() / "sample.json";
  const auto run = testing::RunMagcal("calibrate -q '" + SamplePath() +
                                      "' --method all --json '" + out.string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  CalibrateOptions all;
  all.method = CalibrationMethod::kAll;
  const CalibrateResults r = Calibrate(ReadCsv(SamplePath()), all);
  EXPECT_EQ(cli::ToJson(r).dump(2) + "\n", testing::ReadText(out));
}

}  // namespace
}  // namespace magcal
