// The current-interference fit (magcal/current_compensation.h): k recovered
// noise-free and within its standard errors in noise, the standard errors
// against their formula, the named failures, the current at the samples'
// times, the logs' battery current read back, and the firmwares' formulas
// applied to the exported coefficients.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "magcal/current_compensation.h"
#include "magcal/ellipsoid_fit.h"
#include "magcal/firmware_export.h"
#include "magcal/flight_log.h"
#include "magcal/simulator.h"
#include "test_util.h"

namespace magcal {
namespace {

constexpr double kField = 0.48371;                          // gauss
const Eigen::Vector3d kPerAmp(0.00213, -0.00141, 0.00087);  // gauss/A

struct Recording {
  std::vector<Eigen::Vector3d> readings;
  std::vector<double> current;
  SensorModel truth;
};

// A compass tumbled with the current of VehicleOptions (0 to max_a A).
Recording Simulate(double noise, long long count, double max_a,
                   std::uint64_t seed) {
  Recording r;
  r.truth = testing::NonDiagonalSensor();
  r.truth.offset = Eigen::Vector3d(0.137, -0.213, 0.0745);
  r.truth.noise = Eigen::Vector3d::Constant(noise);
  VehicleOptions v;
  v.compasses = {r.truth};
  v.field_magnitude = kField;
  v.count = count;
  v.seed = seed;
  v.current_max_a = max_a;
  v.current_per_amp = {kPerAmp};
  SimulateVehicleSamples(v, [&](const VehicleSample& s) {
    r.readings.push_back(s.compasses[0]);
    r.current.push_back(s.current_a);
  });
  return r;
}

Calibration Start(const Recording& r) {
  EllipsoidFitOptions o;
  o.field_magnitude = kField;
  const EllipsoidFitResult e = FitEllipsoid(r.readings, o);
  EXPECT_TRUE(e.IsSolutionUsable()) << e.message;
  return e.calibration;
}

TEST(CurrentFit, NoiseFreeRecoversTheInterferenceAndTheCalibration) {
  const Recording r = Simulate(0.0, 600, 41.3, 5);
  const CurrentFitResult f =
      FitCurrentInterference(r.readings, r.current, Start(r), kField);
  ASSERT_EQ(f.status, CurrentFitStatus::kDetermined) << f.message;
  EXPECT_EQ(f.samples, 600u);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(f.per_amp(j), kPerAmp(j), 1e-9);
  // The offset at zero current and the sensor's gauge-free shape.
  const GaugeFreeParameters fit = GaugeFree(f.calibration);
  const GaugeFreeParameters truth =
      GaugeFreeFromSensor(r.truth.w, r.truth.offset);
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(fit.offset(j), truth.offset(j), 1e-9);
    EXPECT_NEAR(fit.sensitivity(j), truth.sensitivity(j), 1e-9);
  }
  EXPECT_LT(f.norm_rms_with, 1e-9);
  EXPECT_GT(f.norm_rms_without, 1e-3);  // the current's field, unmodelled
  EXPECT_TRUE(f.significant);
}

// Noise sigma per axis, N samples, a current of standard deviation s_I:
// each residual sees k along the field's direction u_i only, so the
// information on k_j is about sum_i c_i^2 (u_ij)^2 / sigma^2 = N s_I^2 /
// (3 sigma^2) (W near the identity, u uniform on the sphere), SE(k_j) =
// sigma sqrt(3) / (s_I sqrt(N)). Over 8 seeds the error is within 3.5 SE
// (each axis: two-sided p about 5e-4) and the SE within 25 % of the
// formula (the matrix W scales the information by up to 12 %).
TEST(CurrentFit, NoisyEstimatesLieWithinTheirStandardErrors) {
  const double sigma = 5e-4;
  const long long n = 3000;
  for (std::uint64_t seed = 21; seed < 29; ++seed) {
    const Recording r = Simulate(sigma, n, 38.5, seed);
    CurrentFitOptions o;
    o.inclination_deg = 63.5;
    const CurrentFitResult f =
        FitCurrentInterference(r.readings, r.current, Start(r), kField, o);
    ASSERT_EQ(f.status, CurrentFitStatus::kDetermined) << f.message;
    const double formula =
        sigma * std::sqrt(3.0) / (f.current_std_a * std::sqrt(double(n)));
    for (int j = 0; j < 3; ++j) {
      EXPECT_LT(std::abs(f.per_amp(j) - kPerAmp(j)), 3.5 * f.standard_error(j))
          << "seed " << seed << " axis " << j;
      EXPECT_NEAR(f.standard_error(j), formula, 0.25 * formula)
          << "seed " << seed << " axis " << j;
    }
    // The heading error without: |M k| (I_max - I_mean) against H = F cos
    // 63.5 deg; with: the standard errors' share, far below it.
    EXPECT_TRUE(f.horizontal_known);
    EXPECT_GT(f.heading_error_without_deg, 5.0);
    EXPECT_LT(f.heading_error_with_deg, 0.1);
    EXPECT_LT(f.norm_rms_with, 1.2 * sigma);
  }
}

TEST(CurrentFit, AConstantCurrentIsUnexcitedNotANumber) {
  Recording r = Simulate(5e-4, 800, 30.0, 3);
  for (double& c : r.current) c = 17.25;
  const CurrentFitResult f =
      FitCurrentInterference(r.readings, r.current, Start(r), kField);
  EXPECT_EQ(f.status, CurrentFitStatus::kUnexcited);
  EXPECT_EQ(std::string(ToString(f.status)), "current_unexcited");
  EXPECT_EQ(f.per_amp, Eigen::Vector3d::Zero());
  EXPECT_NE(f.message.find("does not vary"), std::string::npos) << f.message;
}

TEST(CurrentFit, TooFewSamplesAndMismatchedSizes) {
  Recording r = Simulate(5e-4, 200, 30.0, 4);
  std::vector<double> current(r.current.size(),
                              std::numeric_limits<double>::quiet_NaN());
  for (int i = 0; i < 20; ++i) current[i] = r.current[i];
  const CurrentFitResult f =
      FitCurrentInterference(r.readings, current, Start(r), kField);
  EXPECT_EQ(f.status, CurrentFitStatus::kTooFewSamples);
  EXPECT_EQ(f.samples, 20u);
  current.pop_back();
  EXPECT_THROW(FitCurrentInterference(r.readings, current, Start(r), kField),
               std::invalid_argument);
}

TEST(CurrentAtSamples, LinearBetweenReadingsNoneOutsideThemOrBeyondTheGap) {
  const std::vector<BatteryReading> battery = {
      {1.0, 10.0}, {2.0, 20.0}, {10.0, 30.0}};
  const std::vector<double> at = CurrentAtSamples(
      {0.5, 1.25, 2.0, 3.5, 6.0, 11.5, 13.0, std::nan("")}, battery, 2.0);
  EXPECT_TRUE(std::isnan(at[0]));  // before the first: not known
  EXPECT_DOUBLE_EQ(at[1], 12.5);  // a quarter of the way
  EXPECT_DOUBLE_EQ(at[2], 20.0);
  EXPECT_DOUBLE_EQ(at[3], 21.875);  // 1.5 s after a reading, 6.5 s before
  EXPECT_TRUE(std::isnan(at[4]));   // 4 s from both: beyond the 2 s gap
  EXPECT_TRUE(std::isnan(at[5]));   // after the last: not known
  EXPECT_TRUE(std::isnan(at[6]));
  EXPECT_TRUE(std::isnan(at[7]));
}

TEST(RemoveCurrentInterference, TakesKIOutAndLeavesOutSamplesWithoutCurrent) {
  std::vector<Sample> s(3);
  for (int i = 0; i < 3; ++i) s[i].b = Eigen::Vector3d(0.1 * i, 0.2, -0.3);
  const std::size_t dropped =
      RemoveCurrentInterference(kPerAmp, {2.0, std::nan(""), -1.5}, &s);
  EXPECT_EQ(dropped, 1u);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_TRUE(s[0].b.isApprox(Eigen::Vector3d(0.0, 0.2, -0.3) - 2.0 * kPerAmp));
  EXPECT_TRUE(s[1].b.isApprox(Eigen::Vector3d(0.2, 0.2, -0.3) + 1.5 * kPerAmp));
}

TEST(BatteryCurrent, ReadBackFromBothLogFormats) {
  std::ostringstream ulog;
  {
    ULogWriter w(ulog, {}, 50.0, false, false, {}, true);
    Sample s;
    s.b = Eigen::Vector3d(0.2, -0.1, 0.4);
    w.Write(s);
    w.WriteBattery(12.75);
    w.Write(s);
    w.WriteBattery(-1.0);  // PX4's "not measured": left out
    w.Write(s);
    w.WriteBattery(3.5);
  }
  std::istringstream uin(ulog.str());
  const FlightLog u = ReadULog(uin, "battery.ulg");
  ASSERT_EQ(u.battery.size(), 2u);
  EXPECT_DOUBLE_EQ(u.battery[0].current_a, 12.75);
  EXPECT_DOUBLE_EQ(u.battery[0].t_s, 0.0);
  EXPECT_DOUBLE_EQ(u.battery[1].current_a, 3.5);
  EXPECT_DOUBLE_EQ(u.battery[1].t_s, 0.04);

  std::ostringstream df;
  {
    DataFlashWriter w(df, {}, 100.0);
    w.WriteMag(0, Eigen::Vector3d(200, -100, 400));
    w.WriteBattery(8.25);
    w.WriteMag(0, Eigen::Vector3d(200, -100, 400));
    w.WriteBattery(9.5);
  }
  std::istringstream din(df.str());
  const FlightLog d = ReadDataFlash(din, "battery.bin");
  ASSERT_EQ(d.battery.size(), 2u);
  EXPECT_DOUBLE_EQ(d.battery[0].current_a, 8.25);
  EXPECT_DOUBLE_EQ(d.battery[1].current_a, 9.5);
  EXPECT_NEAR(d.battery[1].t_s, 0.01, 1e-12);
}

// The exported coefficients put through each firmware's own formula give
// back the true field's magnitude for readings with the current's field in
// them: PX4 S ((b + (I / 1000) comp) - offset) (Magnetometer::Correct),
// ArduPilot D (b + OFS) + mot I (correct_field).
TEST(CurrentExport, EachFirmwaresFormulaTakesTheCurrentsFieldOut) {
  SensorModel truth = testing::NonDiagonalSensor();
  truth.offset = Eigen::Vector3d(0.137, -0.213, 0.0745);
  ExportInput in;
  in.calibration.matrix = truth.w.inverse();
  in.calibration.offset = truth.offset;
  in.units = FieldUnits::kGauss;
  in.field_magnitude = kField;
  in.field_given = true;
  in.has_current_compensation = true;
  in.current_per_amp = kPerAmp;
  const Eigen::Vector3d u = Eigen::Vector3d(0.31, -0.77, 0.56).normalized();
  const double current = 23.7;
  const Eigen::Vector3d b =
      truth.w * (u * kField) + truth.offset + kPerAmp * current;  // gauss
  const char axes[3] = {'X', 'Y', 'Z'};

  ExportOptions px4;
  px4.format = ExportFormat::kPx4;
  px4.instance = 2;
  auto v = testing::FirmwareValues(ExportCalibration(in, px4).text);
  ASSERT_EQ(v.count("CAL_MAG2_XCOMP"), 1u);
  EXPECT_EQ(v.at("CAL_MAG_COMP_TYP"), 2.0);
  Eigen::Matrix3d s;
  Eigen::Vector3d off, comp;
  for (int j = 0; j < 3; ++j) {
    off(j) = v.at(std::string("CAL_MAG2_") + axes[j] + "OFF");
    s(j, j) = v.at(std::string("CAL_MAG2_") + axes[j] + "SCALE");
    comp(j) = v.at(std::string("CAL_MAG2_") + axes[j] + "COMP");
  }
  s(0, 1) = s(1, 0) = v.at("CAL_MAG2_XODIAG");
  s(0, 2) = s(2, 0) = v.at("CAL_MAG2_YODIAG");
  s(1, 2) = s(2, 1) = v.at("CAL_MAG2_ZODIAG");
  // Nine digits in the file: 1e-8 relative.
  EXPECT_NEAR((s * ((b + current / 1000.0 * comp) - off)).norm(), kField, 1e-7);
  // Without the compensation the field is off by |S k I|, some 0.05 gauss.
  EXPECT_GT(std::abs((s * (b - off)).norm() - kField), 1e-2);

  ExportOptions ap;
  ap.format = ExportFormat::kArduPilot;
  ap.instance = 1;
  v = testing::FirmwareValues(ExportCalibration(in, ap).text);
  EXPECT_EQ(v.at("COMPASS_MOTCT"), 2.0);
  Eigen::Matrix3d d;
  Eigen::Vector3d ofs, mot;
  for (int j = 0; j < 3; ++j) {
    ofs(j) = v.at(std::string("COMPASS_OFS2_") + axes[j]);
    d(j, j) = v.at(std::string("COMPASS_DIA2_") + axes[j]);
    mot(j) = v.at(std::string("COMPASS_MOT2_") + axes[j]);
  }
  d(0, 1) = d(1, 0) = v.at("COMPASS_ODI2_X");
  d(0, 2) = d(2, 0) = v.at("COMPASS_ODI2_Y");
  d(1, 2) = d(2, 1) = v.at("COMPASS_ODI2_Z");
  const Eigen::Vector3d b_mg = 1e3 * b;
  EXPECT_NEAR((d * (b_mg + ofs) + mot * current).norm(), 1e3 * kField, 1e-4);

  // Two compasses in one file: the type once.
  ExportOptions px4_0 = px4;
  px4_0.instance = 0;
  const std::string joined =
      JoinExports(ExportFormat::kPx4,
                  {ExportCalibration(in, px4), ExportCalibration(in, px4_0)});
  const std::size_t first = joined.find("CAL_MAG_COMP_TYP");
  EXPECT_NE(first, std::string::npos);
  EXPECT_EQ(joined.find("CAL_MAG_COMP_TYP", first + 1), std::string::npos);
  EXPECT_NE(joined.find("CAL_MAG0_XCOMP"), std::string::npos);
}

}  // namespace
}  // namespace magcal
