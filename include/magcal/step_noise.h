// The standard error of each turntable step mean, for weighting the fits.
//
// A step of n samples has the mean's standard error sigma / sqrt(n). Its own
// sample standard deviation estimates sigma with n - 1 degrees of freedom:
// with 4 samples (3 degrees of freedom) it is off by a factor of 2 either
// way in one step of six, and weighting by it costs the fits a multiple of
// their Cramer-Rao bound (bench/README.md). The noise the steps share, pooled over the whole
// test (EstimateStepNoise: sum_s (n_s - 1) s_s^2 / sum_s (n_s - 1), with
// thousands of degrees of freedom), has no such scatter. So each channel's
// steps get the pooled sigma_j / sqrt(n_s), unless Bartlett's test of equal
// variances says the noise really differs between steps (p below
// `heterogeneity_p`); then that channel keeps each step's own standard
// error. docs/MATH.md section 2.5.
#ifndef MAGCAL_STEP_NOISE_H_
#define MAGCAL_STEP_NOISE_H_

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magcal/sweep_data.h"

namespace magcal {

enum class StepWeighting {
  kAuto,     // pooled, per channel unless Bartlett's test rejects it
  kPooled,   // pooled always
  kPerStep,  // each step's own standard error (pooled where it has none)
};
// "auto", "pooled", "per_step".
const char* ToString(StepWeighting weighting);
bool StepWeightingFromString(const std::string& text, StepWeighting* weighting);

struct StepSigmas {
  // False when no step has two or more samples: no noise to weight by (the
  // fits then use unit weights or their own residuals).
  bool available = false;
  // Per step (in data.steps order), the standard error of its mean, raw
  // units.
  std::vector<Eigen::Vector3d> sigma;
  // Per channel: whether the pooled noise was used.
  std::array<bool, 3> pooled = {false, false, false};
  // Per channel: Bartlett's statistic over the steps with a spread, its
  // degrees of freedom (steps - 1) and the upper-tail p-value (NaN where
  // the test was not run: fewer than two such steps, or kPooled/kPerStep).
  Eigen::Vector3d bartlett_statistic = Eigen::Vector3d::Zero();
  int bartlett_dof = 0;
  Eigen::Vector3d bartlett_p = Eigen::Vector3d::Zero();
};

// kAuto keeps the pooled noise of a channel unless Bartlett's p-value is
// below heterogeneity_p (1e-3: with 360 equal-variance steps a false
// rejection happens in one test of a thousand).
StepSigmas EstimateStepSigmas(const Dataset& data,
                              StepWeighting weighting = StepWeighting::kAuto,
                              double heterogeneity_p = 1e-3);

// The upper tail of the chi-square distribution with k degrees of freedom,
// P(X > x) (the regularised incomplete gamma function Q(k/2, x/2)).
double ChiSquareUpperTail(double x, int k);

}  // namespace magcal

#endif  // MAGCAL_STEP_NOISE_H_
