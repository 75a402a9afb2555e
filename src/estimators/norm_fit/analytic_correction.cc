// The analytic second-order bias correction of the norm fit (magcal/fit.h,
// BiasCorrection::kAnalytic; docs/MATH.md section 8.4): the bias of
// estimators/norm_fit/bias.h subtracted, checked by its change at the
// corrected estimate, and recorded in the result.
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/QR>
#include <ceres/ceres.h>

#include "estimators/common/gauge_free.h"
#include "estimators/common/robust_loss.h"
#include "estimators/norm_fit/bias.h"
#include "estimators/norm_fit/cost.h"
#include "estimators/norm_fit/model.h"
#include "estimators/norm_fit/parts.h"
#include "internal/text_format.h"
#include "magcal/fit.h"

namespace magcal::internal {
namespace {

// Above this change of the analytic bias between the estimate and the
// corrected estimate, in standard errors (the Mahalanobis length in the
// Fisher information), the second-order expansion does not describe the
// bias: the next term is then comparable to the error the correction
// removes. Measured in the accuracy study: at 2 and 3 uT over 1,000 trials
// at most 0.10 standard errors on seed, 0.25 on axis_ns and 1.83 on
// axis_vertical70 (the field 20 deg from the table's axis, where the
// correction still brings the offset from 0.66x to 0.29x the bound at 3 uT);
// at 3 uT over 40 trials 0.24 on partial and 0.35 on partial45 (fits of
// smaller models there); 46-94 on the usable fits of axis_vertical89 (1 deg
// from the axis), whose offsets were 5 or more of their standard errors off.
// 5 lies between. (On partial at 2 uT it refuses 237 of 500 fits, where the
// bootstrap's refits fail on 266; the fits accepted by either are still 5x
// the bound there: the check catches the worst, not every one.)
constexpr double kMaxBiasChange = 5.0;

}  // namespace

std::optional<Calibration> AnalyticCorrected(const std::vector<Eigen::Vector3d>& points,
                                             const std::vector<Eigen::Vector3d>& noise,
                                             const std::vector<double>& weights,
                                             const Calibration& c, double field, Gauge gauge,
                                             FitModel model, std::string* why,
                                             const std::vector<Eigen::Vector3d>& point_noise) {
  Eigen::Matrix<double, kParameters, 1> beta, again;
  Eigen::MatrixXd information;
  if (!internal::NormFitBias(OnSurface(points, c, field), noise, weights, c, gauge, model,
                             &beta, &information, point_noise)) {
    *why = "the analytic bias could not be evaluated (a point at the offset, or singular "
           "information)";
    return std::nullopt;
  }
  const Eigen::Matrix<double, kParameters, 1> theta = ParametersOf(c, gauge) - beta;
  Calibration corrected;
  corrected.matrix = internal::GaugedMatrix(theta.data(), gauge);
  corrected.offset = theta.tail<3>();
  if (!IsUsable(corrected)) {
    *why = "the corrected matrix is singular";
    return std::nullopt;
  }
  if (!internal::NormFitBias(OnSurface(points, corrected, field), noise, weights, corrected,
                             gauge, model, &again)) {
    *why = "the analytic bias could not be evaluated at the corrected estimate";
    return std::nullopt;
  }
  // The change in the model's coordinates (ModelBasis has orthogonal
  // columns: its least squares solve is exact), in standard errors.
  const Eigen::MatrixXd basis = internal::ModelBasis(model);
  const Eigen::VectorXd change = basis.colPivHouseholderQr().solve(
      Eigen::VectorXd(again - beta));
  const double change_se = std::sqrt(std::max(0.0, change.dot(information * change)));
  if (!(change_se <= kMaxBiasChange)) {
    *why = internal::Format(
        "the noise bias is beyond second order: the analytic bias evaluated at the "
        "corrected estimate differs from that at the estimate by %.3g standard errors "
        "(above %.0f); the data determine the calibration too weakly for this noise",
        change_se, kMaxBiasChange);
    return std::nullopt;
  }
  corrected.matrix = ToGauge(corrected.matrix, gauge);
  return corrected;
}

void RecordAnalytic(const Calibration& corrected, const Eigen::Vector3d& level,
                    bool noise_estimated, FitResult* r) {
  ApplyBiasCorrection(corrected, r);
  r->bias.noise = level;
  r->bias.noise_estimated = noise_estimated;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  r->bias.bootstrap_std.offset.setConstant(nan);
  r->bias.bootstrap_std.sensitivity.setConstant(nan);
  r->bias.bootstrap_std.nonorthogonality_rad.setConstant(nan);
  r->bias.corrected = true;
  r->bias.method = BiasCorrection::kAnalytic;
  r->bias.replicates = 0;
}

bool AnalyticBiasCorrection(const std::vector<Eigen::Vector3d>& points,
                            const std::vector<Eigen::Vector3d>& sigma,
                            const FitOptions& options, FitResult* r) {
  const Calibration c = r->calibration;
  const double field = r->field_magnitude;
  const Eigen::Vector3d level = BootstrapNoise(points, sigma, c, field, r->model);
  std::vector<double> weights;
  if (r->points.weighted && !sigma.empty()) {
    weights = NormSigmas(points, sigma, c);
    for (double& w : weights) w = 1.0 / (w * w);
  }
  if (options.loss != RobustLoss::kNone && r->points.loss_scale > 0.0) {
    const std::unique_ptr<ceres::LossFunction> loss =
        MakeLoss(options.loss, r->points.loss_scale);
    if (weights.empty()) weights.assign(points.size(), 1.0);
    for (std::size_t i = 0; i < points.size(); ++i) {
      const double ri = c.Apply(points[i]).norm() - field;
      double rho[3];
      loss->Evaluate(weights[i] * ri * ri, rho);
      weights[i] *= rho[1];
    }
  }
  const std::vector<Eigen::Vector3d> noise =
      sigma.empty() ? std::vector<Eigen::Vector3d>{level} : sigma;
  std::string why;
  const std::optional<Calibration> corrected =
      AnalyticCorrected(points, noise, weights, c, field, options.gauge, r->model, &why);
  if (!corrected) {
    r->summary.warnings.push_back({WarningCode::kBiasCorrectionSkipped,
                                   "bias correction skipped: " + why});
    return false;
  }
  RecordAnalytic(*corrected, level, sigma.empty(), r);
  return true;
}

}  // namespace magcal::internal
