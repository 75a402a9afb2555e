// The design verdict on a usable norm fit (JudgeDesign; docs/MATH.md
// sections 5.6 and 5.7): the design test, the held misfit and the held
// parameters' shift, which join the offset's standard errors, and the kWeak
// verdicts where the misfit, the uncorrected bias or the design leave the
// offset weaker than its standard errors say (estimators/norm_fit/parts.h).
#include <string>
#include <utility>
#include <vector>

#include "estimators/norm_fit/design.h"
#include "estimators/norm_fit/parts.h"
#include "internal/text_format.h"
#include "magcal/fit.h"

namespace magcal::internal {
namespace {

// Above this predicted offset bias (in its standard errors) a fit that
// needed the bias correction and did not get it is weak.
constexpr double kMaxUncorrectedBias = 1.0;

// What the model holds, sized by what the points show.
struct Held {
  internal::HeldMisfit m;
  bool misfit = false;  // the points contradict the model
  double size = 1.0;    // the held sizes over the stated ones
  double shift = 0.0;   // the largest held offset shift in offset standard errors
};

// Whether the points contradict the model, first: where they do, what it
// holds is sized by what they show, the larger of the measured structure
// and the stated sizes (the shifts are linear in the sizes). Records the
// held misfit, the size factor and the held offset shift in r.
Held AssessHeld(const std::vector<Eigen::Vector3d>& points,
                const std::vector<Eigen::Vector3d>& sigma, const internal::NormDesign& d,
                FitResult* r) {
  Held h;
  if (r->model != FitModel::kFull) {
    h.m = internal::AssessHeldMisfit(
        points, r->points.weighted ? sigma : std::vector<Eigen::Vector3d>(),
        r->calibration, r->field_magnitude, r->model);
    r->design.held_misfit_chi2 = h.m.chi2;
    r->design.held_misfit_dof = h.m.dof;
    r->design.held_misfit_fraction = h.m.structure_fraction;
    r->design.held_misfit_stated_fraction = h.m.stated_fraction;
    h.misfit = h.m.evaluated && h.m.chi2 > internal::ChiSquare999(h.m.dof) &&
               h.m.structure_fraction > h.m.stated_fraction;
  }
  h.size = h.misfit ? h.m.structure_fraction / h.m.stated_fraction : 1.0;
  r->design.held_size_factor = r->model != FitModel::kFull ? h.size : 1.0;
  r->design.held_offset_shift = h.size * d.held_offset_shift;
  h.shift =
      (r->design.held_offset_shift.array() / r->uncertainty.offset_std.array())
          .maxCoeff();
  return h;
}

// The warning where what the model holds would move its offset by more
// than three of its standard errors.
void WarnHeldShift(const Held& h, FitResult* r) {
  if (r->model != FitModel::kFull && r->uncertainty.covariance_ok &&
      h.shift > 3.0) {
    r->summary.warnings.push_back(
        {WarningCode::kWeakDesign,
         internal::Format(
             "the %s model's offset rests on what it holds: %.2g deg of "
             "non-orthogonality or "
             "%.2g %% of sensitivity difference between axes (%s) would move "
             "it by "
             "up to %.0f "
             "of its standard errors (held_offset_shift). Orientations that "
             "spread the field over the whole sphere let the full model be "
             "fitted",
             ModelName(r->model).c_str(), h.size * internal::kHeldAngleDeg,
             100.0 * h.size * internal::kHeldScaleFraction,
             h.misfit
                 ? "what the held misfit shows, beyond the stated 1 deg and 1 %"
                 : "the stated sizes; the data show only part of that "
                   "(held_misfit)",
             h.shift)});
  }
}

// What the model holds is part of the offset's uncertainty: a standard
// error from the data alone would claim what only the assumption gives.
// Enlarges offset_std (and sensitivity_std where the model estimates the
// sensitivities) by the held parameters' shifts.
void AddHeldToStandardErrors(const Held& h, const internal::NormDesign& d, FitResult* r) {
  const Eigen::Vector3d sensitivity_shift = h.size * d.held_sensitivity_shift;
  if (r->model != FitModel::kFull && r->uncertainty.covariance_ok) {
    r->uncertainty.offset_std = (r->uncertainty.offset_std.cwiseAbs2() +
                                 r->design.held_offset_shift.cwiseAbs2())
                                    .cwiseSqrt();
    if (EstimatesSensitivity(r->model)) {
      r->uncertainty.sensitivity_std =
          (r->uncertainty.sensitivity_std.cwiseAbs2() +
           sensitivity_shift.cwiseAbs2())
              .cwiseSqrt();
    }
  }
}

// A misfit where what the model holds does not move the offset (coverage on
// every side): the offset stands, the matrix is not the sensor's.
void WarnHeldMisfit(const Held& h, FitResult* r) {
  r->summary.warnings.push_back(
      {WarningCode::kHeldMisfit,
       internal::Format(
           "the %s model leaves the residuals' dependence on the field's "
           "direction "
           "that "
           "unequal sensitivities or non-orthogonal axes would (held_misfit "
           "chi^2 "
           "%.0f on %d "
           "degrees of freedom, %.2f %% of the field): its matrix is not the "
           "sensor's; on "
           "these points what it holds, at the %.2g deg and %.2g %% the misfit "
           "shows, moves "
           "the offset by less than one standard error",
           ModelName(r->model).c_str(), h.m.chi2, h.m.dof,
           100.0 * h.m.structure_fraction, h.size * internal::kHeldAngleDeg,
           100.0 * h.size * internal::kHeldScaleFraction)});
}

// Sets the kWeak verdict and its message.
void MarkWeak(std::string message, FitResult* r) {
  r->summary.status = FitStatus::kWeak;
  r->summary.message = std::move(message);
}

// A misfit that moves the offset: kWeak, the offset would rest on an
// assumption the data contradict.
void MarkMisfitWeak(const Held& h, FitResult* r) {
  MarkWeak(
      internal::Format(
          "the %s model does not fit the points: its residuals follow the field's "
          "direction as unequal sensitivities or non-orthogonal axes would (held_misfit "
          "chi^2 %.0f on %d degrees of freedom, above %.1f, the 0.999 quantile; %.2f %% of "
          "the field, beyond the %.2f %% that what it holds could leave within 1 deg and "
          "1 %%). At the %.2g deg and %.2g %% that shows, what it holds moves the offset by "
          "up to %.1f of its standard errors: its offset would rest on an assumption the "
          "data contradict. Orientations that spread the field over the sphere let the "
          "full model be fitted",
          ModelName(r->model).c_str(), h.m.chi2, h.m.dof, internal::ChiSquare999(h.m.dof),
          100.0 * h.m.structure_fraction, 100.0 * h.m.stated_fraction,
          h.size * internal::kHeldAngleDeg, 100.0 * h.size * internal::kHeldScaleFraction,
          h.shift),
      r);
}

// kWeak where the predicted offset bias is above kMaxUncorrectedBias and the
// asked-for correction did not remove it; whether it did so.
bool MarkBiasWeak(const FitOptions& options, const internal::NormDesign& d, FitResult* r) {
  const double bias = PredictedOffsetBias(*r);
  if (!(options.bias_correction != BiasCorrection::kNone &&
        !r->bias.corrected && bias > kMaxUncorrectedBias)) {
    return false;
  }
  MarkWeak(
      internal::Format(
          "the fit's second-order noise bias is predicted at about %.1f of the "
          "offset's standard errors (bias_ratio %.2f times design_std_ratio "
          "%.1f) and "
          "the bias correction could not remove it (%s): the offset would be "
          "wrong by "
          "more than its standard errors say. More points, less noise per "
          "point "
          "(averaging), or orientations that spread the field over the sphere",
          bias, r->bias.ratio, d.std_ratio,
          options.bias_correction == BiasCorrection::kBootstrap
              ? "its refits did not converge"
              : "the analytic correction was refused: see the warning that "
                "says why"),
      r);
  return true;
}

// kWeak where the design determines the offset more than
// max_design_std_ratio times worse than points spread over the sphere.
void MarkDesignWeak(const FitOptions& options, const internal::NormDesign& d,
                    FitResult* r) {
  if (!(d.std_ratio > options.determinacy.max_design_std_ratio)) return;
  MarkWeak(internal::Format(
               "the points determine the offset %.0f times worse than as many spread over "
               "the sphere would (design_std_ratio, above %.0f is weak): the field's "
               "directions cover little of the sphere (on a turntable: the field lies near "
               "the table's axis). Add orientations that turn the field across the sensor's "
               "axes, or use the known-angle fit",
               d.std_ratio, options.determinacy.max_design_std_ratio),
           r);
}

}  // namespace

void JudgeDesign(const std::vector<Eigen::Vector3d>& points,
                 const std::vector<Eigen::Vector3d>& sigma, const FitOptions& options,
                 FitResult* r) {
  r->summary.max_design_std_ratio = options.determinacy.max_design_std_ratio;
  if (!r->IsSolutionUsable()) return;
  const internal::NormDesign d = internal::AssessNormDesign(
      points, r->points.weighted ? sigma : std::vector<Eigen::Vector3d>(),
      r->calibration, r->field_magnitude, r->model);
  r->summary.design_std_ratio = d.std_ratio;
  r->design.held_offset_shift = d.held_offset_shift;
  if (!d.evaluated) return;
  const Held h = AssessHeld(points, sigma, d, r);
  WarnHeldShift(h, r);
  AddHeldToStandardErrors(h, d, r);
  if (h.misfit && h.shift <= 1.0) {
    WarnHeldMisfit(h, r);
  } else if (h.misfit) {
    MarkMisfitWeak(h, r);
    return;
  }
  if (MarkBiasWeak(options, d, r)) return;
  MarkDesignWeak(options, d, r);
}

}  // namespace magcal::internal
