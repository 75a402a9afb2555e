// Partial coverage (issue 13 item 8): free rotation over one side of the
// sphere plus one horizontal circle, the design of the accuracy study's
// partial and partial45 scenarios, simulated here independently of the
// study. The norm fit's second-order bias is then mostly in the offset and,
// in its standard errors, several times larger than on the whole sphere;
// BiasCorrection::kAuto must see that from the data (design_std_ratio)
// and run the bootstrap, which brings the fit to the Cramer-Rao bound.
//
// Statistics. Over T trials the offset RMSE pooled over the three axes,
// divided by the bound's (also pooled), has for an efficient estimator a
// relative standard error at most 1 / sqrt(2 T) (the axes fully
// correlated, or one axis dominating; 1 / sqrt(6 T) if independent). "At
// the bound" is RMSE < 1.1 sqrt(CRLB) (1 + 3 / sqrt(2 T)): the issue's 1.1x
// plus three standard errors of the Monte Carlo. Seeds are fixed.
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "magcal/crlb.h"
#include "magcal/fit.h"
#include "magcal/simulator.h"
#include "magcal/sweep_data.h"
#include "magcal/units.h"

namespace magcal {
namespace {

constexpr double kField = 48.5;

// Scale factors of several percent, about 0.5 deg of cross-axis terms
// (non-diagonal, neither symmetric nor triangular), offsets of a few uT.
SensorModel Sensor() {
  SensorModel s;
  // clang-format off
  s.w << 1.0612, 0.0093, -0.0071,
         0.0084, 0.9537, 0.0066,
        -0.0049, 0.0107, 1.1046;
  // clang-format on
  s.offset << 2.873, -1.619, 0.7342;
  return s;
}

// Noise-free readings: 2/3 of `count` field directions uniform over the
// cap within `cap_deg` of sensor +z (z uniform in [cos cap, 1]), 1/3
// equally spaced on the circle in the sensor's x-y plane.
Dataset CleanPartial(const SensorModel& sensor, double cap_deg, int count) {
  std::mt19937_64 rng(977);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  Dataset d;
  d.kind = DataKind::kFreeRotation;
  const int circle = count / 3;
  const double cos_cap = std::cos(cap_deg * kPi / 180.0);
  for (int i = 0; i < count; ++i) {
    Eigen::Vector3d u;
    if (i < count - circle) {
      const double z = cos_cap + (1.0 - cos_cap) * uniform(rng);
      const double phi = 2.0 * kPi * uniform(rng);
      const double rho = std::sqrt(1.0 - z * z);
      u << rho * std::cos(phi), rho * std::sin(phi), z;
    } else {
      const double phi = 2.0 * kPi * (i - count + circle) / circle;
      u << std::cos(phi), std::sin(phi), 0.0;
    }
    Sample s;
    s.b = sensor.w * (kField * u) + sensor.offset;
    d.samples.push_back(s);
  }
  return d;
}

Dataset Noisy(const Dataset& clean, double sigma, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, sigma);
  Dataset d = clean;
  for (Sample& s : d.samples) {
    for (int j = 0; j < 3; ++j) s.b(j) += normal(rng);
  }
  return d;
}

// sqrt of the bound's offset variance averaged over the axes.
double OffsetBound(const SensorModel& sensor, const Dataset& clean,
                   double sigma) {
  CramerRaoOptions o;
  o.observation_noise = Eigen::Vector3d::Constant(sigma);
  const CramerRaoBound b = NormOnlyBound(sensor, clean, o);
  EXPECT_TRUE(b.IsSolutionUsable()) << b.BriefReport();
  return std::sqrt(b.stddev.offset.squaredNorm() / 3.0);
}

struct MonteCarlo {
  double offset_rmse = 0.0;
  int corrected = 0;  // trials the bootstrap ran in
  double inflation = 0.0;  // the last trial's design_std_ratio
};

MonteCarlo RunAuto(const SensorModel& sensor, const Dataset& clean,
                   double sigma, int trials) {
  FitOptions o;
  o.field_magnitude = kField;
  o.determinacy.compute_covariance = false;
  o.bias_correction = BiasCorrection::kAuto;
  MonteCarlo mc;
  double sum2 = 0.0;
  for (int t = 0; t < trials; ++t) {
    const FitResult r = FitCalibration(Noisy(clean, sigma, 4099 + t), o);
    EXPECT_TRUE(r.IsSolutionUsable()) << r.summary.message;
    sum2 += (r.calibration.offset - sensor.offset).squaredNorm();
    mc.corrected += r.bias.corrected;
    mc.inflation = r.summary.design_std_ratio;
  }
  mc.offset_rmse = std::sqrt(sum2 / (3.0 * trials));
  return mc;
}

double Tolerance(int trials) { return 1.1 * (1.0 + 3.0 / std::sqrt(2.0 * trials)); }

// The hemisphere at the 0.2 % of F: kAuto corrects (the bias ratio
// sigma_r sqrt(n) / F, about 0.002 sqrt(1080) / 1.06 = 0.06, alone would
// not; times the inflation of about 6 it does) and the fit is at the bound.
TEST(FitPartialCoverage, AutoAtTheBoundOnTheHemisphere) {
  const SensorModel sensor = Sensor();
  const Dataset clean = CleanPartial(sensor, 90.0, 1080);
  const double sigma = 0.002 * kField;
  const int trials = 20;
  const MonteCarlo mc = RunAuto(sensor, clean, sigma, trials);
  EXPECT_GT(mc.inflation, 3.0);
  EXPECT_EQ(mc.corrected, trials);
  EXPECT_LT(mc.offset_rmse,
            Tolerance(trials) * OffsetBound(sensor, clean, sigma));
}

// A cap 90 deg across at 0.8 % of F, where the uncorrected fit's offset
// error is mostly bias (2.3x the bound at 0.84 % of F in the accuracy
// study's partial45):
// kAuto corrects and reaches the bound.
TEST(FitPartialCoverage, AutoAtTheBoundOnANarrowCap) {
  const SensorModel sensor = Sensor();
  const Dataset clean = CleanPartial(sensor, 45.0, 1080);
  const double sigma = 0.008 * kField;
  const int trials = 24;
  const MonteCarlo mc = RunAuto(sensor, clean, sigma, trials);
  EXPECT_EQ(mc.corrected, trials);
  EXPECT_LT(mc.offset_rmse,
            Tolerance(trials) * OffsetBound(sensor, clean, sigma));
}

// The whole sphere: the inflation is about 1 (random directions: within
// 20 %), so kAuto's rule is the scale's as before and does not correct at
// 0.2 % of F.
TEST(FitPartialCoverage, WholeSphereKeepsTheScaleRule) {
  SensorModel sensor = Sensor();
  sensor.noise = Eigen::Vector3d::Constant(0.002 * kField);
  const Dataset data = SimulateFreeRotation(sensor, kField, 1080, 31);
  FitOptions o;
  o.field_magnitude = kField;
  o.determinacy.compute_covariance = false;
  o.bias_correction = BiasCorrection::kAuto;
  const FitResult r = FitCalibration(data, o);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.message;
  EXPECT_NEAR(r.summary.design_std_ratio, 1.0, 0.2);
  EXPECT_FALSE(r.bias.corrected);
}

}  // namespace
}  // namespace magcal
