// How the fits weighted the step means, in words (FitResult and
// TurntableFitResult::points.step_weighting).
#ifndef MAGCAL_ESTIMATORS_COMMON_STEP_WEIGHTS_H_
#define MAGCAL_ESTIMATORS_COMMON_STEP_WEIGHTS_H_

#include <cstddef>
#include <string>

#include "magcal/step_noise.h"

namespace magcal::internal {

// "pooled" or "per_step" when every channel has the same, else per channel
// ("pooled x y, per_step z": kAuto where Bartlett's test rejected equal
// variances in some); `none` when the data have no within-step noise.
inline std::string DescribeStepWeights(const StepSigmas& w, const char* none) {
  if (!w.available) return none;
  std::string pooled, own;
  for (int j = 0; j < 3; ++j) {
    std::string& to = w.pooled[static_cast<std::size_t>(j)] ? pooled : own;
    to += std::string(" ") + "xyz"[j];
  }
  if (own.empty()) return "pooled";
  if (pooled.empty()) return "per_step";
  return "pooled" + pooled + ", per_step" + own;
}

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_COMMON_STEP_WEIGHTS_H_
