// The estimators the accuracy study compares, each run on one trial's data
// through the library's public API.
//
// Sensitivities of the closed forms: eqs 10-11 scale M so that the
// calibrated field has magnitude A_min in raw units. Their M = diag(m) is
// rescaled so that the mean of |M (b_i - o)|^2 over the data, less the
// noise's share, equals the known F^2 (the norm-only fit with F known uses
// the same information; see estimators.cc, RescaleToField), and the
// relative sensitivities, which need no scale, are reported beside.
#ifndef MAGCAL_BENCH_ACCURACY_ESTIMATORS_H_
#define MAGCAL_BENCH_ACCURACY_ESTIMATORS_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/direction_cells.h"
#include "magcal/step_noise.h"
#include "magcal/sweep_data.h"

namespace magcal::accuracy {

// The Cramer-Rao bound an estimator is measured against: known-angle for
// the estimators that use turntable data, norm-only for the others.
enum class BoundKind { kNormOnly, kKnownAngle };
const char* ToString(BoundKind b);  // "norm_only", "known_angle"

struct StudyContext {
  double field_magnitude = 48.5;  // F, known to every estimator
  // Run the fits with their standard errors and determinacy tests (the
  // library's defaults; Scenario::trust). Off, the fits skip the
  // covariance (the study times the estimate) and with it the tests that
  // give kUnobservable.
  bool standard_errors = false;
  // The fits' weights of the step means (FitOptions and
  // TurntableFitOptions::step_weighting; --weighting).
  StepWeighting weighting = StepWeighting::kAuto;
  // The direction cells' side over the data's radius for fit_binned
  // (DirectionBinOptions::cell_fraction; --cell-fraction).
  double cell_fraction = DirectionBinOptions{}.cell_fraction;
};

struct EstimatorOutput {
  bool ok = false;  // the library's IsSolutionUsable()
  Calibration calibration;
  std::string status;  // the library's status, as ToString spells it
  // The estimator's own standard errors (raw units, GaugeFreeParameters'
  // offset and sensitivity), when it reports them.
  bool has_stddev = false;
  Eigen::Vector3d offset_std = Eigen::Vector3d::Zero();
  Eigen::Vector3d sensitivity_std = Eigen::Vector3d::Zero();
};

// The rotation of M an estimator cannot see and fixes by convention
// (docs/MATH.md section 4): the norm-only estimators' gauge. kNone: the estimate
// claims the full M (the closed forms, in fixture axes; the known-angle fit).
enum class HeadingGauge { kNone, kUpperTriangular, kSymmetric };

struct Estimator {
  const char* name;
  bool (*applicable)(DataKind kind);
  BoundKind reference;              // the bound its efficiency is against
  bool estimates_nonorthogonality;  // false: assumes orthogonal axes
  HeadingGauge gauge;               // see HeadingGauge
  EstimatorOutput (*estimate)(const Dataset& data, const StudyContext& context);
};

// Every estimator, in the study's order (the order of the output rows).
const std::vector<Estimator>& AllEstimators();

// The estimator called `name`, or nullptr.
const Estimator* FindEstimator(const std::string& name);

}  // namespace magcal::accuracy

#endif  // MAGCAL_BENCH_ACCURACY_ESTIMATORS_H_
