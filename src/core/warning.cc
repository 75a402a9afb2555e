// The warning codes' stable names.
#include "magcal/warning.h"

#include "internal/enum_table.h"

namespace magcal {

namespace {

using W = WarningCode;
constexpr internal::EnumName<W> kCodes[] = {
    {W::kEstimatorFailed, "estimator_failed"},
    {W::kMethodNotApplicable, "method_not_applicable"},
    {W::kNotRepresentable, "not_representable"},
    {W::kOutlier, "outlier"},
    {W::kCoverageGap, "coverage_gap"},
    {W::kMixedRecording, "mixed_recording"},
    {W::kLiteralAssumptions, "literal_assumptions"},
    {W::kSweepsDiffer, "sweeps_differ"},
    {W::kClosedFormAssumptions, "closed_form_assumptions"},
    {W::kTwoSweeps, "two_sweeps"},
    {W::kStartRejected, "start_rejected"},
    {W::kModelFallback, "model_fallback"},
    {W::kWeakDesign, "weak_design"},
    {W::kHeldMisfit, "held_misfit"},
    {W::kNoiseBias, "noise_bias"},
    {W::kBiasCorrectionSkipped, "bias_correction_skipped"},
    {W::kBiasCorrectionPartial, "bias_correction_partial"},
    {W::kNoStandardErrors, "no_standard_errors"},
    {W::kAxesFlipped, "axes_flipped"},
    {W::kAxesOffFixture, "axes_off_fixture"},
    {W::kLeftHanded, "left_handed"},
    {W::kNegativeDip, "negative_dip"},
    {W::kNoiseUnknown, "noise_unknown"},
    {W::kNonlinearityFitFailed, "nonlinearity_fit_failed"},
    {W::kCalibratedInput, "calibrated_input"},
    {W::kRawReconstructed, "raw_reconstructed"},
    {W::kSeriesNotRead, "series_not_read"},
    {W::kLogTruncated, "log_truncated"},
    {W::kLogSkipped, "log_skipped"},
    {W::kSamplesDropped, "samples_dropped"},
    {W::kTauDropped, "tau_dropped"},
    {W::kExportLimit, "export_limit"},
    {W::kRotationDropped, "rotation_dropped"},
    {W::kWeakHorizontalField, "weak_horizontal_field"},
    {W::kFieldNotFromModel, "field_not_from_model"},
    {W::kMountingRotationDisagrees, "mounting_rotation_disagrees"},
    {W::kCurrentNotCompensated, "current_not_compensated"},
    {W::kPlanarAxisAssumed, "planar_axis_assumed"},
};

}  // namespace

const char* ToString(WarningCode code) {
  return internal::NameOf(code, kCodes);
}

bool WarningCodeFromString(const std::string& name, WarningCode* code) {
  return internal::ValueOf(name, kCodes, code);
}

}  // namespace magcal
