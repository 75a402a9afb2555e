// The known-angle turntable fit (magcal/turntable_fit.h), model (1): the
// entry point FitTurntable (the sweeps, the fit, the estimates and the
// named outcome), the status strings, the options' check and the summary.
#include "magcal/turntable_fit.h"

#include <Eigen/LU>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "estimators/common/option_checks.h"
#include "estimators/common/reading_scale.h"
#include "estimators/common/solver_text.h"
#include "estimators/common/step_weights.h"
#include "estimators/turntable/parts.h"
#include "internal/enum_table.h"
#include "internal/text_format.h"
#include "magcal/units.h"

namespace magcal {
using internal::TurntableFitOnce;
using internal::TurntableSweep;

namespace {

// The known-angle result on readings divided by s, as one on the readings:
// W, the offsets and everything in raw units scale by s.
void UnscaleTurntableFitResult(double s, TurntableFitResult* r) {
  r->calibration = internal::UnscaleCalibration(r->calibration, s);
  r->sensor_matrix *= s;
  r->offset *= s;
  r->upper_triangular *= s;
  r->gauge_free = internal::UnscaleGaugeFree(r->gauge_free, s);
  r->drift_per_turn *= s;
  r->points.residual_rms *= s;
  r->points.step_noise *= s;
  for (std::vector<Eigen::Vector3d>& sweep : r->points.step_residuals) {
    for (Eigen::Vector3d& e : sweep) e *= s;
  }
  r->uncertainty.offset_std *= s;
  r->uncertainty.sensitivity_std *= s;
  r->uncertainty.sensor_matrix_std *= s;
  r->start.w *= s;
  r->start.offset *= s;
}

// The standard errors of sweep k's steps (in Dataset::StepsOf order) out of
// those of all steps; empty without a within-step noise.
std::vector<Eigen::Vector3d> SigmasOf(const Dataset& data, const StepSigmas& all,
                                      Sweep k) {
  std::vector<Eigen::Vector3d> sigma;
  if (!all.available) return sigma;
  for (std::size_t i = 0; i < data.steps.size(); ++i) {
    if (data.steps[i].sweep == k) sigma.push_back(all.sigma[i]);
  }
  return sigma;
}

// The data's sweeps as the fit sees them, each with its steps' standard
// errors out of `weights`. False, with the status in *sum, when a sweep has
// fewer than 3 steps or fewer than two sweeps are present.
bool CollectSweeps(const Dataset& data, const TurntableFitOptions& options,
                   const StepSigmas& weights, std::vector<TurntableSweep>* sweeps,
                   TurntableFitSummary* sum) {
  for (Sweep k : data.SweepsPresent()) {
    std::vector<Step> steps = data.StepsOf(k);
    if (steps.size() < 3) {
      sum->status = TurntableFitStatus::kTooFewSweeps;
      sum->message = std::string("sweep ") + ToString(k) + " has " +
                     std::to_string(steps.size()) +
                     " steps; at least 3 are needed";
      return false;
    }
    sweeps->push_back(internal::MakeSweep(
        k, internal::Directed(std::move(steps), options.reverse_angles)));
    sweeps->back().sigma = SigmasOf(data, weights, k);
  }
  if (sweeps->size() < 2) {
    sum->status = TurntableFitStatus::kTooFewSweeps;
    sum->message =
        "the known-angle fit needs sweeps about two or three distinct axes";
    return false;
  }
  return true;
}

// Ceres's counts and costs, and the reduced chi-square.
void SummarizeSolve(const TurntableFitOnce& f, TurntableFitSummary* sum) {
  sum->ceres_report = internal::ScrubSolverText(f.ceres.BriefReport());
  sum->iterations = static_cast<int>(f.ceres.iterations.size()) - 1;
  sum->initial_cost = f.ceres.initial_cost;
  sum->final_cost = f.ceres.final_cost;
  sum->residual_count = f.residual_count;
  sum->parameter_count = f.parameter_count;
  const int dof = f.residual_count - f.parameter_count;
  sum->reduced_chi_square = dof > 0 ? 2.0 * f.cost / dof : std::nan("");
}

// The estimates: W, o, M = W^-1, the gauge-free parameters, e, the zeros
// and drifts, the residuals and, for det W > 0, the misalignment.
void FillEstimates(const TurntableFitOnce& f, const std::vector<TurntableSweep>& sweeps,
                   TurntableFitResult* r) {
  const internal::TurntableParameters& p = f.p;
  r->sensor_matrix = p.W();
  r->offset = Eigen::Vector3d(p.o[0], p.o[1], p.o[2]);
  r->calibration.offset = r->offset;
  const double det = r->sensor_matrix.determinant();
  if (det != 0.0) r->calibration.matrix = r->sensor_matrix.inverse();
  r->gauge_free = GaugeFreeFromSensor(r->sensor_matrix, r->offset);
  r->field_elevation_deg = p.elevation * kRadToDeg;
  for (const TurntableSweep& d : sweeps) {
    const int k = SweepIndex(d.sweep);
    r->angle_zero_deg(k) = p.zero[k] * kRadToDeg;
    r->drift_per_turn.col(k) =
        Eigen::Vector3d(p.drift[k][0], p.drift[k][1], p.drift[k][2]);
  }
  r->points.residual_rms = f.residual_rms;
  r->points.step_noise = f.step_noise;
  r->points.residual_ratio = f.ratio;
  r->points.step_residuals = f.step_residuals;
  r->points.loss_scale = f.loss_scale;
  r->points.discounted = f.discounted;
  if (det > 0.0) {
    r->misalignment_rotation =
        MisalignmentRotation(r->calibration.matrix, &r->upper_triangular);
    r->misalignment_deg = RotationVectorDeg(r->misalignment_rotation);
  } else {
    r->misalignment_deg.setConstant(std::nan(""));
    r->summary.warnings.push_back(
        {WarningCode::kLeftHanded,
         "det W <= 0: the fitted sensor axes are left-handed (a channel's "
         "sign reversed; with only two sweeps, reversed angles look the "
         "same); no misalignment rotation"});
  }
}


constexpr internal::EnumName<TurntableFitStatus> kStatusNames[] = {
    {TurntableFitStatus::kNotRun, "not_run"},
    {TurntableFitStatus::kSuccess, "success"},
    {TurntableFitStatus::kNoConvergence, "no_convergence"},
    {TurntableFitStatus::kTooFewSweeps, "too_few_sweeps"},
    {TurntableFitStatus::kStartFailed, "start_failed"},
    {TurntableFitStatus::kLargeResiduals, "large_residuals"},
    {TurntableFitStatus::kAnglesReversed, "angles_reversed"},
    {TurntableFitStatus::kUnobservable, "unobservable"},
    {TurntableFitStatus::kWeak, "weak"},
};

}  // namespace

const char* ToString(TurntableFitStatus status) {
  return internal::NameOf(status, kStatusNames);
}

bool TurntableFitStatusFromString(const std::string& text, TurntableFitStatus* status) {
  return internal::ValueOf(text, kStatusNames, status);
}

bool TurntableFitOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!std::isfinite(field_magnitude)) return fail("field_magnitude is not finite");
  if (!(max_residual_ratio > 0.0)) return fail("max_residual_ratio must be positive");
  if (!(reversed_cost_fraction > 0.0 && reversed_cost_fraction <= 1.0)) {
    return fail("reversed_cost_fraction must be in (0, 1]");
  }
  if (!(loss_scale >= 0.0) || !std::isfinite(loss_scale)) {
    return fail("loss_scale must be zero (default) or positive");
  }
  return internal::PartIsValid(solver, "solver", error) &&
         internal::PartIsValid(determinacy, "determinacy", error);
}

std::string TurntableFitSummary::BriefReport() const {
  std::string s = std::string("Known-angle turntable fit: ") + ToString(status);
  if (status == TurntableFitStatus::kNotRun) return s + ". " + message;
  s += ", " + std::to_string(iterations) + " iterations";
  s += internal::Format(", cost %.6g", initial_cost) +
       internal::Format(" -> %.6g", final_cost);
  s += internal::Format(", reduced chi-square %.4g", reduced_chi_square);
  if (status != TurntableFitStatus::kSuccess) s += ". " + message;
  return s;
}

TurntableFitResult FitTurntable(const Dataset& data,
                                const TurntableFitOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) {
    throw std::invalid_argument("FitTurntable: " + why);
  }
  if (data.kind != DataKind::kTurntable) {
    throw std::invalid_argument(
        "FitTurntable: needs turntable data (sweep and angle columns)");
  }
  // The readings are fitted divided by a power of two that brings them near
  // 1 (estimators/common/reading_scale.h); scaled data need none, so this recurses
  // once.
  if (const double s = internal::ReadingScale(data); s != 1.0) {
    TurntableFitResult scaled =
        FitTurntable(internal::ScaleReadings(data, s), options);
    UnscaleTurntableFitResult(s, &scaled);
    return scaled;
  }
  TurntableFitResult r;
  TurntableFitSummary& sum = r.summary;
  const double magnitude =
      options.field_magnitude > 0.0 ? options.field_magnitude : 1.0;
  r.field_magnitude = magnitude;
  r.angles_reversed = options.reverse_angles;
  const StepSigmas weights = EstimateStepSigmas(data, options.step_weighting);
  r.points.step_weighting =
      internal::DescribeStepWeights(weights, "residual_rms");
  r.points.loss = options.loss;
  std::vector<TurntableSweep> sweeps;
  if (!CollectSweeps(data, options, weights, &sweeps, &sum)) return r;

  const TurntableFitOnce f =
      internal::Fit(sweeps, magnitude, options, options.determinacy.compute_covariance);
  r.start = f.start;
  if (!f.start.IsSolutionUsable()) {
    sum.status = TurntableFitStatus::kStartFailed;
    sum.message = "closed-form start failed: " + f.start.message;
    return r;
  }
  SummarizeSolve(f, &sum);
  FillEstimates(f, sweeps, &r);
  const bool unobservable = internal::IsUnobservable(f, options);
  internal::FillStandardErrors(f, options, unobservable, &r);
  internal::NameOutcome(sweeps, f, magnitude, options, unobservable, &r);
  internal::TestDesign(sweeps, magnitude, options, &r);
  if (sum.status == TurntableFitStatus::kLargeResiduals &&
      options.check_reversed && sweeps.size() >= 3) {
    internal::CheckReversedAngles(sweeps, f, magnitude, options, &sum);
  }
  return r;
}

}  // namespace magcal
