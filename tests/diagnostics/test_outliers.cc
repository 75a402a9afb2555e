// Gross outliers (docs/MATH.md section 2.9): found before and after the fit
// by residuals against a median-based scale, named by their file line, and
// left out, so that the calibration is the one of the data without them.
#include "diagnostics/outliers.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cli/calibrate.h"
#include "magcal/csv.h"
#include "magcal/pipeline.h"
#include "magcal/simulator.h"
#include "test_util.h"

namespace magcal {
namespace {

using ::testing::HasSubstr;

// The sensor of issue 28 item 3: not diagonal, offsets of tens of uT.
SensorModel Item3Sensor(double noise) {
  SensorModel s;
  s.w << 1.0731, 0.0213, -0.0147, 0.0089, 0.9418, 0.0311, -0.0262, 0.0175, 1.1123;
  s.offset << 13.7, -21.3, 7.45;
  s.noise.setConstant(noise);
  return s;
}

// The largest |offset - truth| / offset_std of a calibration's fit.
double WorstZ(const Eigen::Vector3d& offset, const Eigen::Vector3d& std,
              const Eigen::Vector3d& truth) {
  return (offset - truth).cwiseQuotient(std).cwiseAbs().maxCoeff();
}

std::set<std::size_t> Lines(const CalibrateResults& r) {
  std::set<std::size_t> lines;
  for (const OutlierPoint& p : r.outliers) lines.insert(p.line);
  return lines;
}

TEST(Outliers, ThresholdIsTheBonferroniNormalQuantile) {
  for (const std::size_t n : {1u, 10u, 1000u, 100000u}) {
    const double t = internal::OutlierThreshold(n, 0.01);
    // P(|z| > t) = erfc(t / sqrt 2) = alpha / n.
    EXPECT_NEAR(std::erfc(t / std::sqrt(2.0)) * static_cast<double>(n) / 0.01, 1.0, 1e-9) << n;
  }
  EXPECT_NEAR(internal::OutlierThreshold(1000, 0.01), 4.417, 1e-3);
}

// Noise-free data: no point is an outlier (the scale's floor at the
// readings' rounding level).
TEST(Outliers, NoiseFreeDataFlagNothing) {
  SimulatorOptions sim;
  sim.sensor = Item3Sensor(0.0);
  sim.step_deg = 5.0;
  EXPECT_TRUE(internal::FlagTurntableSteps(SimulateTurntable(sim)).empty());
  const Dataset free = SimulateFreeRotation(Item3Sensor(0.0), 48.5, 1000, 3);
  EXPECT_TRUE(internal::FlagFarSamples(free).empty());
}

// Turntable, 50 seeds: 1 to 5 stray steps of one kind each (a reading of
// zero, a saturated one, a step of sweep x labelled z at its angle) placed
// between the steps of the 70 deg inclination test. Every one is named by
// its line and left out: the calibrations are those of the clean data (the
// known-angle and the norm fit's offsets to 1e-9 of their standard errors),
// and the offsets lie within 3 standard errors as often as the clean data's
// do: at least 99 % of the trials' axes (3 sigma leaves 0.27 % per axis).
TEST(Outliers, TurntableStrayStepsAreNamedAndLeftOut) {
  CalibrateOptions options;
  options.method = CalibrationMethod::kAll;
  int axes = 0, beyond = 0, clean_flags = 0;
  for (std::uint64_t seed = 1; seed <= 50; ++seed) {
    SimulatorOptions sim;
    sim.sensor = Item3Sensor(0.05);
    sim.field.inclination_deg = 70.0;
    sim.field.axis_azimuth_deg = 0.0;
    sim.step_deg = 5.0;
    sim.samples_per_step = 10;
    sim.seed = seed;
    const Dataset clean = SimulateTurntable(sim);
    Dataset dirty = clean;
    std::mt19937_64 rng(seed);
    const int count = 1 + static_cast<int>(seed % 5);
    const int kind = static_cast<int>(seed % 3);
    std::set<std::size_t> inserted;
    for (int k = 0; k < count; ++k) {
      Step bad;
      bad.count = 1;
      bad.first_line = 900000 + static_cast<std::size_t>(k);
      const std::size_t at = 1 + rng() % (dirty.steps.size() - 1);
      if (kind == 0) {
        bad.sweep = Sweep::kZ;
        bad.angle_deg = 200.5;
        bad.mean.setZero();
      } else if (kind == 1) {
        bad.sweep = Sweep::kY;
        bad.angle_deg = 35.0;
        bad.mean.setConstant(32767.0);
      } else {
        const Step& x = clean.steps[rng() % 72];  // a step of sweep x
        bad = x;
        bad.sweep = Sweep::kZ;
        bad.first_line = 900000 + static_cast<std::size_t>(k);
      }
      // Between two steps of other angles, so that it stays a step of its own.
      if (dirty.steps[at - 1].sweep == bad.sweep &&
          dirty.steps[at - 1].angle_deg == bad.angle_deg) {
        continue;
      }
      dirty.steps.insert(dirty.steps.begin() + static_cast<std::ptrdiff_t>(at), bad);
      inserted.insert(bad.first_line);
    }
    const CalibrateResults a = Calibrate(clean, options);
    const CalibrateResults b = Calibrate(dirty, options);
    ASSERT_TRUE(a.turntable && b.turntable && a.fit && b.fit);
    clean_flags += static_cast<int>(a.outliers.size());
    const std::set<std::size_t> named = Lines(b);
    for (std::size_t line : inserted) EXPECT_EQ(named.count(line), 1u) << "seed " << seed;
    EXPECT_EQ(b.outliers.size(), inserted.size() + a.outliers.size()) << "seed " << seed;
    ASSERT_TRUE(b.turntable->IsSolutionUsable()) << b.turntable->summary.message;
    const Eigen::Vector3d std = a.turntable->uncertainty.offset_std;
    EXPECT_TRUE(testing::EigenNear(Eigen::Vector3d((b.turntable->offset - a.turntable->offset)
                                                       .cwiseQuotient(std)),
                                   Eigen::Vector3d::Zero(), 1e-9))
        << "seed " << seed;
    EXPECT_TRUE(testing::EigenNear(
        Eigen::Vector3d((b.fit->calibration.offset - a.fit->calibration.offset)
                            .cwiseQuotient(a.fit->uncertainty.offset_std)),
        Eigen::Vector3d::Zero(), 1e-9))
        << "seed " << seed;
    for (int j = 0; j < 3; ++j) {
      ++axes;
      beyond += std::abs(b.turntable->offset(j) - sim.sensor.offset(j)) > 3.0 * std(j);
    }
  }
  EXPECT_LE(beyond, axes / 100) << beyond << " of " << axes;
  // The clean data's false alarms: at most 1 % of the 150 sweeps by the
  // threshold's construction; none seen.
  EXPECT_LE(clean_flags, 1);
}

// Free rotation, 50 seeds of 1,000 samples at 0.4 uT: 1 to 5 readings of one
// kind each (saturated at 32767, zero, or the field 1.5 times too large: a
// reading far from the surface the others lie on) in the file. Each is
// named by its line and left out; the calibration is the clean data's.
TEST(Outliers, FreeRotationBadReadingsAreNamedAndLeftOut) {
  int axes = 0, beyond = 0, clean_flags = 0;
  for (std::uint64_t seed = 1; seed <= 50; ++seed) {
    const SensorModel sensor = Item3Sensor(0.4);
    const Dataset clean = SimulateFreeRotation(sensor, 48.5, 1000, seed);
    Dataset dirty = clean;
    for (std::size_t i = 0; i < dirty.samples.size(); ++i) {
      dirty.samples[i].line = static_cast<std::uint32_t>(i + 2);
    }
    std::mt19937_64 rng(seed + 1000);
    const int count = 1 + static_cast<int>(seed % 5);
    const int kind = static_cast<int>(seed % 3);
    std::set<std::size_t> inserted;
    for (int k = 0; k < count; ++k) {
      Sample bad = clean.samples[rng() % clean.samples.size()];
      if (kind == 0) {
        bad.b.setConstant(32767.0);
      } else if (kind == 1) {
        bad.b.setZero();
      } else {
        bad.b = sensor.offset + 1.5 * (bad.b - sensor.offset);
      }
      bad.line = 900000 + static_cast<std::uint32_t>(k);
      dirty.samples.insert(
          dirty.samples.begin() + static_cast<std::ptrdiff_t>(rng() % dirty.samples.size()),
          bad);
      inserted.insert(bad.line);
    }
    const CalibrateResults a = Calibrate(clean);
    const CalibrateResults b = Calibrate(dirty);
    ASSERT_TRUE(a.calibration.has_value()) << a.no_calibration_reason;
    clean_flags += static_cast<int>(a.outliers.size());
    ASSERT_TRUE(b.calibration.has_value()) << "seed " << seed << ": " << b.no_calibration_reason;
    const std::set<std::size_t> named = Lines(b);
    for (std::size_t line : inserted) EXPECT_EQ(named.count(line), 1u) << "seed " << seed;
    EXPECT_EQ(b.outliers.size(), inserted.size() + a.outliers.size()) << "seed " << seed;
    const Eigen::Vector3d std = a.fit->uncertainty.offset_std;
    EXPECT_TRUE(testing::EigenNear(
        Eigen::Vector3d((b.calibration->calibration.offset - a.calibration->calibration.offset)
                            .cwiseQuotient(std)),
        Eigen::Vector3d::Zero(), 1e-9))
        << "seed " << seed;
    for (int j = 0; j < 3; ++j) {
      ++axes;
      beyond += std::abs(b.calibration->calibration.offset(j) - sensor.offset(j)) > 3.0 * std(j);
    }
  }
  EXPECT_LE(beyond, axes / 100) << beyond << " of " << axes;
  EXPECT_LE(clean_flags, 1);
}

// --robust reaches the known-angle fit: with the screening off, the issue's
// stray row (z, 200.5 deg, a reading of zero) pulls the least-squares
// known-angle fit's offset many standard errors off; Huber and Cauchy
// losses discount that one step and the offset is within 3 of them.
TEST(Outliers, RobustLossReachesTheKnownAngleFit) {
  SimulatorOptions sim;
  sim.sensor = Item3Sensor(0.05);
  sim.field.inclination_deg = 70.0;
  sim.field.axis_azimuth_deg = 0.0;
  sim.step_deg = 2.0;
  sim.samples_per_step = 20;
  sim.seed = 3;
  Dataset data = SimulateTurntable(sim);
  Step bad;
  bad.sweep = Sweep::kZ;
  bad.angle_deg = 200.5;
  bad.count = 1;
  const auto at = std::find_if(data.steps.begin(), data.steps.end(), [](const Step& s) {
    return s.sweep == Sweep::kZ && s.angle_deg > 200.5;
  });
  data.steps.insert(at, bad);
  CalibrateOptions options;
  options.method = CalibrationMethod::kTurntable;
  options.screen_outliers = false;
  const CalibrateResults plain = Calibrate(data, options);
  ASSERT_TRUE(plain.turntable.has_value());
  EXPECT_GT(WorstZ(plain.turntable->offset,
                   plain.turntable->uncertainty.offset_std, sim.sensor.offset),
            5.0);
  for (const RobustLoss loss : {RobustLoss::kHuber, RobustLoss::kCauchy}) {
    options.robust = loss;
    const CalibrateResults r = Calibrate(data, options);
    ASSERT_TRUE(r.turntable.has_value());
    ASSERT_TRUE(r.turntable->IsSolutionUsable()) << r.turntable->summary.message;
    EXPECT_EQ(r.turntable->points.loss, loss);
    EXPECT_GE(r.turntable->points.discounted, 1);
    EXPECT_LE(WorstZ(r.turntable->offset, r.turntable->uncertainty.offset_std,
                     sim.sensor.offset),
              3.0)
        << ToString(loss);
  }
}

// The program names the row by file and line, and the JSON lists it; the
// issue's free-rotation case (2,000 good rows and one 32767,32767,32767) is
// calibrated where it was "coplanar".
TEST(Outliers, ProgramNamesTheRowByFileAndLine) {
  const Dataset clean = SimulateFreeRotation(Item3Sensor(0.05), 48.5, 2000, 7);
  std::ostringstream csv;
  WriteSamplesCsv(csv, clean.samples);
  std::string text = csv.str();
  text += "32767,32767,32767\n";
  std::istringstream in(text);
  const Dataset dirty = ReadCsv(in, "in.csv");
  const cli::CalibrateOutput out = cli::RunCalibrate(dirty, CalibrateOptions());
  ASSERT_TRUE(out.results.calibration.has_value()) << out.results.no_calibration_reason;
  ASSERT_EQ(out.json.at("outliers").size(), 1u);
  EXPECT_EQ(out.json.at("outliers")[0].at("line"), 2002);
  EXPECT_THAT(out.json.at("warnings").dump(), HasSubstr("outlier: in.csv:2002: "));
  EXPECT_THAT(out.json.at("warnings").dump(), HasSubstr("left out"));
}

}  // namespace
}  // namespace magcal
