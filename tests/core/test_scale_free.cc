// Scale-free numerics (issue 13 item 4): the same recording in other units
// (mT, nT, raw counts, values near 1e-150 and 1e150) gives the same
// calibration in its units: with readings b' = s b, the calibration of eq 1
// is M' = M / s, o' = s o (F fixed to 1 or given in field units). A status
// is the same at every scale, and no message carries a solver's pointer,
// nan or inf.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "magcal/calibration.h"
#include "magcal/csv.h"
#include "magcal/pipeline.h"
#include "magcal/simulator.h"

namespace magcal {
namespace {

SensorModel Sensor() {
  SensorModel s;
  s.w << 1.0412, 0.0237, -0.0161,  //
      -0.0094, 0.9633, 0.0318,      //
      0.0127, -0.0205, 1.0186;
  s.offset << 13.39, -1.92, 7.55;
  s.noise = Eigen::Vector3d(0.051, 0.047, 0.056);
  return s;
}

Dataset Scaled(Dataset d, double s) {
  for (Step& step : d.steps) {
    step.mean *= s;
    step.stddev *= s;
  }
  for (Sample& x : d.samples) x.b *= s;
  return d;
}

// The relative difference of two calibrations of the same data, the second
// at readings scaled by s: |M - s M'| / |M| and |o - o' / s| / |o|.
double Difference(const Calibration& a, const Calibration& b, double s) {
  const double dm = (a.matrix - s * b.matrix).norm() / a.matrix.norm();
  const double doff = (a.offset - b.offset / s).norm() / a.offset.norm();
  return std::max(dm, doff);
}

bool Leaks(const std::string& text) {
  static const std::regex kLeak("0x[0-9a-fA-F]+|\\bnan\\b|\\binf\\b",
                                std::regex::icase);
  return std::regex_search(text, kLeak);
}

// `tolerance`: noise-free data, 1e-9 (the fits converge to rounding); noisy
// data, 1e-8: the fits stop on a relative cost change of 1e-12 (norm fit),
// where the parameters are still about 1e-6 of their standard errors from
// the minimum (a cost change c moves them by sqrt(2 c cost) standard
// errors), about 1e-9 of their size at the noise below.
void ExpectSameAtEveryScale(const Dataset& base, CalibrationMethod method,
                            double tolerance) {
  CalibrateOptions o;
  o.method = method;
  o.fit.bias_correction = BiasCorrection::kNone;
  const CalibrateResults ref = Calibrate(base, o);
  ASSERT_TRUE(ref.calibration.has_value()) << ref.no_calibration_reason;
  // nT from uT, mT, 2^24 counts over 57 units, and near the ends of the
  // double range that squares and products of readings still allow.
  for (const double s : {1e3, 1e-3, 16777216.0 / 57.0, 1e-150, 1e150}) {
    char trace[96];
    std::snprintf(trace, sizeof trace, "scale %g, method %s", s, ToString(method));
    SCOPED_TRACE(trace);
    const CalibrateResults r = Calibrate(Scaled(base, s), o);
    ASSERT_TRUE(r.calibration.has_value()) << r.no_calibration_reason;
    EXPECT_EQ(r.calibration->method, ref.calibration->method);
    EXPECT_LT(Difference(ref.calibration->calibration, r.calibration->calibration, s),
              tolerance);
    for (const Warning& w : r.warnings)
      EXPECT_FALSE(Leaks(w.message)) << w.message;
  }
}

Dataset Turntable(bool noisy) {
  SimulatorOptions t;
  t.sensor = Sensor();
  if (!noisy) t.sensor.noise.setZero();
  t.step_deg = 4.0;
  t.samples_per_step = 8;
  t.seed = 20261215;
  return SimulateTurntable(t);
}

Dataset FreeRotation(bool noisy) {
  SensorModel sensor = Sensor();
  if (!noisy) sensor.noise.setZero();
  return SimulateFreeRotation(sensor, 48.5, 2000, 31);
}

TEST(ScaleFree, TurntableCalibrationIsTheSameInAnyUnits) {
  for (const CalibrationMethod m :
       {CalibrationMethod::kFit, CalibrationMethod::kTurntable, CalibrationMethod::kAll}) {
    ExpectSameAtEveryScale(Turntable(false), m, 1e-9);
    ExpectSameAtEveryScale(Turntable(true), m, 1e-8);
  }
}

TEST(ScaleFree, FreeRotationCalibrationIsTheSameInAnyUnits) {
  for (const CalibrationMethod m : {CalibrationMethod::kFit, CalibrationMethod::kEllipsoid}) {
    ExpectSameAtEveryScale(FreeRotation(false), m, 1e-9);
    ExpectSameAtEveryScale(FreeRotation(true), m, 1e-8);
  }
}

// With the field given in the readings' units (F' = s F: the recording and
// the field both in nT, say), M is the same and o' = s o; also for the
// offset-only model, which holds M = I.
TEST(ScaleFree, GivenFieldInTheSameUnitsGivesTheSameMatrix) {
  for (const FitModel model : {FitModel::kFull, FitModel::kOffsetOnly}) {
    const Dataset base = FreeRotation(false);
    CalibrateOptions o;
    o.method = CalibrationMethod::kFit;
    o.fit.bias_correction = BiasCorrection::kNone;
    o.fit.model = model;
    o.field_magnitude = 48.5;
    const CalibrateResults ref = Calibrate(base, o);
    ASSERT_TRUE(ref.calibration.has_value()) << ref.no_calibration_reason;
    for (const double s : {1e3, 1e-150, 1e150}) {
      CalibrateOptions scaled = o;
      scaled.field_magnitude = 48.5 * s;
      const CalibrateResults r = Calibrate(Scaled(base, s), scaled);
      ASSERT_TRUE(r.calibration.has_value()) << s << ": " << r.no_calibration_reason;
      const Calibration& a = ref.calibration->calibration;
      const Calibration& b = r.calibration->calibration;
      EXPECT_LT((a.matrix - b.matrix).norm() / a.matrix.norm(), 1e-9) << s;
      EXPECT_LT((a.offset - b.offset / s).norm() / a.offset.norm(), 1e-9) << s;
    }
  }
}

// The same checks on data from a small simulator of this test's own (not
// the library's): the field's direction u uniform on the sphere (normal
// deviates normalised), b = W F u + o + noise, std::mt19937_64.
Dataset IndependentFreeRotation(double noise, int n, std::uint64_t seed) {
  const SensorModel sensor = Sensor();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Dataset d;
  d.kind = DataKind::kFreeRotation;
  d.source = "independent";
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d u(normal(rng), normal(rng), normal(rng));
    u.normalize();
    Sample s;
    s.b = sensor.w * (48.5 * u) + sensor.offset;
    for (int j = 0; j < 3; ++j) s.b(j) += noise * normal(rng);
    d.samples.push_back(s);
  }
  return d;
}

TEST(ScaleFree, IndependentlySimulatedDataGiveTheSameCalibration) {
  ExpectSameAtEveryScale(IndependentFreeRotation(0.0, 1500, 5), CalibrationMethod::kFit, 1e-9);
  ExpectSameAtEveryScale(IndependentFreeRotation(0.05, 1500, 6), CalibrationMethod::kFit, 1e-8);
  // Noise-free, the calibration is the truth: |M (b - o)| = 1 with F
  // unknown, so M W 48.5 is orthogonal: M^T M = (W W^T)^-1 / 48.5^2, and o,
  // at every scale.
  const Dataset base = IndependentFreeRotation(0.0, 1500, 5);
  const SensorModel sensor = Sensor();
  const Eigen::Matrix3d gram = (sensor.w * sensor.w.transpose()).inverse() / (48.5 * 48.5);
  for (const double s : {1.0, 1e3, 1e-150, 1e150}) {
    CalibrateOptions o;
    o.method = CalibrationMethod::kFit;
    const CalibrateResults r = Calibrate(Scaled(base, s), o);
    ASSERT_TRUE(r.calibration.has_value()) << r.no_calibration_reason;
    const Calibration& c = r.calibration->calibration;
    const Eigen::Matrix3d g = c.matrix.transpose() * c.matrix * s * s;
    EXPECT_LT((g - gram).norm() / gram.norm(), 1e-9) << s;
    EXPECT_LT((c.offset / s - sensor.offset).norm() / sensor.offset.norm(), 1e-9) << s;
  }
}

// The whole double range through the reader (issue 28 item 6): the same
// recording written at readings times f and read back gives the same
// calibration (M' = M / f, o' = f o), the same noise (times f) and the same
// ellipsoid sensitivities (times f), wherever the readings are normal
// doubles: the step accumulator, the noise pooling, the coverage, the
// ellipsoid fit and the gauge-free parameters divide by a power of two
// before they square. Tolerance 1e-8: the noisy fits' stopping rule (above);
// the written values round at 1e-17.
Dataset ReadAtScale(const std::vector<Sample>& samples, double f) {
  std::vector<Sample> scaled = samples;
  for (Sample& x : scaled) x.b *= f;
  std::ostringstream out;
  WriteSamplesCsv(out, scaled);
  std::istringstream in(out.str());
  return ReadCsv(in, "scaled.csv");
}

TEST(ScaleFree, WholeDoubleRangeThroughTheReader) {
  SimulatorOptions sim;
  sim.sensor = Sensor();
  sim.step_deg = 10.0;
  sim.samples_per_step = 5;
  sim.keep_samples = true;
  sim.field.axis_azimuth_deg = 70.0;
  const std::vector<Sample> table = SimulateTurntable(sim).samples;
  const std::vector<Sample> free = SimulateFreeRotation(Sensor(), 48.5, 2000, 31).samples;
  double largest = 0.0;
  for (const Sample& x : free) largest = std::max(largest, x.b.cwiseAbs().maxCoeff());
  CalibrateOptions options;
  options.method = CalibrationMethod::kAll;
  const CalibrateResults table1 = Calibrate(ReadAtScale(table, 1.0), options);
  const CalibrateResults free1 = Calibrate(ReadAtScale(free, 1.0), options);
  ASSERT_TRUE(table1.calibration && free1.calibration && table1.ellipsoid && free1.ellipsoid);
  struct Case {
    const std::vector<Sample>* samples;
    const CalibrateResults* base;
    double f;
  };
  const Case cases[] = {{&table, &table1, 1e160},  {&table, &table1, 1e-170},
                        {&table, &table1, 1e120},  {&table, &table1, 1e-120},
                        {&table, &table1, 1e300},  {&free, &free1, 1e300},
                        {&free, &free1, 1e-300},   {&free, &free1, 1.7e308 / largest}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.f);
    const CalibrateResults r = Calibrate(ReadAtScale(*c.samples, c.f), options);
    ASSERT_TRUE(r.calibration.has_value()) << r.no_calibration_reason;
    EXPECT_EQ(r.calibration->method, c.base->calibration->method);
    EXPECT_LT(Difference(c.base->calibration->calibration, r.calibration->calibration, c.f),
              1e-8);
    ASSERT_TRUE(r.ellipsoid.has_value());
    ASSERT_TRUE(r.ellipsoid->IsSolutionUsable()) << r.ellipsoid->message;
    const Eigen::Vector3d sens = GaugeFree(r.ellipsoid->calibration).sensitivity / c.f;
    const Eigen::Vector3d sens1 = GaugeFree(c.base->ellipsoid->calibration).sensitivity;
    EXPECT_LT((sens - sens1).norm() / sens1.norm(), 1e-8);
    if (c.base->noise.valid()) {
      ASSERT_TRUE(r.noise.valid());
      EXPECT_LT((r.noise.per_channel / c.f - c.base->noise.per_channel).norm() /
                    c.base->noise.per_channel.norm(),
                1e-12);
    }
  }
  // Subnormal readings: the calibration onto F = 1 is beyond the doubles,
  // and that is said, not written as infinities.
  const CalibrateResults tiny = Calibrate(ReadAtScale(free, 1e-311), CalibrateOptions());
  EXPECT_FALSE(tiny.calibration.has_value());
  EXPECT_NE(tiny.no_calibration_reason.find("not representable"), std::string::npos)
      << tiny.no_calibration_reason;
}

}  // namespace
}  // namespace magcal
