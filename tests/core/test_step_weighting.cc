// The fits' weights of the step means (FitOptions and
// TurntableFitOptions::step_weighting, magcal/step_noise.h, docs/MATH.md
// section 2.5; issue 13 item 8): with 4 samples per step, weighting each
// step by its own standard deviation (3 degrees of freedom) costs both fits
// a large part of their Cramer-Rao bound; the pooled within-step noise
// brings them back to it.
//
// Statistics. A turntable test of 3 x 180 two-degree steps of 4 samples
// each, simulated sample by sample (the step means and standard deviations
// are those of the samples), 0.3 uT per sample (0.15 uT per step mean,
// 0.31 % of F). The efficiency is r = RMSE / sqrt(CRLB) of the offset,
// pooled over N trials and the three axes, the bound's variances averaged
// over the axes (as in the accuracy study and test_accuracy_vs_bound.cc).
// For an efficient, unbiased estimator RMSE^2 over N trials is a chi-square
// mean, so r has a relative standard error of 1 / sqrt(2 N) when the three
// axes are fully correlated (the worst case) and 1 / sqrt(6 N) when they
// are independent. The norm fit runs N = 600 trials: 2.9 % at worst, so the
// window |r - 1| < 0.10 is 3.5 standard errors or more; the known-angle fit
// N = 400: 3.5 %, |r - 1| < 0.12 is 3.4 or more. The per-step weighting is
// measurably worse on the same trials: its RMSE over the pooled one's is
// about 1.7 for the norm fit and 2.6 for the known-angle fit here (the
// accuracy study's samples4: 1.68-1.71x and 2.61-2.65x the bounds with
// per-step weights; issue 13 measured 1.34-1.44x and 1.99-2.72x);
// the two RMSEs share their trials, so their ratio scatters less than
// either, and the asserted 1.2 and 1.5 are many of its standard errors
// below. The seeds are fixed: the outcome is reproducible, and the windows
// are not widened to make it pass.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "cli/calibrate.h"
#include "fit_test_util.h"
#include "magcal/crlb.h"
#include "magcal/fit.h"
#include "magcal/simulator.h"
#include "magcal/step_noise.h"
#include "magcal/sweep_data.h"
#include "magcal/turntable_fit.h"
#include "test_util.h"

namespace magcal {
namespace {

constexpr double kField = 48.5;  // the simulator's default F, given to the fits
constexpr int kSamplesPerStep = 4;
constexpr double kSampleNoise = 0.3;  // uT per sample
constexpr int kNormFitTrials = 600;
constexpr int kKnownAngleTrials = 400;

// 3 x 360 deg in 2 deg steps of 4 samples, noise kSampleNoise per sample.
SimulatorOptions Design(const SensorModel& sensor) {
  SimulatorOptions o = testing::SeedDesign(sensor, kSamplesPerStep);
  o.step_deg = 2.0;
  o.sensor.noise.setConstant(kSampleNoise);
  return o;
}

// The bound's offset standard deviation, RMS over the axes.
double OffsetBound(const CramerRaoBound& bound) {
  return std::sqrt(bound.covariance.diagonal().segment<3>(kOffsetIndex).mean());
}

CramerRaoOptions StepNoise() {
  CramerRaoOptions options;
  options.observation_noise =
      Eigen::Vector3d::Constant(kSampleNoise / std::sqrt(kSamplesPerStep));
  return options;
}

// The noise-free design, one observation per step, for the bounds.
Dataset CleanDesign(const SimulatorOptions& design) {
  SimulatorOptions o = design;
  o.sensor.noise.setZero();
  o.samples_per_step = 1;
  return SimulateTurntable(o);
}

using OffsetFit =
    std::function<bool(const Dataset&, StepWeighting, Eigen::Vector3d*)>;

struct Rmse {
  double pooled = 0.0, per_step = 0.0;
};

// The offset RMSE of `fit` with kPooled and kPerStep on the same `trials`
// simulated tests (seeds seed, seed + 1, ...); kAuto must choose the pooled
// noise on them (checked by `fit`).
Rmse OffsetRmse(const SimulatorOptions& design, const Eigen::Vector3d& truth,
                int trials, std::uint64_t seed, const OffsetFit& fit) {
  double pooled2 = 0.0, per_step2 = 0.0;
  for (int t = 0; t < trials; ++t) {
    SimulatorOptions o = design;
    o.seed = seed + static_cast<std::uint64_t>(t);
    const Dataset data = SimulateTurntable(o);
    Eigen::Vector3d pooled, per_step;
    const bool ok = fit(data, StepWeighting::kPooled, &pooled) &&
                    fit(data, StepWeighting::kPerStep, &per_step);
    EXPECT_TRUE(ok) << "trial " << t;
    if (!ok) return {std::nan(""), std::nan("")};
    pooled2 += (pooled - truth).squaredNorm();
    per_step2 += (per_step - truth).squaredNorm();
  }
  return {std::sqrt(pooled2 / (3.0 * trials)),
          std::sqrt(per_step2 / (3.0 * trials))};
}

bool NormFit(const Dataset& data, StepWeighting weighting,
             Eigen::Vector3d* offset) {
  FitOptions options;
  options.field_magnitude = kField;
  options.determinacy.compute_covariance = false;
  options.step_weighting = weighting;
  const FitResult r = FitCalibration(data, options);
  EXPECT_EQ(r.points.step_weighting, ToString(weighting));
  *offset = r.calibration.offset;
  return r.IsSolutionUsable();
}

bool KnownAngleFit(const Dataset& data, StepWeighting weighting,
                   Eigen::Vector3d* offset) {
  TurntableFitOptions options;
  options.field_magnitude = kField;
  options.determinacy.compute_covariance = false;
  options.check_reversed = false;  // the simulated angles are never reversed
  options.step_weighting = weighting;
  const TurntableFitResult r = FitTurntable(data, options);
  EXPECT_EQ(r.points.step_weighting, ToString(weighting));
  *offset = r.offset;
  return r.summary.IsSolutionUsable();
}

void Report(const char* fit, const Rmse& rmse, double bound) {
  std::printf(
      "[ %d samples/step, %.3g uT/sample: %s offset RMSE pooled %.4g (%.3fx), "
      "per step %.4g (%.3fx), bound %.4g ]\n",
      kSamplesPerStep, kSampleNoise, fit, rmse.pooled, rmse.pooled / bound,
      rmse.per_step, rmse.per_step / bound, bound);
}

TEST(FitStepWeighting, AutoChoosesThePooledNoiseForEqualNoise) {
  const SimulatorOptions design = Design(testing::NonDiagonalSensor());
  const Dataset data = SimulateTurntable(design);
  FitOptions fit;
  fit.field_magnitude = kField;
  fit.determinacy.compute_covariance = false;
  EXPECT_EQ(FitCalibration(data, fit).points.step_weighting, "pooled");
  TurntableFitOptions turntable;
  turntable.field_magnitude = kField;
  turntable.determinacy.compute_covariance = false;
  EXPECT_EQ(FitTurntable(data, turntable).points.step_weighting, "pooled");
}

TEST(FitStepWeighting, OneSamplePerStepLeavesUnitWeightsAndTheResidualRms) {
  SimulatorOptions design = Design(testing::NonDiagonalSensor());
  design.samples_per_step = 1;
  const Dataset data = SimulateTurntable(design);
  FitOptions fit;
  fit.field_magnitude = kField;
  const FitResult r = FitCalibration(data, fit);
  EXPECT_EQ(r.points.step_weighting, "none");
  EXPECT_FALSE(r.points.weighted);
  TurntableFitOptions turntable;
  turntable.field_magnitude = kField;
  const TurntableFitResult t = FitTurntable(data, turntable);
  EXPECT_EQ(t.points.step_weighting, "residual_rms");
  EXPECT_TRUE(t.summary.IsSolutionUsable()) << t.summary.message;
  // Weighted by the sine fits' residual RMS, which is the step noise.
  EXPECT_NEAR(t.summary.reduced_chi_square, 1.0, 0.15);
}

// The bias correction simulates the noise the fit was given: with the
// pooled weights, the pooled sigma_j / sqrt(4) of every step, which with
// equal counts is the RMS of the steps' own standard errors in exact
// arithmetic (test_fit_bias.cc, GivenStepErrorsAreTheBootstrapNoise, checks
// the per-step weights to the last bits).
TEST(FitStepWeighting, PooledStepErrorsAreTheBootstrapNoise) {
  SensorModel sensor = testing::NonDiagonalSensor();
  sensor.noise << 0.9, 1.4, 1.1;
  const Dataset data = SimulateTurntable(testing::SeedDesign(sensor, 4));
  FitOptions options;
  options.field_magnitude = kField;
  options.determinacy.compute_covariance = false;
  options.bias_correction = BiasCorrection::kBootstrap;
  const FitResult r = FitCalibration(data, options);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.message;
  ASSERT_TRUE(r.bias.corrected);
  EXPECT_EQ(r.points.step_weighting, "pooled");
  const Eigen::Vector3d pooled = EstimateStepNoise(data).per_channel / 2.0;
  Eigen::Vector3d ms = Eigen::Vector3d::Zero();
  for (const Step& s : data.steps) ms += s.StandardError().cwiseAbs2();
  ms = (ms / static_cast<double>(data.steps.size())).cwiseSqrt();
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(r.bias.noise(j), pooled(j), 1e-12 * pooled(j));
    EXPECT_NEAR(r.bias.noise(j), ms(j), 1e-12 * ms(j));
  }
}

TEST(FitStepWeighting,
     PooledNoiseBringsTheNormFitToItsBoundAtFourSamplesPerStep) {
  const SensorModel sensor = testing::NonDiagonalSensor();
  const SimulatorOptions design = Design(sensor);
  const CramerRaoBound bound =
      NormOnlyBound(sensor, CleanDesign(design), StepNoise());
  ASSERT_TRUE(bound.IsSolutionUsable()) << bound.message;
  const Rmse rmse =
      OffsetRmse(design, sensor.offset, kNormFitTrials, 8100, NormFit);
  Report("norm fit", rmse, OffsetBound(bound));
  EXPECT_NEAR(rmse.pooled / OffsetBound(bound), 1.0, 0.10);
  EXPECT_GT(rmse.per_step / rmse.pooled, 1.2);
}

TEST(FitStepWeighting,
     PooledNoiseBringsTheKnownAngleFitToItsBoundAtFourSamplesPerStep) {
  const SensorModel sensor = testing::NonDiagonalSensor();
  const SimulatorOptions design = Design(sensor);
  const CramerRaoBound bound =
      KnownAngleBound(sensor, design.field, CleanDesign(design), StepNoise());
  ASSERT_TRUE(bound.IsSolutionUsable()) << bound.message;
  const Rmse rmse =
      OffsetRmse(design, sensor.offset, kKnownAngleTrials, 8500, KnownAngleFit);
  Report("known-angle fit", rmse, OffsetBound(bound));
  EXPECT_NEAR(rmse.pooled / OffsetBound(bound), 1.0, 0.12);
  EXPECT_GT(rmse.per_step / rmse.pooled, 1.5);
}

// `calibrate --weighting` reaches both fits, and the JSON says which
// weights each used.
TEST(FitStepWeighting, CalibrateOptionReachesBothFitsAndTheJson) {
  SimulatorOptions design = Design(testing::NonDiagonalSensor());
  design.sweep_deg = 90.0;  // a short test: the answer is not the point
  const Dataset data = SimulateTurntable(design);
  for (const char* weighting : {"auto", "pooled", "per_step", "bogus"}) {
    CLI::App app;
    CalibrateOptions options;
    cli::AddCalibrateOptions(&app, &options);
    std::vector<std::string> args = {"--weighting", weighting, "--method",
                                     "all",         "--field", "48.5"};
    std::reverse(args.begin(), args.end());  // CLI11 parses a reversed list
    if (std::string(weighting) == "bogus") {
      EXPECT_THROW(app.parse(args), CLI::ValidationError);
      continue;
    }
    app.parse(args);
    const nlohmann::json j = cli::RunCalibrate(data, options).json;
    const std::string used =
        std::string(weighting) == "per_step" ? "per_step" : "pooled";
    EXPECT_EQ(j["fit"]["step_weighting"], used) << weighting;
    EXPECT_EQ(j["turntable"]["step_weighting"], used) << weighting;
  }
}

}  // namespace
}  // namespace magcal
