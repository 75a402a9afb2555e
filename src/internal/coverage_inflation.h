// How much one-sided coverage inflates the norm fit's offset standard
// errors over those of the same points spread over the whole sphere: the
// factor by which its second-order noise bias grows in standard errors
// (magcal/fit.h, BiasCorrection::kAuto; docs/MATH.md section 3.3).
#ifndef MAGCAL_INTERNAL_COVERAGE_INFLATION_H_
#define MAGCAL_INTERNAL_COVERAGE_INFLATION_H_

#include <vector>

#include <Eigen/Core>

#include "magcal/calibration.h"
#include "magcal/fit.h"

namespace magcal::internal {

// At the fitted calibration `c`, per point i: y = M (b_i - o), u = y / |y|,
// g_i the gradient of the norm residual |y| - F in the model's parameters
// (ModelBasis of the chart: the free entries of M in the gauge, then o),
// w_i the fit's weight (1 / s_i^2 with per-point sigmas, s_i^2 =
// u^T M diag(sigma_i^2) M^T u; else 1). The offset's standard errors from
// the information sum w_i g_i g_i^T, over those of the same weights with
// the field directions uniform over the sphere, where the offset decouples
// from M and its information is sum w_i M^T M / 3. Returns the largest
// ratio over the three axes (about 1 for the whole sphere, for a turntable's
// three great circles too; several where one side is missing), or 0 when
// the information is singular.
double OffsetErrorInflation(const std::vector<Eigen::Vector3d>& points,
                            const std::vector<Eigen::Vector3d>& sigma,
                            const Calibration& c, Gauge gauge, FitModel model);

}  // namespace magcal::internal

#endif  // MAGCAL_INTERNAL_COVERAGE_INFLATION_H_
