#include "magcal/allan.h"

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace magcal {
namespace {

// NIST SP 1065 reference data (docs/MATH.md section 7).
const std::vector<double> kNist9 = {892, 809, 823, 798, 671,
                                    644, 883, 903, 677};

// 1000 values y = n / 2147483647, n_1 = 1234567890,
// n <- 16807 n mod (2^31 - 1).
std::vector<double> Nist1000() {
  std::vector<double> y;
  std::int64_t n = 1234567890;
  for (int i = 0; i < 1000; ++i) {
    y.push_back(static_cast<double>(n) / 2147483647.0);
    n = (16807 * n) % 2147483647;
  }
  return y;
}

void ExpectRelative(double actual, double expected, double tol) {
  EXPECT_NEAR(actual / expected, 1.0, tol) << actual << " vs " << expected;
}

TEST(Allan, NistNineValues) {
  const std::vector<double> adev = NonOverlappingAllanDeviation(kNist9, {1, 2});
  ExpectRelative(adev[0], 91.22945, 1e-6);
  ExpectRelative(adev[1], 115.8082, 1e-6);
  const std::vector<double> oadev = OverlappingAllanDeviation(kNist9, {2});
  ExpectRelative(oadev[0], 85.95287, 1e-6);
  // m = 1: overlapping and non-overlapping are the same estimator.
  EXPECT_NEAR(OverlappingAllanDeviation(kNist9, {1})[0], adev[0],
              1e-12 * adev[0]);
}

TEST(Allan, NistThousandValues) {
  const std::vector<double> y = Nist1000();
  const std::vector<double> adev =
      NonOverlappingAllanDeviation(y, {1, 10, 100});
  ExpectRelative(adev[0], 0.2922319, 1e-6);
  ExpectRelative(adev[1], 0.09965736, 1e-6);
  ExpectRelative(adev[2], 0.03897804, 1e-6);
  const std::vector<double> oadev = OverlappingAllanDeviation(y, {10, 100});
  ExpectRelative(oadev[0], 0.09159953, 1e-6);
  ExpectRelative(oadev[1], 0.03241343, 1e-6);
}

TEST(Allan, ComputeAllanAgreesWithTheSingleChannelFunctions) {
  const std::vector<double> y = Nist1000();
  Eigen::MatrixX3d samples(y.size(), 3);
  for (std::size_t i = 0; i < y.size(); ++i) {
    // Channels: y, 3.7 y - 41.2 (ADEV scales by 3.7, ignores the constant),
    // and y reversed in time (same ADEV).
    samples(static_cast<Eigen::Index>(i), 0) = y[i];
    samples(static_cast<Eigen::Index>(i), 1) = 3.7 * y[i] - 41.2;
    samples(static_cast<Eigen::Index>(i), 2) = y[y.size() - 1 - i];
  }
  AllanOptions options;
  options.rate_hz = 4.0;
  options.tau_s = {2.5, 25.0, 0.25};  // m = 10, 100, 1 (sorted on output)
  const AllanResult r = ComputeAllan(samples, options);
  ASSERT_EQ(r.m, (std::vector<std::int64_t>{1, 10, 100}));
  EXPECT_DOUBLE_EQ(r.tau_s[1], 2.5);
  ExpectRelative(r.oadev(0, 1), 0.09159953, 1e-6);
  ExpectRelative(r.oadev(1, 1), 3.7 * 0.09159953, 1e-6);
  ExpectRelative(r.oadev(2, 2), 0.03241343, 1e-6);
  ExpectRelative(r.adev(0, 0), 0.2922319, 1e-6);
  ExpectRelative(r.adev(2, 2), 0.03897804, 1e-6);
  ExpectRelative(r.white_noise(0), 0.2922319, 1e-6);
  EXPECT_NEAR(r.white_noise_density(0), r.white_noise(0) * std::sqrt(0.25),
              1e-15);
  // The relative error of each tau: 1 / sqrt(2 (n - 1)), n = floor(1000 / m)
  // clusters: 1000, 100 and 10.
  ASSERT_EQ(r.relative_error.size(), 3u);
  EXPECT_DOUBLE_EQ(r.relative_error[0], 1.0 / std::sqrt(2.0 * 999.0));
  EXPECT_DOUBLE_EQ(r.relative_error[1], 1.0 / std::sqrt(2.0 * 99.0));
  EXPECT_DOUBLE_EQ(r.relative_error[2], 1.0 / std::sqrt(2.0 * 9.0));
}

TEST(Allan, OctaveGridStopsAtTheClusterLimit) {
  // 1000 / 64 = 15 >= 8 clusters, 1000 / 128 = 7 < 8.
  EXPECT_EQ(OctaveGrid(1000, 8),
            (std::vector<std::int64_t>{1, 2, 4, 8, 16, 32, 64}));
  // (M - 1) / 2 bounds the overlapping estimator: M = 9 allows m <= 4.
  EXPECT_EQ(OctaveGrid(9, 2), (std::vector<std::int64_t>{1, 2, 4}));
  EXPECT_TRUE(OctaveGrid(2, 2).empty());
}

TEST(Allan, RejectsTausOutsideTheRecord) {
  EXPECT_THROW(OverlappingAllanDeviation(kNist9, {5}), std::invalid_argument);
  EXPECT_THROW(NonOverlappingAllanDeviation(kNist9, {5}),
               std::invalid_argument);
  Eigen::MatrixX3d samples = Eigen::MatrixX3d::Ones(9, 3);
  AllanOptions options;
  EXPECT_THROW(ComputeAllan(samples, options),
               std::invalid_argument);  // no rate
  options.rate_hz = 1.0;
  options.tau_s = {5.0};
  EXPECT_THROW(ComputeAllan(samples, options), std::invalid_argument);
}

// White noise of sigma per sample: ADEV(m) = sigma / sqrt(m). The
// non-overlapping estimate at m has n - 1 = M / m - 1 chi-square degrees of
// freedom, so its relative standard deviation is about 1 / sqrt(2 (n - 1));
// the overlapping one is no worse. Tolerance: 4 of those.
TEST(Allan, WhiteNoiseFallsAsOneOverSqrtM) {
  const Eigen::Index n = 1 << 18;
  const Eigen::Vector3d sigma(0.0437, 0.291, 1.83);
  std::mt19937_64 rng(20101);  // fixed seed, to keep the test repeatable
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixX3d samples(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int j = 0; j < 3; ++j)
      samples(i, j) = 21.7 * j + sigma(j) * normal(rng);
  }
  AllanOptions options;
  options.rate_hz = 75.0;
  const AllanResult r = ComputeAllan(samples, options);
  ASSERT_GE(r.m.size(), 10u);
  for (std::size_t i = 0; i < r.m.size(); ++i) {
    const double m = static_cast<double>(r.m[i]);
    const double clusters = std::floor(static_cast<double>(n) / m);
    const double tol = 4.0 / std::sqrt(2.0 * (clusters - 1.0));
    for (int j = 0; j < 3; ++j) {
      const double expected = sigma(j) / std::sqrt(m);
      EXPECT_NEAR(r.oadev(j, static_cast<Eigen::Index>(i)) / expected, 1.0, tol)
          << "channel " << j << " m " << m;
      EXPECT_NEAR(r.adev(j, static_cast<Eigen::Index>(i)) / expected, 1.0, tol)
          << "channel " << j << " m " << m;
    }
  }
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(r.white_noise(j) / sigma(j), 1.0,
                4.0 / std::sqrt(2.0 * (n - 1)));
  }
}

// White noise sigma plus a random walk of step q per sample: for m >> 1,
// AVAR(m) ~ sigma^2 / m + q^2 m / 3, minimal at m* = sqrt(3) sigma / q. At
// m = 2 m* or m* / 2 the variance is (2 + 1/2) / 2 = 1.25 times the minimum,
// well above the estimator's scatter there (a few hundred clusters, ~10 %),
// so the recommended m must lie within a factor 2 of m*.
TEST(Allan, RecommendsTheMinimumOfWhiteNoisePlusRandomWalk) {
  const Eigen::Index n = 1 << 20;
  const double sigma = 0.37, q = sigma / 1000.0;  // m* = 1732
  const double m_star = std::sqrt(3.0) * sigma / q;
  std::mt19937_64 rng(952);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixX3d samples(n, 3);
  Eigen::Vector3d walk = Eigen::Vector3d::Zero();
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int j = 0; j < 3; ++j) {
      walk(j) += q * normal(rng);
      samples(i, j) = walk(j) + sigma * normal(rng);
    }
  }
  AllanOptions options;
  options.rate_hz = 100.0;
  const AllanResult r = ComputeAllan(samples, options);
  EXPECT_TRUE(r.minimum_found);
  const double rec = static_cast<double>(r.recommended_samples_per_step);
  EXPECT_GE(rec, m_star / 2.0);
  EXPECT_LE(rec, m_star * 2.0);
  for (int j = 0; j < 3; ++j) {
    const double at_min =
        static_cast<double>(r.m[static_cast<std::size_t>(r.index_at_min(j))]);
    EXPECT_GE(at_min, m_star / 2.0);
    EXPECT_LE(at_min, m_star * 2.0);
  }
}

}  // namespace
}  // namespace magcal
