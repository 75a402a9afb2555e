// The fits' offset accuracy against the Cramer-Rao bounds of
// include/magcal/crlb.h (docs/MATH.md section 5): issue 5 item 1 (the norm-only
// fit within ~10 % of its bound), issue 3 item 4 (within 1.2x at noise <= 1 %
// of the field) and issue 6 item 3 (the known-angle fit within 1.2x of its
// bound). The full grid of noises, designs and estimators is the accuracy
// study (bench/accuracy_study.cc); this is a small fixed-seed version of its
// method: one noise-free design, fresh Gaussian noise per trial.
//
// Statistics. The efficiency is r = RMSE / sqrt(CRLB), the RMSE pooled over
// the trials and the three axes, the bound's variances averaged over the
// axes (as in the study). For an efficient, unbiased estimator the squared
// error of one axis over N trials is a chi-square mean, so RMSE has a
// relative standard error of 1 / sqrt(2 N) per axis, 1 / sqrt(6 N) when
// the three axes are independent. The norm fit (about 0.3 ms a fit) runs
// N = 300 trials: 4.1 % at worst (fully correlated axes), 2.4 % at best, so
// the 10 % window of issue 5 is 2.4 to 4 standard errors and 1.2x is 5 to 8.
// The known-angle fit (about 5 ms) runs N = 150: 5.8 % to 3.3 %, 1.2x is
// 3.4 to 6 standard errors. The seeds are fixed, so the outcome is
// reproducible; the windows are not widened to make it pass.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <random>

#include "fit_test_util.h"
#include "magcal/crlb.h"
#include "magcal/fit.h"
#include "magcal/simulator.h"
#include "magcal/sweep_data.h"
#include "magcal/turntable_fit.h"
#include "test_util.h"

namespace magcal {
namespace {

constexpr double kField = 48.5;  // the simulator's default F, given to the fits
constexpr int kNormFitTrials = 300;
constexpr int kKnownAngleTrials = 150;

// The seed design (3 x 360 steps, axis east-west), noise-free, one
// observation per step.
Dataset SeedDesignClean(const SensorModel& sensor) {
  SimulatorOptions o = testing::SeedDesign(sensor);
  o.sensor.noise.setZero();
  return SimulateTurntable(o);
}

// A free-rotation design with as many observations (1080), noise-free.
Dataset FreeDesignClean(const SensorModel& sensor) {
  SensorModel clean = sensor;
  clean.noise.setZero();
  return SimulateFreeRotation(clean, kField, 3 * 360, 0x5eed);
}

Dataset Noisy(const Dataset& clean, double sigma, std::uint64_t seed) {
  return testing::WithObservationNoise(clean, sigma, seed);
}

// RMS over the axes of the bound's offset standard deviations.
double OffsetBound(const CramerRaoBound& bound) {
  return std::sqrt(bound.covariance.diagonal().segment<3>(kOffsetIndex).mean());
}

// RMSE of the offset over `trials` trials and the three axes; `fit` returns
// false for a failed estimate (which fails the test).
double OffsetRmse(
    const Dataset& clean, double sigma, const Eigen::Vector3d& truth,
    int trials, std::uint64_t seed,
    const std::function<bool(const Dataset&, Eigen::Vector3d*)>& fit) {
  double sum2 = 0.0;
  for (int t = 0; t < trials; ++t) {
    Eigen::Vector3d offset;
    const bool ok =
        fit(Noisy(clean, sigma, seed + static_cast<std::uint64_t>(t)), &offset);
    EXPECT_TRUE(ok) << "trial " << t;
    if (!ok) return std::nan("");
    sum2 += (offset - truth).squaredNorm();
  }
  return std::sqrt(sum2 / (3.0 * trials));
}

bool NormFit(const Dataset& data, Eigen::Vector3d* offset) {
  FitOptions options;
  options.field_magnitude = kField;
  options.determinacy.compute_covariance = false;
  const FitResult r = FitCalibration(data, options);
  *offset = r.calibration.offset;
  return r.IsSolutionUsable();
}

bool KnownAngleFit(const Dataset& data, Eigen::Vector3d* offset) {
  TurntableFitOptions options;
  options.field_magnitude = kField;
  options.determinacy.compute_covariance = false;
  options.check_reversed = false;  // the simulated angles are never reversed
  const TurntableFitResult r = FitTurntable(data, options);
  *offset = r.offset;
  return r.summary.IsSolutionUsable();
}

// The first seed of a noise level's trials: base + 100000 x the level in
// nT (42, 406), so that each level draws its own noise (the same draws
// scaled by sigma would give nearly the same ratio at both levels, and the
// second level would test nothing new). The trial counts stay below 100000:
// the levels' seed ranges never overlap.
std::uint64_t LevelSeed(std::uint64_t base, double sigma) {
  return base + 100000u * static_cast<std::uint64_t>(std::lround(sigma * 1000.0));
}

CramerRaoOptions Noise(double sigma) {
  CramerRaoOptions options;
  options.observation_noise = Eigen::Vector3d::Constant(sigma);
  return options;
}

// The paper's two noise levels per observation (HMC2003 0.042 uT, 0.09 % of
// F; MicroMag 0.406 uT, 0.84 % of F): both within the issues' 1 %.
class NormFitAccuracy : public ::testing::TestWithParam<double> {};

TEST_P(NormFitAccuracy, OffsetWithinTenPercentOfTheBoundOnTheSeedDesign) {
  const double sigma = GetParam();
  const SensorModel sensor = testing::NonDiagonalSensor();
  const Dataset clean = SeedDesignClean(sensor);
  const CramerRaoBound bound = NormOnlyBound(sensor, clean, Noise(sigma));
  ASSERT_TRUE(bound.IsSolutionUsable()) << bound.message;
  const double rmse =
      OffsetRmse(clean, sigma, sensor.offset, kNormFitTrials, LevelSeed(7100, sigma),
                 NormFit);
  const double r = rmse / OffsetBound(bound);
  std::printf(
      "[ seed design, sigma %.3g: norm fit offset RMSE %.4g, bound %.4g, %.3fx "
      "]\n",
      sigma, rmse, OffsetBound(bound), r);
  EXPECT_NEAR(r, 1.0, 0.10);
  EXPECT_LT(r, 1.2);
}

TEST_P(NormFitAccuracy, OffsetWithinTenPercentOfTheBoundOnFreeRotation) {
  const double sigma = GetParam();
  const SensorModel sensor = testing::NonDiagonalSensor();
  const Dataset clean = FreeDesignClean(sensor);
  const CramerRaoBound bound = NormOnlyBound(sensor, clean, Noise(sigma));
  ASSERT_TRUE(bound.IsSolutionUsable()) << bound.message;
  const double rmse =
      OffsetRmse(clean, sigma, sensor.offset, kNormFitTrials, LevelSeed(7300, sigma),
                 NormFit);
  const double r = rmse / OffsetBound(bound);
  std::printf(
      "[ free rotation, sigma %.3g: norm fit offset RMSE %.4g, bound %.4g, "
      "%.3fx ]\n",
      sigma, rmse, OffsetBound(bound), r);
  EXPECT_NEAR(r, 1.0, 0.10);
  EXPECT_LT(r, 1.2);
}

INSTANTIATE_TEST_SUITE_P(PaperNoise, NormFitAccuracy,
                         ::testing::Values(0.042, 0.406));

class KnownAngleFitAccuracy : public ::testing::TestWithParam<double> {};

// Issue 6 item 3: within 1.2x of the known-angle bound; 0.85x below (2.6 to
// 4.5 standard errors) catches a bound or an estimator wrong the other way.
TEST_P(KnownAngleFitAccuracy,
       OffsetWithinOnePointTwoOfTheBoundOnTheSeedDesign) {
  const double sigma = GetParam();
  const SensorModel sensor = testing::NonDiagonalSensor();
  const SimulatorOptions sim = testing::SeedDesign(sensor);
  const Dataset clean = SeedDesignClean(sensor);
  const CramerRaoBound bound =
      KnownAngleBound(sensor, sim.field, clean, Noise(sigma));
  ASSERT_TRUE(bound.IsSolutionUsable()) << bound.message;
  const double rmse = OffsetRmse(clean, sigma, sensor.offset, kKnownAngleTrials,
                                 LevelSeed(7500, sigma), KnownAngleFit);
  const double r = rmse / OffsetBound(bound);
  std::printf(
      "[ seed design, sigma %.3g: known-angle fit offset RMSE %.4g, bound "
      "%.4g, %.3fx ]\n",
      sigma, rmse, OffsetBound(bound), r);
  EXPECT_LT(r, 1.2);
  EXPECT_GT(r, 0.85);
}

INSTANTIATE_TEST_SUITE_P(PaperNoise, KnownAngleFitAccuracy,
                         ::testing::Values(0.042, 0.406));

}  // namespace
}  // namespace magcal
