// Gross outliers: readings that no calibration of the rest explains (a
// saturated or dropped reading, a wrong sweep label or angle, a step with a
// spike in it), found by residuals against a median-based scale with a
// threshold set by the number of points (docs/MATH.md section 2.9).
#ifndef MAGCAL_DIAGNOSTICS_OUTLIERS_H_
#define MAGCAL_DIAGNOSTICS_OUTLIERS_H_

#include <cstddef>
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/sweep_data.h"

namespace magcal::internal {

// One point left out: its index in Dataset::steps (turntable) or
// Dataset::samples (free rotation), its robust score (|residual| over the
// robust scale) and why.
struct FlaggedPoint {
  std::size_t index = 0;
  double score = 0.0;
  std::string reason;
};

// The threshold t(n) that n points from a normal distribution all stay
// below with probability 1 - alpha, |z| <= t: the upper alpha / (2 n)
// quantile of N(0, 1) (Bonferroni; 4.4 for n = 1,000 at alpha = 0.01, 4.9
// for 10,000).
double OutlierThreshold(std::size_t n, double alpha = 0.01);

// Turntable steps: each sweep's step means fitted with b_j = c_j + u_j cos
// theta + v_j sin theta (weighted by the steps' sample counts), residuals
// times sqrt(count) against 1.4826 MAD per channel; steps beyond
// OutlierThreshold(3 n) (1 + 3.5 / sqrt(n)) in any channel (the factor: the
// MAD's own uncertainty, three of its standard errors) are left out and the sweep refitted
// (up to three rounds). A sweep of fewer than 8 steps is not screened, and
// one where more than a fifth of the steps would go keeps them all (that is
// a model the sinusoid does not describe, for the estimators to name).
std::vector<FlaggedPoint> FlagTurntableSteps(const Dataset& data);

// Free-rotation samples far outside the cloud: the distance from the
// coordinate-wise median beyond 20 times the median distance and beyond
// OutlierThreshold(n) (1 + 3.5 / sqrt(n)) robust scales of the distances (a saturated or wildly
// wrong reading). At most 1 % of the samples; where more would be flagged,
// none are.
std::vector<FlaggedPoint> FlagFarSamples(const Dataset& data);

// Free-rotation samples whose calibrated norm |M (b - o)| - field lies
// beyond OutlierThreshold(n) (1 + 3.5 / sqrt(n)) robust scales (1.4826
// MAD) of the others', at
// most 1 % of them (none where more would be).
std::vector<FlaggedPoint> FlagNormResiduals(const Dataset& data, const Calibration& c,
                                            double field);

// `data` without the flagged steps or samples.
Dataset WithoutFlagged(const Dataset& data, const std::vector<FlaggedPoint>& flagged);

}  // namespace magcal::internal

#endif  // MAGCAL_DIAGNOSTICS_OUTLIERS_H_
