// Scale-free fits (docs/MATH.md section 3.5): the readings are multiplied
// by a power of two before the norm fit and the known-angle fit, so that
// they lie near 1 whatever their units (nT, gauss, counts, 1e150), and the
// result is mapped back. A power of two changes only the exponent, so the
// scaled readings are exact and the fit sees the same mantissas; with
// b = s b~ the calibration of eq 1 is M = M~ / s, o = s o~, W = s W~, and
// every quantity in raw units scales by s (field units, angles and ratios
// do not change). Each fit maps its own result back (UnscaleFitResult in
// norm_fit/fit.cc, UnscaleTurntableFitResult in turntable/turntable_fit.cc).
#ifndef MAGCAL_ESTIMATORS_COMMON_READING_SCALE_H_
#define MAGCAL_ESTIMATORS_COMMON_READING_SCALE_H_

#include "magcal/calibration.h"
#include "magcal/sweep_data.h"

namespace magcal::internal {

// The power of two 2^k nearest the largest |reading| (k = round(log2)):
// readings divided by it lie in [0.7, 1.42) at most, so that nothing a fit
// squares or multiplies overflows or underflows, and the solver's relative
// tolerances (the parameter tolerance compares a step with |x|, offsets and
// M's entries together) mean the same in any units. 1 for empty or
// non-finite data (the fits' own checks name those) and for readings
// already in [0.7, 1.42).
double ReadingScale(const Dataset& data);

// The data with every reading, step mean and step spread divided by s (a
// power of two: exact).
Dataset ScaleReadings(const Dataset& data, double s);

// A calibration of readings b~ = b / s as one of b.
Calibration UnscaleCalibration(const Calibration& c, double s);
GaugeFreeParameters UnscaleGaugeFree(const GaugeFreeParameters& g, double s);

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_COMMON_READING_SCALE_H_
