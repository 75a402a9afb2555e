// The whole calibration of one dataset in one call: the closed forms, the
// ellipsoid fit, the norm fit and the known-angle turntable fit as the
// options ask, the choice of the calibration, and the diagnostics computed
// with it (nonlinearity, noise, the Allan deviation of a static record).
// Calibrate returns typed results only; the `magcal` program renders them as
// JSON, text and an HTML page without computing anything more.
#ifndef MAGCAL_PIPELINE_H_
#define MAGCAL_PIPELINE_H_

#include <Eigen/Core>
#include <cstddef>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "magcal/allan.h"
#include "magcal/calibration.h"
#include "magcal/closed_form.h"
#include "magcal/ellipsoid_fit.h"
#include "magcal/fit.h"
#include "magcal/nonlinearity.h"
#include "magcal/recording.h"
#include "magcal/sphere_coverage.h"
#include "magcal/sweep_data.h"
#include "magcal/turntable_fit.h"
#include "magcal/warning.h"

namespace magcal {

// The estimator whose result becomes the calibration.
enum class CalibrationMethod {
  kFit,        // the norm fit (fit.h), default
  kSineFit,    // the closed form with sine fits (turntable data)
  kLiteral,    // the closed form of eqs 6-11 as written (turntable data)
  kEllipsoid,  // the algebraic ellipsoid fit
  kTurntable,  // the known-angle fit, with the norm fit beside it and as the
               // fallback
  kAll,        // every estimator; the known-angle fit's calibration where it
               // is usable, else the norm fit's
};
// "fit", "sine_fit", "literal", "ellipsoid", "turntable", "all".
const char* ToString(CalibrationMethod method);
// False (and *method untouched) for any other text.
bool CalibrationMethodFromString(const std::string& text,
                                 CalibrationMethod* method);

// The norm fit's options in the pipeline: FitOptions with the bias
// correction kAuto.
inline FitOptions PipelineFitOptions() {
  FitOptions o;
  o.bias_correction = BiasCorrection::kAuto;
  return o;
}

struct CalibrateOptions {
  CalibrationMethod method = CalibrationMethod::kFit;
  // What the estimators share, set by Calibrate in each one's options: the
  // gauge of M, the field magnitude (0: unknown, F = 1), the fits' robust
  // loss and the weights of the step means in both fits
  // (magcal/step_noise.h).
  Gauge gauge = Gauge::kUpperTriangular;
  double field_magnitude = 0.0;
  RobustLoss robust = RobustLoss::kNone;
  StepWeighting step_weighting = StepWeighting::kAuto;
  // The norm fit's own options (magcal/fit.h): its model and the fallback
  // to the largest smaller model the data determine (a smaller model chosen
  // puts a warning in CalibrateResults::warnings), the second-order bias
  // correction (auto here: removed where the noise makes it matter),
  // direction cells on free rotation (the CLI also reads the file with
  // ReadOptions::binning set to fit.binning), the determinacy tests and the
  // solver. Its gauge, field_magnitude, loss, step_weighting, num_threads
  // and bootstrap_progress are set from this struct's.
  FitOptions fit = PipelineFitOptions();
  // The known-angle fit's own options (magcal/turntable_fit.h): e.g.
  // reverse_angles (the table turns the other way than docs/MATH.md section
  // 2), its determinacy tests and solver. Its field_magnitude, loss and
  // step_weighting are set from this struct's.
  TurntableFitOptions turntable;
  // Threads of the norm fit (its bootstrap refits); 0: every core.
  int num_threads = 0;
  // Progress of the long parts (the bootstrap's replicates: "bootstrap",
  // done, total); empty: none. Called one at a time; it must not throw.
  std::function<void(const std::string&, int, int)> progress;
  // A static record (samples in time order) and its rate: its Allan
  // deviation is computed when it has at least 16 samples and the rate is
  // positive.
  std::vector<Eigen::Vector3d> static_record;
  double static_rate_hz = 0.0;
  // Gross outliers (docs/MATH.md section 2.9) found and left out before the
  // estimators run (turntable steps against each sweep's sinusoid,
  // free-rotation readings far outside the cloud) and after the chosen
  // calibration (free-rotation norms), each named in a warning; false keeps
  // every point.
  bool screen_outliers = true;
};

// A point left out as a gross outlier: where it is (its file line, 0 where
// none; the step's sweep and angle on turntable data), its robust score and
// why.
struct OutlierPoint {
  std::size_t line = 0;
  Sweep sweep = Sweep::kNone;
  double angle_deg = 0.0;
  double score = 0.0;
  std::string reason;
};

// The calibration Calibrate chose, by which estimator and why.
struct ChosenCalibration {
  Calibration calibration;
  // kSineFit, kLiteral, kEllipsoid, kFit or kTurntable (never kAll).
  CalibrationMethod method = CalibrationMethod::kFit;
  std::string reason;
  // The field magnitude the calibration maps onto: CalibrateOptions::
  // field_magnitude in the readings' units, or 1 (relative) where none was
  // given (field_given false).
  double field_magnitude = 1.0;
  bool field_given = false;
};

// The chosen calibration's norm |M (b - o)| - F over the points the report
// draws (the steps of turntable data, else the samples; gross outliers
// included), and what noise alone would give it.
struct NormCheck {
  double rms = 0.0;
  double max = 0.0;
  std::size_t points = 0;
  // The norm's standard deviation from noise alone: the within-step
  // scatter's (NonlinearityResult::sphere.radial_noise), else, on free
  // rotation, a static record's white noise carried through the
  // calibration (sum_j (M^T u)_j^2 sigma_j^2 at each calibrated direction
  // u, averaged over the samples); NaN where neither is known (the RMS is
  // then the noise's only estimate).
  double noise = std::numeric_limits<double>::quiet_NaN();
  bool noise_from_static_record = false;
};

struct CalibrateResults {
  // The readings' units (Dataset::units): the calibrated field is in them
  // where a field magnitude was given.
  FieldUnits units = FieldUnits::kRaw;
  // The closed forms, on turntable data.
  std::optional<ClosedFormResult> literal;
  std::optional<ClosedFormResult> sine_fit;
  // With method ellipsoid or all.
  std::optional<EllipsoidFitResult> ellipsoid;
  // With method fit, turntable or all.
  std::optional<FitResult> fit;
  // With method turntable or all. On free-rotation data the fit is not run:
  // summary.status is kNotRun and summary.message says why.
  std::optional<TurntableFitResult> turntable;

  // Absent when no estimator gave a usable calibration; then
  // no_calibration_reason says why (the failures, in order).
  std::optional<ChosenCalibration> calibration;
  std::string no_calibration_reason;

  // The circles and the sphere under the chosen calibration (absent
  // without one).
  std::optional<NonlinearityResult> nonlinearity;
  // The pooled within-step noise, always computed (invalid without steps).
  NoiseEstimate noise;
  // The Allan deviation of options.static_record, when given.
  std::optional<AllanResult> allan;
  // The chosen calibration's norm against F and the noise (absent without
  // a calibration).
  std::optional<NormCheck> norm_check;

  // Free-rotation data: the coverage of the sphere of field directions and
  // its hints (under the chosen calibration, else the norm fit's or the
  // ellipsoid fit's estimate; absent when there is none), and the test for
  // a mixed recording (under the chosen calibration).
  std::optional<SphereCoverage> coverage;
  std::optional<RecordingStructure> recording;

  // What the report's figures of turntable data draw: the sine fit of each
  // present sweep (x, y, z order; also where the closed form failed), and,
  // without a calibration, the circles of the raw readings.
  std::vector<SweepConstants> sweep_sine_fits;
  std::optional<NonlinearityResult> uncalibrated_nonlinearity;

  // The points left out as gross outliers (CalibrateOptions::
  // screen_outliers), in the data's order; every estimator and diagnostic
  // above ran without them.
  std::vector<OutlierPoint> outliers;

  // The dataset's warnings, then each estimator's and the diagnostics',
  // prefixed by their source ("fit: ", "turntable: ", "outlier: ", ...).
  std::vector<Warning> warnings;

  // The wall time in seconds (steady clock) of each stage Calibrate ran, in
  // the order run: "closed_forms", "ellipsoid_fit", "norm_fit" (with its
  // covariance and bias correction), "known_angle_fit", "diagnostics"
  // (noise, nonlinearity, sweep sine fits, Allan deviation) and
  // "free_rotation_checks" (coverage, recording). A stage that does not
  // apply to the data or the method is not listed.
  std::vector<std::pair<std::string, double>> timings;
};

// Runs the estimators options.method asks for on `data` and chooses the
// calibration:
//   turntable data: the sine-fit closed form (the literal one with method
//     literal, where it succeeds);
//   method ellipsoid: the ellipsoid fit where it succeeds;
//   method fit, turntable, all: the norm fit where it succeeds;
//   method turntable, all: the known-angle fit where it is usable;
// each later success replacing the earlier one. Throws
// std::invalid_argument for data or options the estimators reject (as they
// do); an estimator that fails is a result, never an exception.
CalibrateResults Calibrate(const Dataset& data,
                           const CalibrateOptions& options = {});

}  // namespace magcal

#endif  // MAGCAL_PIPELINE_H_
