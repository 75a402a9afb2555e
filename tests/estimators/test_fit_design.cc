// The norm fit's design test and its held parameters' shift (FitOptions::
// max_design_std_ratio, FitResult::design_std_ratio, held_offset_shift;
// docs/MATH.md section 5.6): the field near a turntable axis is `weak`, a
// smaller model's standard errors include what it holds.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "cli/calibrate.h"
#include "estimators/norm_fit/design.h"
#include "magcal/crlb.h"
#include "magcal/csv.h"
#include "magcal/fit.h"
#include "magcal/pipeline.h"
#include "magcal/simulator.h"
#include "magcal/units.h"
#include "test_util.h"

namespace magcal {
namespace {

using ::testing::HasSubstr;

constexpr double kField = 48.5;
constexpr double kNoise = 0.042;

// Scales that differ by several percent and rows tilted by 5-10 mrad (about
// 1 deg of non-orthogonality and misalignment), offsets of a few uT.
SensorModel TiltedSensor() {
  SensorModel s;
  Eigen::Matrix3d n;
  // clang-format off
  n << 1.0, 0.0087, -0.0061,
       0.0094, 1.0, 0.0072,
       -0.0053, 0.0101, 1.0;
  // clang-format on
  s.w = Eigen::Vector3d(1.0731, 0.9418, 1.1123).asDiagonal() * n;
  s.offset << 3.719, -1.284, 0.4517;
  s.noise.setConstant(kNoise);
  return s;
}

// The turntable axis vertical, the field `inclination_deg` out of the plane
// the table turns in: three sweeps of 1 deg steps, one sample each.
SimulatorOptions VerticalAxis(double inclination_deg, std::uint64_t seed) {
  SimulatorOptions sim;
  sim.sensor = TiltedSensor();
  sim.field.magnitude = kField;
  sim.field.axis_azimuth_deg = 0.0;
  sim.field.inclination_deg = 90.0 - inclination_deg;
  sim.samples_per_step = 1;
  sim.seed = seed;
  return sim;
}

FitResult FitGivenField(const Dataset& data, bool fallback = true) {
  FitOptions options;
  options.field_magnitude = kField;
  options.fallback = fallback;
  return FitCalibration(data, options);
}

TEST(FitDesign, FullCoverageIsAsGoodAsTheSphereAllows) {
  // Uniform directions: the offset's standard error is sigma sqrt(3 / N)
  // per axis up to the sensor's different scales, so the ratio is about 1.
  const FitResult r =
      FitGivenField(SimulateFreeRotation(TiltedSensor(), kField, 3000, 7));
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.message;
  EXPECT_GT(r.summary.design_std_ratio, 0.8);
  EXPECT_LT(r.summary.design_std_ratio, 1.6);
  EXPECT_EQ(r.design.held_offset_shift, Eigen::Vector3d::Zero());
}

TEST(FitDesign, RatioGrowsAsOneOverCosineSquaredAndIsWeakNearTheAxis) {
  // With the field I out of the turning plane, the circles the sweeps trace
  // have radius F cos(I): the offset across each sweep's plane is fixed by
  // the circle's centre, the one along its axis only by its curvature, so
  // its information falls as cos^2(I) relative to the rest and the
  // standard error grows as 1 / cos^2(I): ratio * cos^2(I) is the same at
  // every I (1.7-1.8 for this design and sensor from 70 to 80 deg; the law
  // is the limit near the axis, 12 % off at 60 deg).
  std::vector<double> products;
  for (double inclination : {70.0, 75.0, 80.0}) {
    const FitResult r =
        FitGivenField(SimulateTurntable(VerticalAxis(inclination, 3)));
    const double c = std::cos(inclination * kDegToRad);
    products.push_back(r.summary.design_std_ratio * c * c);
    EXPECT_EQ(r.model, FitModel::kFull)
        << inclination << ": " << r.model_reason;
    if (inclination < 77.0) {
      EXPECT_TRUE(r.IsSolutionUsable())
          << inclination << ": " << r.summary.message;
      EXPECT_LT(r.summary.design_std_ratio, 30.0);
    } else {
      // 80 deg: 1 / cos^2 = 33 times the ratio at 0 deg, above 30.
      EXPECT_EQ(r.summary.status, FitStatus::kWeak) << r.summary.message;
      EXPECT_GT(r.summary.design_std_ratio, 30.0);
      EXPECT_THAT(r.summary.message, HasSubstr("design_std_ratio"));
      EXPECT_THAT(r.summary.message, HasSubstr("known-angle fit"));
    }
  }
  for (double p : products) EXPECT_NEAR(p / products.front(), 1.0, 0.1);
}

TEST(FitDesign, ExpectedInformationAtTheEstimateIsTheBoundAtTheTruth) {
  // At 80 deg the observed and expected information differ by the noise's
  // spread out of the circles' planes; the expected one at the estimate,
  // points moved onto the fitted surface, is the bound at the truth to
  // first order in the estimate's error (here a few 1e-3 relative).
  const SimulatorOptions sim = VerticalAxis(80.0, 5);
  const Dataset data = SimulateTurntable(sim);
  const FitResult r = FitGivenField(data);
  ASSERT_TRUE(r.calibration.matrix.allFinite());
  std::vector<Eigen::Vector3d> points;
  for (const Step& s : data.steps) points.push_back(s.mean);
  const std::vector<Eigen::Vector3d> sigmas(points.size(),
                                            Eigen::Vector3d::Constant(kNoise));
  const internal::NormDesign d = internal::AssessNormDesign(
      points, sigmas, r.calibration, kField, FitModel::kFull);
  ASSERT_TRUE(d.evaluated);
  SimulatorOptions clean = sim;
  clean.sensor.noise.setZero();
  SensorModel truth = sim.sensor;
  const CramerRaoBound bound = NormOnlyBound(truth, SimulateTurntable(clean));
  ASSERT_TRUE(bound.IsSolutionUsable()) << bound.message;
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(d.offset_std(j) / bound.stddev.offset(j), 1.0, 0.05)
        << "axis " << j;
  }
  // sqrt(3 / sum 1 / sigma_n^2) with every sigma_n = sigma.
  EXPECT_NEAR(d.ideal_offset_std, kNoise * std::sqrt(3.0 / points.size()),
              1e-12);
}

TEST(FitDesign, FallbackModelsStandardErrorsIncludeWhatTheyHold) {
  // At 85 deg the full model is not determined and the fit falls back to
  // the diagonal one, which holds the ~1 deg non-orthogonality at 0: its
  // offset misses by about 0.8 uT against standard errors from the data of
  // 0.04 uT. With the held parameters' shift added the errors are within a
  // few standard errors; without it (the data's part alone) they are not.
  double worst_with = 0.0, worst_without = 0.0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    const SimulatorOptions sim = VerticalAxis(85.0, seed);
    const FitResult r = FitGivenField(SimulateTurntable(sim));
    ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.message;
    ASSERT_EQ(r.model, FitModel::kDiagonal) << r.model_reason;
    ASSERT_TRUE(r.uncertainty.covariance_ok);
    const Eigen::Vector3d error =
        (r.gauge_free.offset - sim.sensor.offset).cwiseAbs();
    const Eigen::Vector3d data_part = (r.uncertainty.offset_std.cwiseAbs2() -
                                       r.design.held_offset_shift.cwiseAbs2())
                                          .cwiseSqrt();
    worst_with = std::max(
        worst_with, error.cwiseQuotient(r.uncertainty.offset_std).maxCoeff());
    worst_without =
        std::max(worst_without, error.cwiseQuotient(data_part).maxCoeff());
    bool warned = false;
    for (const std::string& w : magcal::testing::Messages(r.summary.warnings)) {
      warned = warned ||
               w.find("offset rests on what it holds") != std::string::npos;
    }
    EXPECT_TRUE(warned);
    EXPECT_THAT(magcal::testing::Codes(r.summary.warnings),
                ::testing::Contains(WarningCode::kWeakDesign));
  }
  EXPECT_LT(worst_with, 3.0);
  EXPECT_GT(worst_without, 10.0);
}

TEST(FitDesign, HeldShiftBoundsANoiseFreeModelError) {
  // Noise-free: a sensor off the diagonal model by 0.2 deg in one entry of
  // M. The diagonal fit's offset error is the linearized shift of that one
  // direction, 0.2 of its 1 deg shift, which is at most the quadrature sum
  // over the three held directions (held_offset_shift); second-order terms
  // are (0.2 deg)^2 smaller.
  SimulatorOptions sim = VerticalAxis(70.0, 1);
  sim.sensor.noise.setZero();
  Eigen::Matrix3d m = Eigen::Vector3d(0.93, 1.06, 0.9).asDiagonal();
  m(0, 1) = std::tan(0.2 * kDegToRad) * m.diagonal().mean();
  sim.sensor.w = m.inverse();
  FitOptions options;
  options.field_magnitude = kField;
  options.model = FitModel::kDiagonal;
  options.fallback = false;
  const FitResult r = FitCalibration(SimulateTurntable(sim), options);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.message;
  const Eigen::Vector3d error =
      (r.gauge_free.offset - sim.sensor.offset).cwiseAbs();
  EXPECT_GT(error.maxCoeff(), 1e-3);  // the held entry does move the offset
  for (int j = 0; j < 3; ++j)
    EXPECT_LE(error(j), 0.2 * r.design.held_offset_shift(j) * 1.02);
}

std::string SharedData(const std::string& name) {
  return testing::RealDataPath(name);
}

TEST(FitDesignRealData, HandHeldSphereModelSaysWhatItsOffsetRestsOn) {
  const std::string path = SharedData("fusion-xio/sensor_data.csv");
  if (!std::ifstream(path).good()) {
    GTEST_SKIP() << "shared data not found: " << path << " (MAGCAL_DATA_DIR)";
  }
  ReadOptions read;
  read.field_columns = {"Magnetometer X (uT)", "Magnetometer Y (uT)",
                        "Magnetometer Z (uT)"};
  const cli::CalibrateOutput out =
      cli::RunCalibrate(ReadCsv(path, read), CalibrateOptions());
  ASSERT_TRUE(out.results.fit.has_value());
  const FitResult& f = *out.results.fit;
  // Weak: the data contradict the sphere (held_misfit; test_fit_model.cc
  // FusionHandHeldFallsBackToTheSphere). What it holds is still reported.
  EXPECT_EQ(f.summary.status, FitStatus::kWeak) << f.summary.message;
  EXPECT_EQ(f.model, FitModel::kSphere);
  // One-sided tilt: the sphere's offset moves by several tenths of a uT per
  // 1 % of sensitivity difference, many times its standard error from the
  // data (0.05-0.09 uT); the reported standard errors include it.
  EXPECT_GT(f.design.held_offset_shift.minCoeff(), 0.2);
  for (int j = 0; j < 3; ++j)
    EXPECT_GE(f.uncertainty.offset_std(j), f.design.held_offset_shift(j));
  EXPECT_GT(f.summary.design_std_ratio, 1.0);
  EXPECT_LT(f.summary.design_std_ratio, 30.0);
  bool warned = false;
  for (const std::string& w : magcal::testing::Messages(out.results.warnings)) {
    warned = warned ||
             w.rfind("fit: the sphere model's offset rests on what it holds",
                     0) == 0;
  }
  EXPECT_TRUE(warned);
  EXPECT_THAT(magcal::testing::Codes(out.results.warnings),
              ::testing::Contains(WarningCode::kWeakDesign));
  const nlohmann::json& j = out.json.at("fit");
  ASSERT_EQ(j.at("held_offset_shift").size(), 3u);
  EXPECT_NEAR(j.at("held_offset_shift")[0].get<double>(),
              f.design.held_offset_shift(0), 1e-12);
  EXPECT_NEAR(j.at("design_std_ratio").get<double>(),
              f.summary.design_std_ratio, 1e-12);
}

}  // namespace
}  // namespace magcal
