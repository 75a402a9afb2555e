// The analytic second-order bias of the norm fit (magcal/fit.h,
// BiasCorrection::kAnalytic; derivation in docs/MATH.md section 8.4).
//
// The fit solves sum_i c_i r_i grad r_i = 0, r_i = |M (b_i - o)| - F, c_i
// its weights. With noise e_i (covariance S_i) on the true points b_i,
// E[r_i grad r_i] is not zero at the true parameters but, to second order
// in the noise,
//   E[psi_i] = 1/2 tr(S_i d2r/db2) grad r_i + (d grad r_i / db) S_i dr/db,
// so the estimate is off by beta = -A^-1 sum_i c_i E[psi_i], A = sum_i c_i
// grad r_i grad r_i^T the Gauss-Newton information (the estimating
// equation's Taylor expansion; the terms left out are of order sigma^2 / n
// and sigma^4). Evaluated at the fitted ellipsoid's points: the bias
// corrected estimate theta - beta has a bias of those orders.
#ifndef MAGCAL_ESTIMATORS_NORM_FIT_BIAS_H_
#define MAGCAL_ESTIMATORS_NORM_FIT_BIAS_H_

#include <vector>

#include <Eigen/Core>

#include "magcal/calibration.h"
#include "magcal/fit.h"

namespace magcal::internal {

// One point's expected estimating function E[psi] (9: the 6 entries of M in
// the gauge's chart, GaugedMatrix, then o) at the point b on the surface,
// with per-channel noise standard deviations s (diagonal S), for
// M and o of `c` (F enters through the point only: r = 0 on the surface).
// False where M (b - o) = 0.
bool ExpectedScore(const Eigen::Vector3d& b, const Eigen::Vector3d& s, const Calibration& c,
                   Gauge gauge, Eigen::Matrix<double, 9, 1>* score,
                   Eigen::Matrix<double, 9, 1>* gradient);

// The second-order bias beta of the chart's 9 parameters (GaugedParameters,
// then o) of the model's fit, for the points `on_surface` (on the fitted
// ellipsoid), their noise `s` (per point, or one entry for all) and weights
// `c` (per point, or empty for 1). Zero outside the model's directions
// (ModelBasis). False when the information is singular or a point lies at
// the offset.
// With `information` (optional): the Fisher information of the model's k
// parameters (ModelBasis coordinates), sum_i grad r_i grad r_i^T /
// (r_b S_i r_b^T), whose inverse is the first-order covariance, for the
// noise `information_noise` of the points (per point; empty: `s`).
bool NormFitBias(const std::vector<Eigen::Vector3d>& on_surface,
                 const std::vector<Eigen::Vector3d>& s, const std::vector<double>& c,
                 const Calibration& calibration, Gauge gauge, FitModel model,
                 Eigen::Matrix<double, 9, 1>* bias, Eigen::MatrixXd* information = nullptr,
                 const std::vector<Eigen::Vector3d>& information_noise = {});

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_NORM_FIT_BIAS_H_
