// The norm fit's entry points (magcal/fit.h): FitCalibration, which chooses
// the points of a dataset (step means, raw samples or direction cells),
// scales the readings and chooses the start; FitCalibrationToPoints, the fit
// of given points with the model fallback and the design verdict; and
// FitOptions::IsValid. The parts are in this folder (parts.h).
#include "magcal/fit.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "diagnostics/coverage.h"
#include "estimators/common/option_checks.h"
#include "estimators/common/reading_scale.h"
#include "estimators/common/step_weights.h"
#include "estimators/norm_fit/parts.h"

namespace magcal {
namespace internal {

StepOutcome CheckDataSize(const Dataset& data, const FitOptions& options,
                          const FitResult& r) {
  if (data.kind == DataKind::kTurntable) {
    // A sweep turns through at least 3 distinct angles; one at fewer adds
    // points, not an ellipse.
    int turning = 0;
    std::string short_sweeps;
    for (Sweep k : data.SweepsPresent()) {
      std::vector<double> angles;
      for (const Step& s : data.StepsOf(k)) angles.push_back(s.angle_deg);
      std::sort(angles.begin(), angles.end());
      const auto distinct = std::unique(angles.begin(), angles.end()) - angles.begin();
      if (distinct >= 3) {
        ++turning;
      } else {
        short_sweeps += std::string(short_sweeps.empty() ? "" : ", ") + "sweep " +
                        ToString(k) + " has " + std::to_string(distinct) +
                        " distinct angle" + (distinct == 1 ? "" : "s");
      }
    }
    if (turning < 2) {
      return Refuse(r, FitStatus::kSingleSweep,
                    "the data hold " + std::to_string(turning) +
                        " sweep(s) through at least 3 distinct angles" +
                        (short_sweeps.empty() ? std::string() : " (" + short_sweeps + ")") +
                        ": one sweep traces one ellipse in a plane, and the calibration "
                        "needs sweeps about at least two axes (three for a well-determined "
                        "fit)");
    }
  }
  const int min_points = std::max(options.min_points, 10);
  if (r.points.count < min_points) {
    return Refuse(r, FitStatus::kTooFewPoints,
                  internal::TooFewPointsMessage(r.points.count, min_points));
  }
  return Proceed();
}

namespace {

// Field and raw units both scaled by s: M and the sensitivities (W = M^-1)
// are unchanged, offsets and field-unit quantities scale by s.
void UnscaleWithTheField(double s, FitResult* r) {
  r->calibration.offset *= s;
  r->start.offset *= s;
  r->gauge_free.offset *= s;
  r->uncertainty.offset_std *= s;
  r->design.held_offset_shift *= s;
  r->bias.estimated.offset *= s;
  r->bias.bootstrap_std.offset *= s;
  r->bias.noise *= s;
  r->field_magnitude *= s;
  r->points.residual_rms_start *= s;
  r->points.residual_max_start *= s;
  r->points.residual_rms *= s;
  r->points.residual_max *= s;
  if (!r->points.weighted)
    r->points.loss_scale *= s;  // in units of the residuals
}

}  // namespace

// The norm fit's result on readings divided by s, as one on the readings.
// With a given field F it fitted b / s with the field F / s: M is the same,
// the offsets and everything in field units (F, the norm residuals) scale
// by s (`field_scaled`); without one, F = 1 in both and M = M~ / s.
void UnscaleFitResult(double s, bool field_scaled, FitResult* r) {
  r->points.cell_size *= s;  // raw units
  if (field_scaled) {
    UnscaleWithTheField(s, r);
    return;
  }
  r->calibration = UnscaleCalibration(r->calibration, s);
  r->start = UnscaleCalibration(r->start, s);
  r->gauge_free = UnscaleGaugeFree(r->gauge_free, s);
  r->uncertainty.offset_std *= s;
  r->design.held_offset_shift *= s;
  r->uncertainty.sensitivity_std *= s;
  r->uncertainty.matrix_std /= s;
  r->bias.estimated = UnscaleGaugeFree(r->bias.estimated, s);
  r->bias.bootstrap_std = UnscaleGaugeFree(r->bias.bootstrap_std, s);
  r->bias.noise *= s;
  // F = 1 in both: residuals, the loss scale, chi-square and the
  // information ratio are in field units or unit-free.
}

}  // namespace internal

namespace {

// Throws std::invalid_argument for what FitCalibrationToPoints cannot take.
void CheckPointArguments(const std::vector<Eigen::Vector3d>& points,
                         const std::vector<Eigen::Vector3d>& sigma,
                         const FitOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("FitOptions: " + why);
  if (!sigma.empty() && sigma.size() != points.size()) {
    throw std::invalid_argument(
        "FitCalibrationToPoints: sigma must be empty or one per point");
  }
  for (const Eigen::Vector3d& b : points) {
    if (!b.allFinite()) throw std::invalid_argument("FitCalibrationToPoints: non-finite point");
  }
}

// Whether the fit of `data` is to step means (else to raw samples); throws
// std::invalid_argument for options that the data cannot serve. Free
// rotation with steps is a hand-held static test (magcal/static_detect.h:
// StaticDataset): its steps (sweep kNone, no angle) are the held positions,
// fitted as turntable step means are, with their standard errors.
bool UsesSteps(const Dataset& data, const FitOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("FitOptions: " + why);
  const bool turntable = data.kind == DataKind::kTurntable;
  const bool has_steps = turntable || !data.steps.empty();
  const bool use_steps =
      has_steps && (options.points == FitPoints::kAuto ||
                    options.points == FitPoints::kSteps);
  if (!has_steps && options.points == FitPoints::kSteps) {
    throw std::invalid_argument("FitCalibration: free-rotation data have no steps");
  }
  if (turntable && !use_steps && data.samples.empty()) {
    throw std::invalid_argument(
        "FitCalibration: raw samples asked for but the dataset keeps none "
        "(ReadOptions::keep_samples)");
  }
  if (!turntable && options.start == FitStart::kClosedForm) {
    throw std::invalid_argument(
        "FitCalibration: the closed-form start needs turntable data");
  }
  return use_steps;
}

// The points to fit: the step means with the standard errors of
// EstimateStepSigmas under `weighting` (docs/MATH.md section 2.5; no sigmas,
// so unit weights, without a within-step noise), or the raw samples with
// unit weights. Returns the weighting used (FitResult::points.step_weighting).
std::string PointsOf(const Dataset& data, bool use_steps, StepWeighting weighting,
                     std::vector<Eigen::Vector3d>* points,
                     std::vector<Eigen::Vector3d>* sigma) {
  if (!use_steps) {
    points->reserve(data.samples.size());
    for (const Sample& s : data.samples) points->push_back(s.b);
    return "none";
  }
  StepSigmas weights = EstimateStepSigmas(data, weighting);
  for (const Step& s : data.steps) points->push_back(s.mean);
  if (weights.available) *sigma = std::move(weights.sigma);
  return internal::DescribeStepWeights(weights, "none");
}

// The fit of the readings divided by s (estimators/common/reading_scale.h),
// its result back in the readings' units. A given field is scaled with them
// (M unchanged, so that the offset-only model's M = I still means readings in
// the field's units).
FitResult FitScaled(const Dataset& data, const FitOptions& options, double s) {
  const bool field_given = options.field_magnitude > 0.0;
  FitOptions scaled = options;
  if (field_given) {
    scaled.field_magnitude = options.field_magnitude / s;
    scaled.initial.offset = options.initial.offset / s;
  } else {
    // The given start as one of the readings divided by s.
    scaled.initial.matrix = options.initial.matrix * s;
    scaled.initial.offset = options.initial.offset / s;
  }
  FitResult r = FitCalibration(internal::ScaleReadings(data, s), scaled);
  internal::UnscaleFitResult(s, field_given, &r);
  return r;
}

}  // namespace

bool FitOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!std::isfinite(field_magnitude)) return fail("field_magnitude is not finite");
  if (std::string why; !bin_options.IsValid(&why)) {
    if (error != nullptr) *error = "bin_options: " + why;
    return false;
  }
  if (!(loss_scale >= 0.0) || !std::isfinite(loss_scale)) {
    return fail("loss_scale must be zero (default) or positive");
  }
  if (!internal::PartIsValid(solver, "solver", error) ||
      !internal::PartIsValid(determinacy, "determinacy", error)) {
    return false;
  }
  if (iteration_budget < 1) return fail("iteration_budget must be at least 1");
  if (bootstrap_max_iterations < 1) {
    return fail("bootstrap_max_iterations must be at least 1");
  }
  if (!(max_start_residual > 0.0)) return fail("max_start_residual must be positive");
  if (model == FitModel::kOffsetOnly && !(field_magnitude > 0.0)) {
    return fail("model offset_only needs field_magnitude (M = I: the readings in field units)");
  }
  if (num_threads < 1) return fail("num_threads must be at least 1");
  if (points_per_block < 1) return fail("points_per_block must be at least 1");
  if (!(min_coverage_ratio >= 0.0)) return fail("min_coverage_ratio must not be negative");
  if (bias_replicates < 2) return fail("bias_replicates must be at least 2");
  if (!(bias_ratio_threshold >= 0.0) || !std::isfinite(bias_ratio_threshold)) {
    return fail("bias_ratio_threshold must be finite and not negative");
  }
  return true;
}

FitResult FitCalibrationToPoints(const std::vector<Eigen::Vector3d>& points,
                                 const std::vector<Eigen::Vector3d>& sigma,
                                 const Calibration& start,
                                 const FitOptions& options) {
  CheckPointArguments(points, sigma, options);
  FitResult r = internal::FitWithFallback(points, sigma, start, options);
  internal::JudgeDesign(points, sigma, options, &r);
  return r;
}

FitResult FitCalibration(const Dataset& data, const FitOptions& options) {
  // The readings are fitted divided by a power of two that brings them near
  // 1 (estimators/common/reading_scale.h; FitScaled); scaled data need none,
  // so this recurses once. A given loss scale is in the residuals' units, so
  // those fits run unscaled.
  const bool field_given = options.field_magnitude > 0.0;
  if (const double s = internal::ReadingScale(data);
      s != 1.0 && !(field_given && options.loss_scale > 0.0)) {
    return FitScaled(data, options, s);
  }
  const bool use_steps = UsesSteps(data, options);
  // Free rotation with steps (static positions) fits the steps, never cells.
  if (!use_steps && internal::UsesCells(data, options)) {
    return internal::FitCells(data, options);
  }
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> sigma;
  const std::string weighting =
      PointsOf(data, use_steps, options.step_weighting, &points, &sigma);
  FitResult r = internal::NewResult(options, points.size());
  r.points.step_weighting = weighting;
  if (internal::StepOutcome o = internal::CheckDataSize(data, options, r); o.refused) {
    return o.failure;
  }

  Calibration start;
  FitStart used = options.start;
  std::vector<Warning> warnings;
  if (internal::StepOutcome o =
          internal::ChooseStart(data, points, options, r, &start, &used, &warnings);
      o.refused) {
    return o.failure;
  }
  FitOptions o = options;
  o.start = used;
  FitResult out = FitCalibrationToPoints(points, sigma, start, o);
  // A closed-form start that does not describe the data (partial sweeps,
  // outliers) is replaced by the ellipsoid start rather than followed.
  if (out.summary.status == FitStatus::kStartFailed && used == FitStart::kClosedForm &&
      options.start == FitStart::kAuto) {
    warnings.push_back({WarningCode::kStartRejected,
                        "sine-fit start rejected (" + out.summary.message +
                            "); starting from the ellipsoid fit"});
    if (internal::StepOutcome o = internal::EllipsoidStart(points, options, r, &start);
        o.refused) {
      o.failure.summary.warnings = warnings;
      return o.failure;
    }
    o.start = FitStart::kEllipsoid;
    out = FitCalibrationToPoints(points, sigma, start, o);
  }
  out.summary.warnings.insert(out.summary.warnings.begin(), warnings.begin(),
                              warnings.end());
  out.points.step_weighting = weighting;
  return out;
}

}  // namespace magcal
