// The standard errors of the step means: pooled noise, Bartlett's test.
#include "magcal/step_noise.h"

#include <cmath>
#include <limits>
#include <string>

#include <unsupported/Eigen/SpecialFunctions>

#include "internal/enum_table.h"

namespace magcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Bartlett's statistic for equal variances of channel j over the steps with
// two or more samples and a spread:
//   T = ((N - k) ln S_p^2 - sum_i (n_i - 1) ln s_i^2) / C,
//   C = 1 + (sum_i 1 / (n_i - 1) - 1 / (N - k)) / (3 (k - 1)),
// S_p^2 the pooled variance of those steps; T ~ chi-square(k - 1) when the
// variances are equal (Bartlett 1937; NIST/SEMATECH e-Handbook 1.3.5.7).
// Sets *k to the number of steps used.
double BartlettStatistic(const Dataset& data, int j, int* k) {
  double dof = 0.0, pooled = 0.0, log_sum = 0.0, inverse_sum = 0.0;
  *k = 0;
  for (const Step& s : data.steps) {
    const double v = s.stddev(j) * s.stddev(j);
    if (s.count < 2 || !(v > 0.0)) continue;
    const double nu = s.count - 1;
    dof += nu;
    pooled += nu * v;
    log_sum += nu * std::log(v);
    inverse_sum += 1.0 / nu;
    ++*k;
  }
  if (*k < 2) return kNaN;
  pooled /= dof;
  const double c = 1.0 + (inverse_sum - 1.0 / dof) / (3.0 * (*k - 1));
  return (dof * std::log(pooled) - log_sum) / c;
}

constexpr internal::EnumName<StepWeighting> kStepWeightingNames[] = {
    {StepWeighting::kAuto, "auto"},
    {StepWeighting::kPooled, "pooled"},
    {StepWeighting::kPerStep, "per_step"},
};

}  // namespace

// A value outside the enum is "?" here, not "unknown", as it always was.
const char* ToString(StepWeighting weighting) {
  return internal::NameOf(weighting, kStepWeightingNames, "?");
}

bool StepWeightingFromString(const std::string& text, StepWeighting* weighting) {
  return internal::ValueOf(text, kStepWeightingNames, weighting);
}

double ChiSquareUpperTail(double x, int k) {
  if (k <= 0 || std::isnan(x)) return kNaN;
  if (x <= 0.0) return 1.0;
  return Eigen::numext::igammac(0.5 * k, 0.5 * x);
}

StepSigmas EstimateStepSigmas(const Dataset& data, StepWeighting weighting,
                              double heterogeneity_p) {
  StepSigmas r;
  r.bartlett_statistic.setConstant(kNaN);
  r.bartlett_p.setConstant(kNaN);
  const NoiseEstimate noise = EstimateStepNoise(data);
  if (!noise.valid() || !(noise.per_channel.array() > 0.0).all()) return r;
  r.available = true;
  for (int j = 0; j < 3; ++j) {
    bool pooled = weighting != StepWeighting::kPerStep;
    if (weighting == StepWeighting::kAuto) {
      int k = 0;
      r.bartlett_statistic(j) = BartlettStatistic(data, j, &k);
      r.bartlett_dof = std::max(k - 1, 0);
      r.bartlett_p(j) = ChiSquareUpperTail(r.bartlett_statistic(j), k - 1);
      pooled = !(r.bartlett_p(j) < heterogeneity_p);
    }
    r.pooled[static_cast<std::size_t>(j)] = pooled;
  }
  r.sigma.reserve(data.steps.size());
  for (const Step& s : data.steps) {
    const double n = std::max(s.count, 1);
    const Eigen::Vector3d own = s.StandardError();
    Eigen::Vector3d sigma;
    for (int j = 0; j < 3; ++j) {
      const double shared = noise.per_channel(j) / std::sqrt(n);
      const bool own_usable = s.count > 1 && own(j) > 0.0;
      sigma(j) = r.pooled[static_cast<std::size_t>(j)] || !own_usable ? shared : own(j);
    }
    r.sigma.push_back(sigma);
  }
  return r;
}

}  // namespace magcal
