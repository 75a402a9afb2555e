// A generic Monte Carlo of an estimator's gauge-free quantities, to hold
// against the Cramer-Rao bound (include/magcal/crlb.h). Any estimator plugs
// in as a function Dataset -> std::optional<Eigen::Matrix<double, 15, 1>>
// (the GaugeFreeVector order; std::nullopt for a failed estimate).
#ifndef MAGCAL_TESTS_CRLB_MONTE_CARLO_H_
#define MAGCAL_TESTS_CRLB_MONTE_CARLO_H_

#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>

#include <Eigen/Core>

#include "magcal/crlb.h"
#include "magcal/sweep_data.h"

namespace magcal::testing {

using GaugeFreeVectorType = Eigen::Matrix<double, kGaugeFreeSize, 1>;

struct MonteCarloStats {
  int trials = 0;
  int failures = 0;
  GaugeFreeVectorType bias = GaugeFreeVectorType::Zero();    // mean error
  GaugeFreeVectorType rmse = GaugeFreeVectorType::Zero();    // sqrt(mean error^2)
  GaugeFreeVectorType stddev = GaugeFreeVectorType::Zero();  // about the mean
};

// Runs `trials` trials: trial t simulates simulate(seed + t), estimates, and
// compares with `truth`. Entries the estimator leaves NaN stay NaN.
inline MonteCarloStats RunGaugeFreeMonteCarlo(
    const std::function<Dataset(std::uint64_t seed)>& simulate,
    const std::function<std::optional<GaugeFreeVectorType>(const Dataset&)>&
        estimate,
    const GaugeFreeVectorType& truth, int trials, std::uint64_t seed) {
  MonteCarloStats stats;
  GaugeFreeVectorType sum = GaugeFreeVectorType::Zero();
  GaugeFreeVectorType sum2 = GaugeFreeVectorType::Zero();
  for (int t = 0; t < trials; ++t) {
    const Dataset data = simulate(seed + static_cast<std::uint64_t>(t));
    const std::optional<GaugeFreeVectorType> q = estimate(data);
    if (!q) {
      ++stats.failures;
      continue;
    }
    const GaugeFreeVectorType e = *q - truth;
    sum += e;
    sum2 += e.cwiseAbs2();
    ++stats.trials;
  }
  const double n = static_cast<double>(stats.trials);
  stats.bias = sum / n;
  stats.rmse = (sum2 / n).cwiseSqrt();
  stats.stddev =
      ((sum2 - n * stats.bias.cwiseAbs2()) / (n - 1.0)).cwiseMax(0.0).cwiseSqrt();
  return stats;
}

}  // namespace magcal::testing

#endif  // MAGCAL_TESTS_CRLB_MONTE_CARLO_H_
