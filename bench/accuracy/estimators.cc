// The estimators of the accuracy study (estimators.h), through the public API.
#include "accuracy/estimators.h"

#include <Eigen/Core>
#include <cmath>
#include <cstddef>

#include "magcal/closed_form.h"
#include "magcal/ellipsoid_fit.h"
#include "magcal/fit.h"
#include "magcal/turntable_fit.h"

namespace magcal::accuracy {
namespace {

bool TurntableOnly(DataKind kind) { return kind == DataKind::kTurntable; }
bool AnyData(DataKind) { return true; }
bool FreeOnly(DataKind kind) { return kind == DataKind::kFreeRotation; }

// Scales M so that the calibrated field has the known magnitude F on
// average, with the noise's share taken out: E|M (b_i - o)|^2 = F^2 +
// sum_j (M^T M)_jj se_ij^2, se_i the step's standard error
// (Step::StandardError(); zero for samples). Without the correction the
// scale would carry a bias of 3 sigma^2 / (2 F^2) (5700 ppm at 3 uT) that
// belongs to the rescaling, not to the estimator.
void RescaleToField(const Dataset& data, double field, Calibration* c) {
  const Eigen::Vector3d mtm = (c->matrix.transpose() * c->matrix).diagonal();
  double sum = 0.0, noise = 0.0;
  std::size_t n = 0;
  for (const Step& s : data.steps) {
    sum += c->Apply(s.mean).squaredNorm();
    noise += mtm.dot(s.StandardError().cwiseAbs2());
    ++n;
  }
  for (const Sample& s : data.samples) {
    if (!data.steps.empty()) break;
    sum += c->Apply(s.b).squaredNorm();
    ++n;
  }
  c->matrix *= field / std::sqrt((sum - noise) / static_cast<double>(n));
}

EstimatorOutput ClosedForm(const Dataset& data, ClosedFormMethod method,
                           const StudyContext& context) {
  const ClosedFormResult r = ComputeClosedForm(data, method);
  EstimatorOutput out;
  out.ok = r.IsSolutionUsable();
  out.status = ToString(r.status);
  if (!out.ok) return out;
  out.calibration = r.calibration;
  RescaleToField(data, context.field_magnitude, &out.calibration);
  return out;
}

EstimatorOutput Literal(const Dataset& data, const StudyContext& context) {
  return ClosedForm(data, ClosedFormMethod::kLiteral, context);
}
EstimatorOutput SineFit(const Dataset& data, const StudyContext& context) {
  return ClosedForm(data, ClosedFormMethod::kSineFit, context);
}

// The estimators of magcal/ellipsoid_fit.h, fit.h and turntable_fit.h, all
// with F = context.field_magnitude given and, unless
// context.standard_errors, no covariance (the study wants the estimate; the
// covariance would add one factorization to the time).
EstimatorOutput Ellipsoid(const Dataset& data, const StudyContext& context) {
  EllipsoidFitOptions options;
  options.field_magnitude = context.field_magnitude;
  options.gauge = Gauge::kUpperTriangular;
  const EllipsoidFitResult r = FitEllipsoid(data, options);
  EstimatorOutput out;
  out.ok = r.IsSolutionUsable();
  out.calibration = r.calibration;
  out.status = ToString(r.status);
  return out;
}
// The output of a fit that reports standard errors when covariance_ok.
EstimatorOutput WithStandardErrors(bool ok, const Calibration& calibration,
                                   const char* status, bool covariance_ok,
                                   const Eigen::Vector3d& offset_std,
                                   const Eigen::Vector3d& sensitivity_std) {
  EstimatorOutput out;
  out.ok = ok;
  out.calibration = calibration;
  out.status = status;
  out.has_stddev = covariance_ok;
  out.offset_std = offset_std;
  out.sensitivity_std = sensitivity_std;
  return out;
}
// The fits on free-rotation data: every sample (binning off, whatever the
// number of samples), or fit_binned's direction cells (binning on).
EstimatorOutput FitInGauge(const Dataset& data, const StudyContext& context,
                           Gauge gauge,
                           BiasCorrection correction = BiasCorrection::kNone,
                           Binning binning = Binning::kOff) {
  FitOptions options;
  options.binning = binning;
  options.bin_options.cell_fraction = context.cell_fraction;
  options.gauge = gauge;
  options.bias_correction = correction;
  options.field_magnitude = context.field_magnitude;
  options.determinacy.compute_covariance = context.standard_errors;
  options.step_weighting = context.weighting;
  const FitResult r = FitCalibration(data, options);
  return WithStandardErrors(
      r.IsSolutionUsable(), r.calibration, ToString(r.summary.status),
      r.uncertainty.covariance_ok, r.uncertainty.offset_std,
      r.uncertainty.sensitivity_std);
}
EstimatorOutput FitTriangular(const Dataset& data,
                              const StudyContext& context) {
  return FitInGauge(data, context, Gauge::kUpperTriangular);
}
EstimatorOutput FitSymmetric(const Dataset& data, const StudyContext& context) {
  return FitInGauge(data, context, Gauge::kSymmetric);
}
// The triangular fit with the bootstrap bias correction (32 replicates).
EstimatorOutput FitBootstrap(const Dataset& data, const StudyContext& context) {
  return FitInGauge(data, context, Gauge::kUpperTriangular,
                    BiasCorrection::kBootstrap);
}
// The triangular fit with the analytic second-order bias correction.
EstimatorOutput FitAnalytic(const Dataset& data, const StudyContext& context) {
  return FitInGauge(data, context, Gauge::kUpperTriangular,
                    BiasCorrection::kAnalytic);
}
// The triangular fit with the bias correction left to the library
// (BiasCorrection::kAuto: what `magcal calibrate` runs by default).
EstimatorOutput FitAuto(const Dataset& data, const StudyContext& context) {
  return FitInGauge(data, context, Gauge::kUpperTriangular,
                    BiasCorrection::kAuto);
}
// The triangular fit of direction cells (FitOptions::binning = kOn).
EstimatorOutput FitBinned(const Dataset& data, const StudyContext& context) {
  return FitInGauge(data, context, Gauge::kUpperTriangular, BiasCorrection::kNone,
                    Binning::kOn);
}
EstimatorOutput Turntable(const Dataset& data, const StudyContext& context) {
  TurntableFitOptions options;
  options.field_magnitude = context.field_magnitude;
  options.determinacy.compute_covariance = context.standard_errors;
  options.check_reversed = false;  // the simulated angles are never reversed
  options.step_weighting = context.weighting;
  const TurntableFitResult r = FitTurntable(data, options);
  return WithStandardErrors(
      r.summary.IsSolutionUsable(), r.calibration, ToString(r.summary.status),
      r.uncertainty.covariance_ok, r.uncertainty.offset_std,
      r.uncertainty.sensitivity_std);
}

}  // namespace

const char* ToString(BoundKind b) {
  return b == BoundKind::kNormOnly ? "norm_only" : "known_angle";
}

const std::vector<Estimator>& AllEstimators() {
  static const std::vector<Estimator> estimators = {
      {"literal", TurntableOnly, BoundKind::kKnownAngle, false,
       HeadingGauge::kNone, Literal},
      {"sine_fit", TurntableOnly, BoundKind::kKnownAngle, false,
       HeadingGauge::kNone, SineFit},
      {"ellipsoid", AnyData, BoundKind::kNormOnly, true,
       HeadingGauge::kUpperTriangular, Ellipsoid},
      {"fit_triangular", AnyData, BoundKind::kNormOnly, true,
       HeadingGauge::kUpperTriangular, FitTriangular},
      {"fit_symmetric", AnyData, BoundKind::kNormOnly, true,
       HeadingGauge::kSymmetric, FitSymmetric},
      {"fit_bootstrap", AnyData, BoundKind::kNormOnly, true,
       HeadingGauge::kUpperTriangular, FitBootstrap},
      {"fit_analytic", AnyData, BoundKind::kNormOnly, true,
       HeadingGauge::kUpperTriangular, FitAnalytic},
      {"fit_auto", AnyData, BoundKind::kNormOnly, true,
       HeadingGauge::kUpperTriangular, FitAuto},
      {"fit_binned", FreeOnly, BoundKind::kNormOnly, true,
       HeadingGauge::kUpperTriangular, FitBinned},
      {"turntable", TurntableOnly, BoundKind::kKnownAngle, true,
       HeadingGauge::kNone, Turntable},
  };
  return estimators;
}

const Estimator* FindEstimator(const std::string& name) {
  for (const Estimator& e : AllEstimators()) {
    if (name == e.name) return &e;
  }
  return nullptr;
}

}  // namespace magcal::accuracy
