// The norm fit's starts: the given one, the sine-fit closed form of
// turntable data or the algebraic ellipsoid fit, put on the model, scaled to
// F and tested against the data (estimators/norm_fit/parts.h).
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "diagnostics/coverage.h"
#include "estimators/norm_fit/model.h"
#include "estimators/norm_fit/parts.h"
#include "magcal/closed_form.h"
#include "magcal/ellipsoid_fit.h"
#include "magcal/fit.h"

namespace magcal::internal {
namespace {

// The start in the gauge, scaled so that the RMS of |M (b - o)| is F
// (unless `rescale` is false: the offset-only model holds M = I).
std::optional<Calibration> ScaledStart(const std::vector<Eigen::Vector3d>& points,
                                       const Calibration& start, Gauge gauge,
                                       double field, bool rescale, std::string* why) {
  if (!IsUsable(start)) {
    *why = "the start has a singular matrix";
    return std::nullopt;
  }
  Calibration c = start;
  c.matrix = ToGauge(start.matrix, gauge);
  double sum2 = 0.0;
  for (const Eigen::Vector3d& b : points) sum2 += c.Apply(b).squaredNorm();
  const double rms = std::sqrt(sum2 / static_cast<double>(points.size()));
  if (!(rms > 0.0) || !std::isfinite(rms)) {
    *why = "the start maps every point to zero";
    return std::nullopt;
  }
  if (rescale) c.matrix *= field / rms;
  return c;
}

std::string StartResidualMessage(const FitResult& r, const FitOptions& options) {
  char buf[320];
  std::snprintf(
      buf, sizeof buf,
      "the start (%s) leaves norm residuals of %.3g %% of the field "
      "(RMS; at most %.3g %% can start the fit): the points do not lie "
      "near one ellipsoid (outliers, or a field that changed during "
      "the recording)",
      ToString(r.start_used),
      100.0 * r.points.residual_rms_start / r.field_magnitude,
      100.0 * options.max_start_residual);
  return buf;
}

}  // namespace

StepOutcome EllipsoidStart(const std::vector<Eigen::Vector3d>& points,
                           const FitOptions& options, const FitResult& r,
                           Calibration* start) {
  EllipsoidFitOptions eo;
  eo.field_magnitude = options.field_magnitude;
  eo.gauge = options.gauge;
  eo.min_points = options.min_points;
  eo.min_coverage_ratio = options.min_coverage_ratio;
  const EllipsoidFitResult e = FitEllipsoid(points, eo);
  switch (e.status) {
    case EllipsoidFitStatus::kSuccess:
      *start = e.calibration;
      return Proceed();
    case EllipsoidFitStatus::kTooFewPoints:
      return Refuse(r, FitStatus::kTooFewPoints, e.message);
    case EllipsoidFitStatus::kCoplanar: {
      StepOutcome out = Refuse(r, FitStatus::kCoplanar, e.message);
      out.failure.design.coverage_ratio = e.coverage_ratio;
      return out;
    }
    case EllipsoidFitStatus::kNotPositiveDefinite:
      return Refuse(r, FitStatus::kNotPositiveDefinite, "ellipsoid start: " + e.message);
    case EllipsoidFitStatus::kNotRun:
      break;
  }
  return Refuse(r, FitStatus::kStartFailed, e.message);
}

StepOutcome CheckCoverageAndStart(const std::vector<Eigen::Vector3d>& points,
                                  const Calibration& start,
                                  const FitOptions& options, FitResult* r) {
  std::string why;
  switch (internal::CheckCoverage(points, options.min_points,
                                  options.min_coverage_ratio,
                                  &r->design.coverage_ratio, &why)) {
    case internal::CoverageCheck::kTooFewPoints:
      return Refuse(*r, FitStatus::kTooFewPoints, why);
    case internal::CoverageCheck::kCoplanar:
      return Refuse(*r, FitStatus::kCoplanar, why);
    case internal::CoverageCheck::kOk:
      break;
  }
  std::optional<Calibration> c0 =
      ScaledStart(points, internal::ModelStart(start, r->model, points, r->field_magnitude),
                  options.gauge, r->field_magnitude, r->model != FitModel::kOffsetOnly, &why);
  if (!c0) return Refuse(*r, FitStatus::kNotPositiveDefinite, why);
  r->start = *c0;
  r->calibration = *c0;
  NormResiduals(points, *c0, r->field_magnitude, &r->points.residual_rms_start,
                &r->points.residual_max_start);
  if (!(r->points.residual_rms_start <=
        options.max_start_residual * r->field_magnitude)) {
    return Refuse(*r, FitStatus::kStartFailed, StartResidualMessage(*r, options));
  }
  return Proceed();
}

StepOutcome ChooseStart(const Dataset& data,
                        const std::vector<Eigen::Vector3d>& points,
                        const FitOptions& options, const FitResult& r,
                        Calibration* start, FitStart* used,
                        std::vector<Warning>* warnings) {
  const bool turntable = data.kind == DataKind::kTurntable;
  if (turntable && data.SweepsPresent().size() == 2) {
    warnings->push_back(
        {WarningCode::kTwoSweeps,
         "two sweeps only: two ellipses leave the ellipsoid poorly "
         "determined; record all three"});
  }
  if (*used == FitStart::kAuto) *used = turntable ? FitStart::kClosedForm : FitStart::kEllipsoid;
  if (*used == FitStart::kGiven) {
    *start = options.initial;
  } else if (*used == FitStart::kClosedForm) {
    const ClosedFormResult cf = ComputeClosedForm(data, ClosedFormMethod::kSineFit);
    // Constants whose assumptions fail are no calibration but still a start.
    if (cf.HasConstants()) {
      *start = cf.calibration;
    } else {
      warnings->push_back({WarningCode::kStartRejected,
                           "sine-fit start failed (" + cf.message +
                               "); starting from the ellipsoid fit"});
      *used = FitStart::kEllipsoid;
    }
  }
  if (*used == FitStart::kEllipsoid) return EllipsoidStart(points, options, r, start);
  return Proceed();
}

}  // namespace magcal::internal
