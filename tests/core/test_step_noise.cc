// The step means' standard errors (step_noise.h): pooled noise and
// Bartlett's test of equal variances.
#include "magcal/step_noise.h"

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

namespace magcal {
namespace {

TEST(ChiSquareUpperTail, ClosedFormsAndTables) {
  // k = 2: Q = exp(-x/2); k = 4: Q = exp(-x/2) (1 + x/2), exactly.
  for (double x : {0.37, 2.9, 11.3}) {
    EXPECT_NEAR(ChiSquareUpperTail(x, 2), std::exp(-x / 2), 1e-14 * std::exp(-x / 2)) << x;
    EXPECT_NEAR(ChiSquareUpperTail(x, 4), std::exp(-x / 2) * (1 + x / 2), 1e-13) << x;
  }
  // The 5 % points of the tables: 3.841459 (k = 1), 18.307038 (k = 10).
  EXPECT_NEAR(ChiSquareUpperTail(3.841459, 1), 0.05, 1e-7);
  EXPECT_NEAR(ChiSquareUpperTail(18.307038, 10), 0.05, 1e-7);
  EXPECT_EQ(ChiSquareUpperTail(0.0, 3), 1.0);
  EXPECT_TRUE(std::isnan(ChiSquareUpperTail(1.0, 0)));
}

// `steps` steps of `count` samples each; channel j's noise in step i is
// sigma(j) times (the `loud` factor for the second half of the steps).
Dataset Steps(int steps, int count, const Eigen::Vector3d& sigma, double loud,
              unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01;
  Dataset d;
  d.kind = DataKind::kTurntable;
  for (int i = 0; i < steps; ++i) {
    StepAccumulator acc;
    const double f = i < steps / 2 ? 1.0 : loud;
    const Eigen::Vector3d truth(13.7 * std::cos(i * 0.0174), 2.9, -8.1 * std::sin(i * 0.0174));
    for (int k = 0; k < count; ++k) {
      acc.Add(Sweep::kZ, i, truth + f * sigma.cwiseProduct(Eigen::Vector3d(n01(rng), n01(rng), n01(rng))));
    }
    for (const Step& s : acc.Finish()) d.steps.push_back(s);
  }
  return d;
}

TEST(StepSigmas, EqualNoiseIsPooled) {
  // 360 steps of 4 samples with the same noise: Bartlett's test keeps the
  // pooled noise (a false rejection at p < 1e-3 would be a one-in-a-
  // thousand event for this fixed seed), and every step gets the pooled
  // sigma over sqrt(4). The pooled estimate has 1,080 degrees of freedom:
  // relative standard error 1 / sqrt(2 * 1080) = 2.2 %; 4 of those is 8.6 %.
  const Eigen::Vector3d sigma(0.31, 0.27, 0.43);
  const Dataset d = Steps(360, 4, sigma, 1.0, 20261215);
  const StepSigmas s = EstimateStepSigmas(d);
  ASSERT_TRUE(s.available);
  ASSERT_EQ(s.sigma.size(), 360u);
  EXPECT_EQ(s.bartlett_dof, 359);
  const NoiseEstimate pooled = EstimateStepNoise(d);
  for (int j = 0; j < 3; ++j) {
    EXPECT_TRUE(s.pooled[static_cast<std::size_t>(j)]) << j << " p " << s.bartlett_p(j);
    EXPECT_GT(s.bartlett_p(j), 1e-3);
    EXPECT_NEAR(pooled.per_channel(j), sigma(j), 0.086 * sigma(j));
    for (const Eigen::Vector3d& e : s.sigma) EXPECT_DOUBLE_EQ(e(j), pooled.per_channel(j) / 2.0);
  }
}

TEST(StepSigmas, UnequalNoiseKeepsEachStepsOwn) {
  // Half the steps three times as noisy: Bartlett's statistic for 360
  // steps of 10 samples is then in the thousands (chi-square 359 has mean
  // 359 and standard deviation 27), p far below 1e-3, so each step keeps
  // its own standard error.
  const Dataset d = Steps(360, 10, Eigen::Vector3d(0.2, 0.2, 0.2), 3.0, 5);
  const StepSigmas s = EstimateStepSigmas(d);
  ASSERT_TRUE(s.available);
  for (int j = 0; j < 3; ++j) {
    EXPECT_FALSE(s.pooled[static_cast<std::size_t>(j)]) << j;
    EXPECT_LT(s.bartlett_p(j), 1e-12);
    for (std::size_t i = 0; i < d.steps.size(); ++i) {
      EXPECT_DOUBLE_EQ(s.sigma[i](j), d.steps[i].StandardError()(j));
    }
  }
  // Asked for, the pooled noise is used anyway; the per-step choice keeps
  // each step's own.
  const StepSigmas p = EstimateStepSigmas(d, StepWeighting::kPooled);
  EXPECT_TRUE(p.pooled[0] && p.pooled[1] && p.pooled[2]);
  EXPECT_DOUBLE_EQ(p.sigma[0](1), EstimateStepNoise(d).per_channel(1) / std::sqrt(10.0));
  EXPECT_TRUE(std::isnan(p.bartlett_p(0)));
  const StepSigmas q = EstimateStepSigmas(Steps(360, 4, Eigen::Vector3d(0.3, 0.3, 0.3), 1.0, 9),
                                          StepWeighting::kPerStep);
  EXPECT_FALSE(q.pooled[0] || q.pooled[1] || q.pooled[2]);
}

TEST(StepSigmas, SingleSampleStepsHaveNoNoise) {
  const StepSigmas s = EstimateStepSigmas(Steps(100, 1, Eigen::Vector3d(0.3, 0.3, 0.3), 1.0, 1));
  EXPECT_FALSE(s.available);
  EXPECT_TRUE(s.sigma.empty());
}

TEST(StepWeighting, Strings) {
  for (StepWeighting w : {StepWeighting::kAuto, StepWeighting::kPooled, StepWeighting::kPerStep}) {
    StepWeighting back = StepWeighting::kAuto;
    EXPECT_TRUE(StepWeightingFromString(ToString(w), &back));
    EXPECT_EQ(back, w);
  }
  StepWeighting w = StepWeighting::kPooled;
  EXPECT_FALSE(StepWeightingFromString("pool", &w));
  EXPECT_EQ(w, StepWeighting::kPooled);
}

}  // namespace
}  // namespace magcal
