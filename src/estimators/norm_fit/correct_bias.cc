// The bias step of the norm fit: the bias ratio and the design's factor,
// the choice among the corrections (analytic, bootstrap, or a warning), and
// what the two corrections share: the parameter vector, the bootstrap
// world's points and noise, and the record of a correction
// (estimators/norm_fit/parts.h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "estimators/common/gauge_free.h"
#include "estimators/norm_fit/design.h"
#include "estimators/norm_fit/cost.h"
#include "estimators/norm_fit/model.h"
#include "estimators/norm_fit/parts.h"
#include "magcal/fit.h"

namespace magcal::internal {

Eigen::Matrix<double, kParameters, 1> ParametersOf(const Calibration& c, Gauge gauge) {
  Eigen::Matrix<double, kParameters, 1> theta;
  internal::GaugedParameters(ToGauge(c.matrix, gauge), theta.data());
  theta.tail<3>() = c.offset;
  return theta;
}

std::vector<Eigen::Vector3d> OnSurface(const std::vector<Eigen::Vector3d>& points,
                                       const Calibration& c, double field) {
  const Eigen::Matrix3d w = c.matrix.inverse();
  std::vector<Eigen::Vector3d> on_surface(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d y = c.Apply(points[i]);
    const double norm = y.norm();
    on_surface[i] = norm > 0.0 ? Eigen::Vector3d(w * (y * (field / norm)) + c.offset)
                               : points[i];
  }
  return on_surface;
}

Eigen::Vector3d BootstrapNoise(const std::vector<Eigen::Vector3d>& points,
                               const std::vector<Eigen::Vector3d>& sigma,
                               const Calibration& c, double field, FitModel model) {
  if (sigma.empty()) {
    return NoiseFromResiduals(points, c, field, internal::ModelParameters(model));
  }
  Eigen::Vector3d level = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& s : sigma) level += s.cwiseAbs2();
  return (level / static_cast<double>(sigma.size())).cwiseSqrt();
}

void ApplyBiasCorrection(const Calibration& corrected, FitResult* r) {
  const GaugeFreeParameters before = r->gauge_free;
  r->calibration = corrected;
  r->gauge_free = GaugeFree(corrected);
  r->bias.estimated.offset = before.offset - r->gauge_free.offset;
  r->bias.estimated.sensitivity =
      before.sensitivity - r->gauge_free.sensitivity;
  r->bias.estimated.nonorthogonality_rad =
      before.nonorthogonality_rad - r->gauge_free.nonorthogonality_rad;
}

double DesignFactor(const FitResult& r) {
  return std::isfinite(r.summary.design_std_ratio)
             ? std::max(1.0, r.summary.design_std_ratio)
             : 1.0;
}

double PredictedOffsetBias(const FitResult& r) {
  return r.bias.ratio * DesignFactor(r);
}

void CorrectBias(const std::vector<Eigen::Vector3d>& points,
                 const std::vector<Eigen::Vector3d>& sigma, const FitOptions& options,
                 const Refit& refit, FitResult* r) {
  r->bias.ratio = r->points.residual_rms *
                  std::sqrt(static_cast<double>(points.size())) /
                  r->field_magnitude;
  // One-sided coverage makes the offset's bias larger in its standard
  // errors than the scale's (magcal/fit.h): the ratio grows by the
  // offset's standard-error inflation.
  r->summary.design_std_ratio =
      internal::AssessNormDesign(
          points, r->points.weighted ? sigma : std::vector<Eigen::Vector3d>(),
          r->calibration, r->field_magnitude, r->model)
          .std_ratio;
  const double predicted = PredictedOffsetBias(*r);
  const bool significant = predicted > options.bias_ratio_threshold;
  const bool bootstrap = options.bias_correction == BiasCorrection::kBootstrap;
  const bool analytic = options.bias_correction == BiasCorrection::kAnalytic ||
                        (options.bias_correction == BiasCorrection::kAuto && significant);
  if (analytic) {
    if (AnalyticBiasCorrection(points, sigma, options, r)) {
      NormResiduals(points, r->calibration, r->field_magnitude,
                    &r->points.residual_rms, &r->points.residual_max);
    }
  } else if (bootstrap) {
    if (BootstrapBiasCorrection(points, sigma, options, refit, r)) {
      MarkHeld(r->model, &r->bias.bootstrap_std.sensitivity,
               &r->bias.bootstrap_std.nonorthogonality_rad);
      NormResiduals(points, r->calibration, r->field_magnitude,
                    &r->points.residual_rms, &r->points.residual_max);
    }
  } else if (significant) {
    char buf[400];
    std::snprintf(buf, sizeof buf,
                  "the noise is high enough for the fit's second-order bias to "
                  "matter (bias ratio sigma_r sqrt(n) / F = %.2f, times the "
                  "design_std_ratio %.2f, > %.2f): about "
                  "2 sigma_r^2 / F^2 = %.0f ppm of scale; use the bias "
                  "correction (analytic, or auto)",
                  r->bias.ratio, DesignFactor(*r), options.bias_ratio_threshold,
                  2e6 * r->points.residual_rms * r->points.residual_rms /
                      (r->field_magnitude * r->field_magnitude));
    r->summary.warnings.push_back({WarningCode::kNoiseBias, buf});
  }
}

}  // namespace magcal::internal
