// The fit's second-order bias and its corrections (bootstrap and analytic) (magcal/fit.h,
// "Bias at high noise"; issue 5 item 4: the fit within 1.4x of the bound at
// about 6 % noise).
//
// Statistics. Over T trials the mean error of one quantity has the standard
// error sd / sqrt(T), sd the trials' standard deviation; "no bias" is
// |mean| < 4 sd / sqrt(T) per quantity (a false alarm about 6e-5 each), and
// "a bias" is |mean| > 8 sd / sqrt(T). The efficiency RMSE / sqrt(CRLB),
// pooled over the three axes, has a relative standard error between
// 1 / sqrt(6 T) and 1 / sqrt(2 T) (independent to fully correlated axes):
// 3.7 % to 6.5 % at T = 120 (the trials give 4.2 %); the corrected fit must
// lie within 4 of them of the 1.05x the accuracy study measures for it
// (bench/README.md, 1.02-1.08x), not merely below the 1.4x. Seeds
// are fixed.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cli/calibrate.h"
#include "fit_test_util.h"
#include "magcal/crlb.h"
#include "magcal/fit.h"
#include "magcal/simulator.h"
#include "magcal/sweep_data.h"
#include "test_util.h"

namespace magcal {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

constexpr double kField = 48.5;

// The seed design, one observation per step, noise-free; axis_azimuth_deg 0
// puts the axis north-south (21.3 uT of axial field: the study's axis_ns,
// where the uncorrected fit's offset bias is largest).
Dataset CleanTurntable(const SensorModel& sensor, double azimuth_deg) {
  SimulatorOptions o = testing::SeedDesign(sensor);
  o.sensor.noise.setZero();
  o.field.axis_azimuth_deg = azimuth_deg;
  return SimulateTurntable(o);
}

// One observation per step: no within-step spread, so the fit has unit
// weights and the bootstrap estimates the noise from the residuals.
Dataset Noisy(const Dataset& clean, double sigma, std::uint64_t seed) {
  return testing::WithObservationNoise(clean, sigma, seed);
}

FitOptions Options(BiasCorrection correction) {
  FitOptions o;
  o.field_magnitude = kField;
  o.determinacy.compute_covariance = false;
  o.bias_correction = correction;
  return o;
}

TEST(FitBias, NoiseFreeDataAreRecoveredWithTheCorrectionOn) {
  const SensorModel sensor = testing::NonDiagonalSensor();
  const Dataset data = CleanTurntable(sensor, 90.0);
  const FitResult r = FitCalibration(data, Options(BiasCorrection::kBootstrap));
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.message;
  ASSERT_TRUE(r.bias.corrected);
  EXPECT_EQ(r.bias.replicates, 32);
  EXPECT_TRUE(r.bias.noise_estimated);
  const GaugeFreeParameters truth = GaugeFreeFromSensor(sensor.w, sensor.offset);
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(r.gauge_free.offset(j), truth.offset(j), 1e-9);
    EXPECT_NEAR(r.gauge_free.sensitivity(j), truth.sensitivity(j), 1e-9);
    EXPECT_NEAR(r.gauge_free.nonorthogonality_rad(j), truth.nonorthogonality_rad(j), 1e-9);
    EXPECT_NEAR(r.bias.estimated.offset(j), 0.0, 1e-9);
    EXPECT_NEAR(r.bias.noise(j), 0.0, 1e-9);
  }
}

// Issue 5 item 4 at 3 uT per observation, 6.2 % of F, on the axis_ns design,
// for each correction (issue 16 item 2: the analytic one as well as the
// bootstrap).
void ExpectBiasRemovedAtSixPercentNoise(BiasCorrection correction) {
  constexpr double kSigma = 3.0;
  constexpr int kTrials = 120;
  const SensorModel sensor = testing::NonDiagonalSensor();
  const Dataset clean = CleanTurntable(sensor, 0.0);
  const GaugeFreeParameters truth = GaugeFreeFromSensor(sensor.w, sensor.offset);
  CramerRaoOptions co;
  co.observation_noise.setConstant(kSigma);
  const CramerRaoBound bound = NormOnlyBound(sensor, clean, co);
  ASSERT_TRUE(bound.IsSolutionUsable()) << bound.message;

  // Errors: offset (3), relative sensitivity s_j / s_true - 1 (3), of the
  // corrected fit and of the uncorrected one (the corrected plus its bias).
  using Errors = Eigen::Matrix<double, 6, 1>;
  Errors sum = Errors::Zero(), sum2 = Errors::Zero();
  Errors sum_raw = Errors::Zero(), sum2_raw = Errors::Zero();
  // Per trial, the squared errors pooled over the axes, and their squares.
  double q_offset = 0.0, q2_offset = 0.0, q_sens = 0.0, q2_sens = 0.0;
  for (int t = 0; t < kTrials; ++t) {
    const Dataset data = Noisy(clean, kSigma, 9100 + static_cast<std::uint64_t>(t));
    const FitResult r = FitCalibration(data, Options(correction));
    ASSERT_TRUE(r.IsSolutionUsable()) << "trial " << t << ": " << r.summary.message;
    ASSERT_TRUE(r.bias.corrected) << "trial " << t;
    ASSERT_EQ(r.bias.method, correction) << "trial " << t;
    Errors e, raw;
    for (int j = 0; j < 3; ++j) {
      e(j) = r.gauge_free.offset(j) - truth.offset(j);
      raw(j) = e(j) + r.bias.estimated.offset(j);
      e(3 + j) = r.gauge_free.sensitivity(j) / truth.sensitivity(j) - 1.0;
      raw(3 + j) =
          (r.gauge_free.sensitivity(j) + r.bias.estimated.sensitivity(j)) /
              truth.sensitivity(j) -
          1.0;
    }
    sum += e;
    sum2 += e.cwiseAbs2();
    const double qo = e.head<3>().squaredNorm() / 3.0, qs = e.tail<3>().squaredNorm() / 3.0;
    q_offset += qo;
    q2_offset += qo * qo;
    q_sens += qs;
    q2_sens += qs * qs;
    sum_raw += raw;
    sum2_raw += raw.cwiseAbs2();
  }
  const double n = kTrials;
  const Errors mean = sum / n, mean_raw = sum_raw / n;
  const Errors se = ((sum2 / n - mean.cwiseAbs2()) / (n - 1.0)).cwiseSqrt();
  const Errors se_raw = ((sum2_raw / n - mean_raw.cwiseAbs2()) / (n - 1.0)).cwiseSqrt();
  for (int k = 0; k < 6; ++k) {
    EXPECT_LT(std::abs(mean(k)), 4.0 * se(k)) << "corrected, quantity " << k;
  }
  // The uncorrected fit is biased: the scale by about 2 sigma^2 / F^2 (0.8 %)
  // on every axis; the offset along the axial field (x, the axis of the
  // first sweep, north-south here) by a few hundred nT.
  for (int j = 3; j < 6; ++j) {
    EXPECT_GT(mean_raw(j), 8.0 * se_raw(j)) << "uncorrected sensitivity " << j - 3;
  }
  EXPECT_GT(mean_raw.head<3>().norm(), 8.0 * se_raw.head<3>().maxCoeff());

  // Efficiency against the norm-only bound, pooled over the axes.
  const double offset_rmse = std::sqrt(sum2.head<3>().sum() / (3.0 * n));
  const double offset_bound = std::sqrt(bound.stddev.offset.squaredNorm() / 3.0);
  Eigen::Vector3d rel_bound;
  for (int j = 0; j < 3; ++j) {
    rel_bound(j) = bound.stddev.sensitivity(j) / truth.sensitivity(j);
  }
  const double sens_rmse = std::sqrt(sum2.tail<3>().sum() / (3.0 * n));
  const double sens_bound = std::sqrt(rel_bound.squaredNorm() / 3.0);
  const double raw_sens_rmse = std::sqrt(sum2_raw.tail<3>().sum() / (3.0 * n));
  std::printf(
      "[ %s, axis_ns, sigma %.3g: offset %.3fx, sensitivity %.3fx the bound "
      "(uncorrected %.3fx) ]\n",
      ToString(correction), kSigma, offset_rmse / offset_bound, sens_rmse / sens_bound,
      raw_sens_rmse / sens_bound);
  // The efficiencies' standard errors from the trials themselves: the
  // ratio is sqrt(mean q_t) / bound with q_t a trial's squared error pooled
  // over the axes, so its relative standard error is sd(q_t) /
  // (2 mean(q) sqrt(T)) (between 1 / sqrt(6 T) = 3.7 % and 1 / sqrt(2 T) =
  // 6.5 %, the header's range). Two-sided, 4 of those about the 1.05x the
  // accuracy study measures for the corrected fit at this noise.
  const auto ratio_se = [n](double sum_q, double sum_q2) {
    const double mean = sum_q / n;
    const double var = (sum_q2 / n - mean * mean) * n / (n - 1.0);
    return std::sqrt(var) / (2.0 * mean * std::sqrt(n));
  };
  const double offset_se = ratio_se(q_offset, q2_offset) * (offset_rmse / offset_bound);
  const double sens_se = ratio_se(q_sens, q2_sens) * (sens_rmse / sens_bound);
  std::printf("[ efficiency standard errors: offset %.3f, sensitivity %.3f ]\n", offset_se,
              sens_se);
  EXPECT_NEAR(offset_rmse / offset_bound, 1.05, 4.0 * offset_se);
  EXPECT_NEAR(sens_rmse / sens_bound, 1.05, 4.0 * sens_se);
  EXPECT_GT(raw_sens_rmse / sens_bound, 1.4);  // the target the fit missed
}

TEST(FitBias, BootstrapRemovesTheBiasAtSixPercentNoise) {
  ExpectBiasRemovedAtSixPercentNoise(BiasCorrection::kBootstrap);
}

TEST(FitBias, AnalyticCorrectionRemovesTheBiasAtSixPercentNoise) {
  ExpectBiasRemovedAtSixPercentNoise(BiasCorrection::kAnalytic);
}

// The noise level from the residuals: per channel, the least squares of
// r_i^2 = sum_j a_ij sigma_j^2 (a_ij = (M^T g_i)_j^2). Each r_i^2 has the
// variance 2 (a_i^T v)^2 (a Gaussian square), so the estimate v-hat has the
// covariance (A^T A)^-1 A^T diag(2 (a_i^T v)^2) A (A^T A)^-1, computed here
// at the truth; the test allows 4 of its standard deviations per channel.
TEST(FitBias, NoiseLevelPerChannelFromTheResiduals) {
  SensorModel sensor = testing::NonDiagonalSensor();
  sensor.noise << 0.37, 0.81, 1.23;
  constexpr int kSamples = 6000;
  const Dataset data = SimulateFreeRotation(sensor, kField, kSamples, 4242);
  const FitResult r = FitCalibration(data, Options(BiasCorrection::kBootstrap));
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.message;
  ASSERT_TRUE(r.bias.corrected);
  EXPECT_TRUE(r.bias.noise_estimated);

  const Eigen::Matrix3d m = sensor.w.inverse();
  const Eigen::Vector3d v = sensor.noise.cwiseAbs2();
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero(), meat = Eigen::Matrix3d::Zero();
  for (const Sample& s : data.samples) {
    const Eigen::Vector3d y = m * (s.b - sensor.offset);
    const Eigen::Vector3d a = (m.transpose() * y.normalized()).cwiseAbs2();
    const double var_r2 = 2.0 * a.dot(v) * a.dot(v);
    ata += a * a.transpose();
    meat += var_r2 * a * a.transpose();
  }
  const Eigen::Matrix3d inv = ata.inverse();
  const Eigen::Matrix3d cov = inv * meat * inv;
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(r.bias.noise(j) * r.bias.noise(j), v(j),
                4.0 * std::sqrt(cov(j, j)))
        << "channel " << j;
  }
}

// Model error is not noise: a cubic nonlinearity leaves norm residuals
// several times the noise, smooth along the sweep, and the bootstrap must
// simulate the noise, not the residual scatter. The successive-difference
// estimate on 1 deg steps sees the noise (variance 2 sigma^2 per difference)
// plus the model's own change per step: the residual's harmonics up to the
// 4th change by at most 4 x 2 pi / 360 = 7 % of their amplitude per step,
// here at most 0.07 x 0.29 = 0.02, a variance of 4e-4 against the noise's
// 2 x 0.05^2 = 5e-3: up to 8 % of the variance, 4 % of the level; with the
// sampling error (1 / sqrt(n) = 3 % of the variance) the level is asserted
// within 20 % RMS over the channels (the residual RMS is 5.8x the noise).
TEST(FitBias, ModelErrorIsNotTakenForNoise) {
  SensorModel sensor = testing::NonDiagonalSensor();
  sensor.k3 << 1.83e-5, -1.29e-5, 1.56e-5;
  const Dataset clean = CleanTurntable(sensor, 90.0);
  constexpr double kSigma = 0.05;
  const Dataset data = Noisy(clean, kSigma, 77);
  const FitResult r = FitCalibration(data, Options(BiasCorrection::kBootstrap));
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.message;
  ASSERT_TRUE(r.bias.corrected);
  EXPECT_GT(r.points.residual_rms,
            3.0 * kSigma);  // the residuals are mostly model error
  const double rms_level = std::sqrt(r.bias.noise.squaredNorm() / 3.0);
  std::printf("[ residual RMS %.4g, bootstrap noise %.4g %.4g %.4g ]\n",
              r.points.residual_rms, r.bias.noise(0), r.bias.noise(1),
              r.bias.noise(2));
  EXPECT_NEAR(rms_level / kSigma, 1.0, 0.2);
}

TEST(FitBias, GivenStepErrorsAreTheBootstrapNoise) {
  SensorModel sensor = testing::NonDiagonalSensor();
  sensor.noise << 0.9, 1.4, 1.1;
  SimulatorOptions o = testing::SeedDesign(sensor, 4);
  const Dataset data = SimulateTurntable(o);
  // Each step's own standard error given to the fit (the pooled ones of the
  // default weighting: test_step_weighting.cc).
  FitOptions options = Options(BiasCorrection::kBootstrap);
  options.step_weighting = StepWeighting::kPerStep;
  const FitResult r = FitCalibration(data, options);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.message;
  ASSERT_TRUE(r.points.weighted);
  ASSERT_TRUE(r.bias.corrected);
  EXPECT_FALSE(r.bias.noise_estimated);
  Eigen::Vector3d ms = Eigen::Vector3d::Zero();
  for (const Step& s : data.steps) ms += s.StandardError().cwiseAbs2();
  ms = (ms / static_cast<double>(data.steps.size())).cwiseSqrt();
  for (int j = 0; j < 3; ++j) EXPECT_DOUBLE_EQ(r.bias.noise(j), ms(j));
}

// Deterministic for given data and seed, whatever the threads; another seed
// draws other replicates, whose mean differs by about sqrt(2 / K) of the
// replicates' spread.
TEST(FitBias, DeterministicAndSeedDependentWithinTheReplicatesError) {
  const SensorModel sensor = testing::NonDiagonalSensor();
  const Dataset data = Noisy(CleanTurntable(sensor, 90.0), 2.0, 31);
  FitOptions o = Options(BiasCorrection::kBootstrap);
  const FitResult a = FitCalibration(data, o);
  const FitResult b = FitCalibration(data, o);
  o.num_threads = 2;  // the replicates shared by two threads: the same answer
  const FitResult two = FitCalibration(data, o);
  EXPECT_EQ(a.calibration.matrix, two.calibration.matrix);
  EXPECT_EQ(a.calibration.offset, two.calibration.offset);
  o.num_threads = 1;
  o.bias_seed += 1;
  const FitResult c = FitCalibration(data, o);
  ASSERT_TRUE(a.bias.corrected && b.bias.corrected && c.bias.corrected);
  EXPECT_EQ(a.calibration.matrix, b.calibration.matrix);
  EXPECT_EQ(a.calibration.offset, b.calibration.offset);
  EXPECT_NE(a.calibration.offset, c.calibration.offset);
  const double k = a.bias.replicates;
  for (int j = 0; j < 3; ++j) {
    EXPECT_LT(std::abs(a.calibration.offset(j) - c.calibration.offset(j)),
              4.0 * std::sqrt(2.0 / k) * a.bias.bootstrap_std.offset(j))
        << j;
    EXPECT_GT(a.bias.bootstrap_std.offset(j), 0.0);
  }
}

TEST(FitBias, AutoCorrectsOnlyWhereTheBiasMatters) {
  const SensorModel sensor = testing::NonDiagonalSensor();
  const Dataset clean = CleanTurntable(sensor, 90.0);
  // 0.042 uT (the HMC2003 per sample): ratio about 0.042 sqrt(1080) / 48.5.
  const FitResult low = FitCalibration(Noisy(clean, 0.042, 5), Options(BiasCorrection::kAuto));
  ASSERT_TRUE(low.IsSolutionUsable());
  EXPECT_FALSE(low.bias.corrected);
  EXPECT_NEAR(low.bias.ratio,
              low.points.residual_rms *
                  std::sqrt(static_cast<double>(low.points.count)) / kField,
              1e-15);
  EXPECT_LT(low.bias.ratio, 0.1);
  for (const std::string& w : magcal::testing::Messages(low.summary.warnings))
    EXPECT_THAT(w, Not(HasSubstr("bias")));

  const Dataset high = Noisy(clean, 2.0, 6);
  const FitResult automatic = FitCalibration(high, Options(BiasCorrection::kAuto));
  ASSERT_TRUE(automatic.IsSolutionUsable());
  EXPECT_GT(automatic.bias.ratio, 0.3);
  EXPECT_TRUE(automatic.bias.corrected);
  EXPECT_EQ(automatic.bias.method, BiasCorrection::kAnalytic);
  EXPECT_EQ(automatic.bias.replicates, 0);
  const FitResult forced = FitCalibration(high, Options(BiasCorrection::kAnalytic));
  EXPECT_EQ(automatic.calibration.offset, forced.calibration.offset);
  const FitResult bootstrap = FitCalibration(high, Options(BiasCorrection::kBootstrap));
  ASSERT_TRUE(bootstrap.bias.corrected);
  EXPECT_EQ(bootstrap.bias.method, BiasCorrection::kBootstrap);

  const FitResult none = FitCalibration(high, Options(BiasCorrection::kNone));
  ASSERT_TRUE(none.IsSolutionUsable());
  EXPECT_FALSE(none.bias.corrected);
  EXPECT_EQ(none.bias.ratio, automatic.bias.ratio);
  bool warned = false;
  for (const std::string& w :
       magcal::testing::Messages(none.summary.warnings)) {
    warned = warned || w.find("use the bias correction") != std::string::npos;
  }
  EXPECT_TRUE(warned);
  EXPECT_THAT(magcal::testing::Codes(none.summary.warnings),
              ::testing::Contains(WarningCode::kNoiseBias));
  // The bootstrap moved the scale by about 2 sigma_r^2 / F^2 (magcal/fit.h;
  // sigma_r the RMS norm residual, 1.9 here: 0.31 %). Its estimated bias is
  // the mean of R = 32 bootstrap fits less the estimate: its standard error
  // is the bootstrap spread over sqrt(R) (about 0.04 % relative, 12 % of
  // the bias). Two-sided, 4 of those per axis. The analytic correction
  // estimates the same bias of the same estimate, up to terms of order
  // sigma^4 (under 1 % of it here): within the same 4 standard errors of
  // the bootstrap's, for the sensitivities and the offset.
  const double expected = 2.0 * bootstrap.points.residual_rms *
                          bootstrap.points.residual_rms / (kField * kField);
  const double replicates = static_cast<double>(bootstrap.bias.replicates);
  for (int j = 0; j < 3; ++j) {
    const double s = bootstrap.gauge_free.sensitivity(j);
    const double se =
        bootstrap.bias.bootstrap_std.sensitivity(j) / std::sqrt(replicates) / s;
    const double relative = bootstrap.bias.estimated.sensitivity(j) / s;
    const double analytic = automatic.bias.estimated.sensitivity(j) / s;
    std::printf("[ sensitivity %d: bootstrap bias %.5f, analytic %.5f, 2 sigma_r^2 / F^2 "
                "%.5f, se %.5f ]\n",
                j, relative, analytic, expected, se);
    EXPECT_NEAR(relative, expected, 4.0 * se) << j;
    EXPECT_NEAR(analytic, relative, 4.0 * se) << j;
    EXPECT_NEAR(
        automatic.bias.estimated.offset(j), bootstrap.bias.estimated.offset(j),
        4.0 * bootstrap.bias.bootstrap_std.offset(j) / std::sqrt(replicates))
        << j;
  }
}

// Where the data determine the calibration too weakly for the noise, the
// second-order expansion does not hold and the analytic correction must say
// so rather than answer (docs/MATH.md section 8.4): the turntable axis
// vertical with the field 1 deg from it, 3 uT per observation (the study's
// axis_vertical89). Most trials do not converge at all; of those whose
// uncorrected fit converges (3 % in the study), the analytic bias evaluated
// at its own corrected estimate moved by 46-94 standard errors there, far
// above the 5 allowed. The first of seeds 0, 1, ... whose plain fit
// converges is taken (deterministic). With the field 20 deg from the axis
// the correction is not refused (axis_vertical70: 1.83 standard errors at
// most over 1,000 trials).
TEST(FitBias, AnalyticCorrectionBeyondSecondOrderIsRefused) {
  const auto vertical = [](double field_from_axis_deg) {
    SimulatorOptions o = testing::SeedDesign(testing::NonDiagonalSensor());
    o.sensor.noise.setZero();
    // The axis north-south and the field's inclination its angle from the
    // axis (as test_fit_design.cc VerticalAxis).
    o.field.axis_azimuth_deg = 0.0;
    o.field.inclination_deg = field_from_axis_deg;
    return SimulateTurntable(o);
  };
  FitOptions plain = Options(BiasCorrection::kNone);
  plain.fallback = false;
  FitOptions analytic = Options(BiasCorrection::kAnalytic);
  analytic.fallback = false;
  const Dataset near_axis = vertical(1.0);
  int found = -1;
  for (int seed = 0; seed < 400 && found < 0; ++seed) {
    const Dataset data = Noisy(near_axis, 3.0, 7000 + static_cast<std::uint64_t>(seed));
    if (!FitCalibration(data, plain).IsSolutionUsable()) continue;
    found = seed;
    const FitResult r = FitCalibration(data, analytic);
    EXPECT_FALSE(r.bias.corrected);
    EXPECT_EQ(r.summary.status, FitStatus::kWeak) << r.summary.message;
    EXPECT_THAT(r.summary.message, HasSubstr("bias correction could not remove it"));
    bool said = false;
    for (const std::string& w : magcal::testing::Messages(r.summary.warnings)) {
      said = said || w.find("beyond second order") != std::string::npos;
    }
    EXPECT_TRUE(said);
  }
  ASSERT_GE(found, 0) << "no converging trial among 400 seeds";
  std::printf("[ field 1 deg from the axis: seed %d converges uncorrected ]\n", found);

  // At 20 deg the full model does not converge at this noise (none of
  // seeds 7-199 does) and the fallback fits the diagonal one. Its correction
  // is not refused as beyond second order; the fit is weak for another
  // reason: the diagonal model leaves the residual structure of the
  // sensor's cross-axis terms (held_misfit, docs/MATH.md section 5.7).
  const FitResult r =
      FitCalibration(Noisy(vertical(20.0), 3.0, 7), Options(BiasCorrection::kAnalytic));
  EXPECT_EQ(r.model, FitModel::kDiagonal) << r.model_reason;
  for (const std::string& w : magcal::testing::Messages(r.summary.warnings)) {
    EXPECT_EQ(w.find("beyond second order"), std::string::npos) << w;
  }
  EXPECT_EQ(r.summary.status, FitStatus::kWeak);
  EXPECT_THAT(r.summary.message,
              HasSubstr("the diagonal model does not fit the points"));
  EXPECT_GT(r.design.held_misfit_chi2,
            16.266);  // the 0.999 quantile of chi^2_3
}

TEST(FitBias, InvalidOptionsAreRejected) {
  FitOptions o;
  o.bias_replicates = 1;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("bias_replicates"));
  const Dataset data = CleanTurntable(testing::NonDiagonalSensor(), 90.0);
  EXPECT_THROW(FitCalibration(data, o), std::invalid_argument);
  o = FitOptions();
  o.bias_ratio_threshold = -1.0;
  EXPECT_FALSE(o.IsValid(&why));
  BiasCorrection c;
  EXPECT_TRUE(BiasCorrectionFromString("bootstrap", &c));
  EXPECT_EQ(c, BiasCorrection::kBootstrap);
  EXPECT_STREQ(ToString(BiasCorrection::kAuto), "auto");
  EXPECT_TRUE(BiasCorrectionFromString("analytic", &c));
  EXPECT_EQ(c, BiasCorrection::kAnalytic);
  EXPECT_FALSE(BiasCorrectionFromString("jackknife", &c));
}

TEST(FitBias, CalibrateJsonCarriesTheCorrection) {
  const Dataset data = Noisy(CleanTurntable(testing::NonDiagonalSensor(), 90.0), 2.0, 8);
  cli::CalibrateOptions options;
  options.field_magnitude = kField;
  options.fit.bias_correction = BiasCorrection::kBootstrap;
  const cli::CalibrateOutput out = cli::RunCalibrate(data, options);
  const nlohmann::json& f = out.json["fit"];
  ASSERT_TRUE(f["bias_correction"].is_object());
  const nlohmann::json& b = f["bias_correction"];
  EXPECT_EQ(b["method"], "bootstrap");
  EXPECT_EQ(b["replicates"], 32);
  for (const char* key : {"offset_bias", "sensitivity_bias", "offset_std",
                          "sensitivity_std", "noise"}) {
    ASSERT_TRUE(b[key].is_array()) << key;
    EXPECT_EQ(b[key].size(), 3u) << key;
  }
  EXPECT_TRUE(b["nonorthogonality_bias_deg"].contains("xy"));
  EXPECT_TRUE(b["noise_estimated"].get<bool>());
  EXPECT_GT(f["bias_ratio"].get<double>(), 0.3);
  EXPECT_NE(out.report.find("bias-corrected (bootstrap"), std::string::npos);
  // The same numbers as the library call.
  FitOptions fo;
  fo.field_magnitude = kField;
  fo.bias_correction = BiasCorrection::kBootstrap;
  const FitResult r = FitCalibration(data, fo);
  for (int j = 0; j < 3; ++j) {
    EXPECT_EQ(f["offset"][j].get<double>(), r.calibration.offset(j));
    EXPECT_EQ(b["offset_bias"][j].get<double>(), r.bias.estimated.offset(j));
  }

  // The analytic correction: no replicates and no spread.
  options.fit.bias_correction = BiasCorrection::kAnalytic;
  const cli::CalibrateOutput analytic = cli::RunCalibrate(data, options);
  const nlohmann::json& a = analytic.json["fit"]["bias_correction"];
  ASSERT_TRUE(a.is_object());
  EXPECT_EQ(a["method"], "analytic");
  EXPECT_EQ(a["replicates"], 0);
  for (const char* key : {"offset_bias", "sensitivity_bias", "noise"}) {
    ASSERT_TRUE(a[key].is_array()) << key;
  }
  for (const char* key : {"offset_std", "sensitivity_std", "nonorthogonality_std_deg"}) {
    EXPECT_TRUE(a[key].is_null()) << key;
  }
  EXPECT_NE(analytic.report.find("bias-corrected (analytic"), std::string::npos);
  EXPECT_EQ(analytic.report.find("bootstrap std"), std::string::npos);

  options.fit.bias_correction = BiasCorrection::kNone;
  const cli::CalibrateOutput plain = cli::RunCalibrate(data, options);
  EXPECT_TRUE(plain.json["fit"]["bias_correction"].is_null());
}

TEST(FitBias, CommandLineOption) {
  const auto dir = testing::ScratchDir();
  const auto csv = dir / "noisy.csv";
  ASSERT_EQ(testing::RunMagcal("simulate --samples-per-step 1 --noise 2 --seed 3 -o '" +
                               csv.string() + "'")
                .status,
            0);
  const auto run = testing::RunMagcal("calibrate '" + csv.string() +
                                      "' --field 48.5 --json -");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  // The default is auto, and 2 uT on one sample per step is well above
  // the threshold.
  EXPECT_TRUE(j["fit"]["bias_correction"].is_object());
  EXPECT_EQ(j["fit"]["bias_correction"]["method"], "analytic");
  const auto off = testing::RunMagcal("calibrate '" + csv.string() +
                                      "' --field 48.5 --bias-correction none --json -");
  ASSERT_EQ(off.status, 0) << off.err;
  EXPECT_TRUE(nlohmann::json::parse(off.out)["fit"]["bias_correction"].is_null());
  const auto bad = testing::RunMagcal("calibrate '" + csv.string() +
                                      "' --bias-correction jackknife --json -");
  EXPECT_NE(bad.status, 0);
  EXPECT_THAT(bad.err, HasSubstr("--bias-correction"));
  EXPECT_TRUE(bad.out.empty());
}

}  // namespace
}  // namespace magcal
