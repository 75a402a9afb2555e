// The robust losses of the fits (RobustLoss) as Ceres loss functions, and
// the scale they take from a fit's residuals.
#ifndef MAGCAL_ESTIMATORS_COMMON_ROBUST_LOSS_H_
#define MAGCAL_ESTIMATORS_COMMON_ROBUST_LOSS_H_

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include <ceres/loss_function.h>

#include "magcal/estimator_options.h"

namespace magcal::internal {

// Huber or Cauchy with scale a (rho(s) = s for s <= a^2 with Huber); null
// for kNone.
inline std::unique_ptr<ceres::LossFunction> MakeLoss(RobustLoss loss, double scale) {
  switch (loss) {
    case RobustLoss::kHuber: return std::make_unique<ceres::HuberLoss>(scale);
    case RobustLoss::kCauchy: return std::make_unique<ceres::CauchyLoss>(scale);
    case RobustLoss::kNone: break;
  }
  return nullptr;
}

// The median of |v| (the upper middle one for an even count; 0 when
// empty): 1.4826 times it estimates the standard deviation of residuals v.
inline double MedianAbs(std::vector<double> v) {
  if (v.empty()) return 0.0;
  for (double& x : v) x = std::abs(x);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// The loss's usual tuning constant in standard deviations of a residual:
// 95 % efficiency at the normal (1.345 Huber, 2.385 Cauchy).
inline double LossTuning(RobustLoss loss) {
  return loss == RobustLoss::kHuber ? 1.345 : 2.385;
}

// The weight the loss gives a residual block of squared norm s relative to
// least squares, rho'(s): below 0.5 it is discounted.
inline double LossWeight(RobustLoss loss, double scale, double s) {
  const double a2 = scale * scale;
  switch (loss) {
    case RobustLoss::kHuber: return s <= a2 ? 1.0 : std::sqrt(a2 / s);
    case RobustLoss::kCauchy: return 1.0 / (1.0 + s / a2);
    case RobustLoss::kNone: break;
  }
  return 1.0;
}

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_COMMON_ROBUST_LOSS_H_
