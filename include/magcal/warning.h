// A warning: a stable code a program can key on, and a sentence for the
// user. Every result that can warn (the readers, the estimators, the
// diagnostics, the export and the pipeline) holds a std::vector<Warning>;
// the pipeline gathers them into CalibrateResults::warnings, prefixing each
// message with its source ("fit: ", "turntable: ", ...) and keeping its code.
// The codes' names (ToString) are part of the JSON contract (docs/json.md,
// "warning_codes") and never change meaning; new codes may be added.
#ifndef MAGCAL_WARNING_H_
#define MAGCAL_WARNING_H_

#include <string>

namespace magcal {

enum class WarningCode {
  // The pipeline.
  kEstimatorFailed,  // an estimator gave no calibration (its status and why)
  kMethodNotApplicable,  // the method asked for does not apply to the data
  kNotRepresentable,     // the calibration lies beyond the doubles
  kOutlier,              // a point left out as an outlier
  kCoverageGap,          // free rotation: directions the samples do not cover
  kMixedRecording,       // static positions and motion in one recording
  // The closed forms.
  kLiteralAssumptions,     // eqs 6-7's mean and RMS off (no whole turns, uneven
                           // steps)
  kSweepsDiffer,           // a channel's amplitudes differ between sweeps
  kClosedFormAssumptions,  // a check of the sine-fit closed form failed
  // The norm fit.
  kTwoSweeps,              // turntable data with two sweeps: a poor ellipsoid
  kStartRejected,          // the start asked for failed; another was used
  kModelFallback,          // the data do not determine the model asked for
  kWeakDesign,             // the offset rests on what the model holds fixed;
                           // the joint fit: the poses barely determine it
  kHeldMisfit,             // the residuals show what the model holds fixed
  kNoiseBias,              // the second-order bias matters and is not removed
  kBiasCorrectionSkipped,  // the bias correction could not be made
  kBiasCorrectionPartial,  // some bootstrap replicates failed
  // The known-angle fit.
  kNoStandardErrors,  // the information matrix could not be inverted
  kAxesFlipped,       // W's diagonal has negative entries (axes turned or signs
                      // reversed)
  kAxesOffFixture,    // the sensor axes do not lie along the fixture axes
  kLeftHanded,        // det W <= 0
  // The joint magnetometer-accelerometer fit.
  kNegativeDip,  // southern hemisphere, or a magnetometer axis (or the
                 // accelerometer) reversed
  // The diagnostics.
  kNoiseUnknown,           // no noise floors: no step has two samples
  kNonlinearityFitFailed,  // a circle or sphere of the nonlinearity did not fit
  // The readers.
  kCalibratedInput,   // the series is the firmware's calibrated field
  kRawReconstructed,  // the raw field was recomputed from a corrected one
  kSeriesNotRead,     // a series lacks the columns it needs
  kLogTruncated,      // the end of the log is cut short or erased
  kLogSkipped,        // messages inside the log skipped
  kSamplesDropped,    // samples with non-finite values dropped
  // The Allan deviation.
  kTauDropped,  // a tau asked for that the record has no room for (magcal
                // allan)
  // The firmware export.
  kExportLimit,      // a value the firmware would refuse or clip
  kRotationDropped,  // the export's form has no place for the rotation
  // The World Magnetic Model.
  kWeakHorizontalField,  // NOAA's caution or blackout zone: the declination
                         // is unreliable (magcal field)
  kFieldNotFromModel,    // the log's GPS place or date lies outside the
                         // model: F not taken from it (calibrate)
  // The vehicle.
  kMountingRotationDisagrees,  // the compass's rotation found from the dip
                               // is not the one the log's parameter sets
  kCurrentNotCompensated,      // the log has a battery current, but its
                               // field was not determined or not significant
  kPlanarAxisAssumed,          // a planar calibration's turning axis, not the
                               // sensor's z, taken as pointing down
};

// The code's stable name: "estimator_failed", "weak_design", ...
const char* ToString(WarningCode code);

// Sets *code to the code named `name`; false if no code is.
bool WarningCodeFromString(const std::string& name, WarningCode* code);

struct Warning {
  WarningCode code = WarningCode::kEstimatorFailed;
  std::string message;  // one sentence for the user; not for matching
};

inline bool operator==(const Warning& a, const Warning& b) {
  return a.code == b.code && a.message == b.message;
}

}  // namespace magcal

#endif  // MAGCAL_WARNING_H_
