// The JSON view of CalibrateResults (the README's JSON contract).
#include "cli/views/json_view.h"

#include <cmath>
#include <string>
#include <utility>

#include "cli/views/format.h"

namespace magcal::cli {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

nlohmann::json Angles(const Eigen::Vector3d& rad) {
  return {{"xy", rad(0) * kRadToDeg},
          {"xz", rad(1) * kRadToDeg},
          {"yz", rad(2) * kRadToDeg}};
}

// `value`, or null where it is not estimated (no covariance, or a quantity
// the fit's model holds): never a 0 that reads as a valid standard error.
nlohmann::json Estimated(bool estimated, nlohmann::json value) {
  return estimated ? std::move(value) : nlohmann::json(nullptr);
}

// The text, or null when empty.
nlohmann::json Text(const std::string& text) {
  return text.empty() ? nlohmann::json(nullptr) : nlohmann::json(text);
}

// {x, y, z}, present sweeps only (NaN marks an absent sweep).
nlohmann::json PerSweep(const Eigen::Vector3d& v) {
  nlohmann::json j = nlohmann::json::object();
  for (Sweep k : kAllSweeps) {
    if (std::isfinite(v(SweepIndex(k)))) j[ToString(k)] = v(SweepIndex(k));
  }
  return j;
}

nlohmann::json ShapeJson(const ShapeDeviation& s, bool circle) {
  nlohmann::json j;
  j["status"] = ToString(s.status);
  j["points"] = s.points;
  if (!s.IsSolutionUsable()) return j;
  j["max_deviation"] = s.max_deviation;
  j["max_deviation_percent"] = Number(s.max_deviation_percent);
  j["rms_deviation"] = s.rms_deviation;
  j["noise_floor"] = Number(s.noise_floor);
  j["radial_noise"] = Number(s.radial_noise);
  j["radius"] = s.radius;
  j["centre"] = ToJson(s.centre);
  j["iterations"] = s.iterations;
  if (circle) {
    j["angle_deg_at_max"] = Number(s.angle_deg_at_max);
    j["polar_angle_deg_at_max"] = Number(s.polar_angle_deg_at_max);
    // Orders 1..4 of d against the point's own polar angle (no table angle
    // needed): 2 ellipse, 3 quadratic, 4 cubic (nonlinearity.h).
    j["radial_harmonics"] = nlohmann::json::array(
        {Number(s.radial_harmonics(0)), Number(s.radial_harmonics(1)),
         Number(s.radial_harmonics(2)), Number(s.radial_harmonics(3))});
  } else {
    j["direction_at_max"] = ToJson(s.direction_at_max);
  }
  return j;
}

// One channel's assumption checks (ChannelCheck); null where not computed.
nlohmann::json ChannelCheckJson(const ChannelCheck& c) {
  nlohmann::json sweeps = nlohmann::json::array();
  for (Sweep k : c.sweeps) {
    if (k != Sweep::kNone) sweeps.push_back(ToString(k));
  }
  const auto count = static_cast<Eigen::Index>(sweeps.size());
  nlohmann::json offsets = nlohmann::json::array(), stds = nlohmann::json::array();
  for (Eigen::Index m = 0; m < count; ++m) {
    offsets.push_back(Number(c.offset_estimate(m)));
    stds.push_back(Number(c.offset_standard_error(m)));
  }
  return {{"sweeps", sweeps},
          {"offset_estimates", offsets},
          {"offset_std", stds},
          {"noise_dof", c.noise_degrees_of_freedom},
          {"disagreement_sigma", Number(c.disagreement_sigma)},
          {"additive_std", Number(c.additive_standard_error)},
          {"amplitude_sigma", Number(c.amplitude_sigma)},
          {"axial_wobble_rms", Number(c.axial_wobble_rms)},
          {"axial_noise_rms", Number(c.axial_noise_rms)},
          {"axial_wobble_ratio", Number(c.axial_wobble_ratio)},
          {"axial_wobble_z", Number(c.axial_wobble_z)},
          {"axial_field", Number(c.axial_field)},
          {"axial_field_std", Number(c.axial_field_standard_error)},
          {"field_angle_deg", Number(c.field_angle_deg)},
          {"implied_offset_error", Number(c.implied_offset_error)},
          {"implied_offset_error_bound", Number(c.implied_offset_error_bound)}};
}

}  // namespace

// The keys of CalibrationJson (matrix, offset, bias) null: no estimate.
void NoCalibration(nlohmann::json* j) {
  for (const char* key : {"matrix", "offset", "bias"}) (*j)[key] = nullptr;
}

nlohmann::json ClosedFormJson(const ClosedFormResult& r) {
  nlohmann::json j;
  j["additive"] = Estimated(r.HasConstants(), ToJson(r.additive));
  j["multiplicative"] = Estimated(r.HasConstants(), ToJson(r.multiplicative));
  nlohmann::json sweeps = nlohmann::json::object();
  for (const SweepConstants& s : r.sweeps) {
    sweeps[ToString(s.sweep)] = {{"offset", ToJson(s.offset)},
                                 {"amplitude", ToJson(s.amplitude)},
                                 {"steps", s.steps},
                                 {"span_deg", s.span_deg},
                                 {"design_std_ratio", Number(s.design_std_ratio)}};
  }
  j["sweeps"] = sweeps;
  j["status"] = ToString(r.status);
  nlohmann::json checks = nlohmann::json::object();
  for (Sweep k : kAllSweeps) checks[ToString(k)] = ChannelCheckJson(r.checks[SweepIndex(k)]);
  j["checks"] = checks;
  j["assumption_warnings"] = r.assumption_warnings;
  j["failure"] = r.IsSolutionUsable() ? nlohmann::json(nullptr) : nlohmann::json(r.message);
  return j;
}

namespace {

// The bias correction of the norm fit `r` (null without one); `scales`
// and `angles`: the model estimates the sensitivities and the angles.
nlohmann::json BiasCorrectionJson(const FitResult& r, bool scales, bool angles) {
  if (!r.bias.corrected) return nullptr;
  const bool bootstrap = r.bias.method == BiasCorrection::kBootstrap;
  // The analytic correction has no replicates and no spread: its
  // standard errors are the fit's own.
  return {
      {"method", ToString(r.bias.method)},
      {"replicates", r.bias.replicates},
      {"offset_bias", ToJson(r.bias.estimated.offset)},
      {"sensitivity_bias",
       Estimated(scales, ToJson(r.bias.estimated.sensitivity))},
      {"nonorthogonality_bias_deg",
       Estimated(angles, Angles(r.bias.estimated.nonorthogonality_rad))},
      {"offset_std",
       bootstrap ? ToJson(r.bias.bootstrap_std.offset) : nlohmann::json()},
      {"sensitivity_std",
       bootstrap ? Estimated(scales, ToJson(r.bias.bootstrap_std.sensitivity))
                 : nlohmann::json()},
      {"nonorthogonality_std_deg",
       bootstrap ? Estimated(angles,
                             Angles(r.bias.bootstrap_std.nonorthogonality_rad))
                 : nlohmann::json()},
      {"noise", ToJson(r.bias.noise)},
      {"noise_estimated", r.bias.noise_estimated}};
}

// The held-out misfit of the norm fit `r` (null where it has none).
nlohmann::json HeldMisfitJson(const FitResult& r) {
  return r.design.held_misfit_dof > 0
             ? nlohmann::json{{"chi2", Number(r.design.held_misfit_chi2)},
                              {"dof", r.design.held_misfit_dof},
                              {"fraction_of_field",
                               Number(r.design.held_misfit_fraction)},
                              {"stated_fraction_of_field",
                               Number(r.design.held_misfit_stated_fraction)},
                              {"size_factor",
                               Number(r.design.held_size_factor)}}
             : nlohmann::json(nullptr);
}

}  // namespace

nlohmann::json FitJson(const FitResult& r) {
  // A fit that failed before its first solve (too few points, one sweep)
  // estimated nothing: its values are null, not the defaults.
  const bool solved = r.summary.solves > 0;
  nlohmann::json j = CalibrationJson(r.calibration);
  if (!solved) NoCalibration(&j);
  j["field"] = r.field_magnitude;
  j["field_given"] = r.field_given;
  j["gauge"] = ToString(r.gauge);
  j["start"] = ToString(r.start_used);
  j["model"] = ToString(r.model);
  j["model_reason"] = Text(r.model_reason);
  j["sensitivity"] = Estimated(solved, ToJson(r.gauge_free.sensitivity));
  j["nonorthogonality_deg"] = Estimated(solved, Angles(r.gauge_free.nonorthogonality_rad));
  const bool scales = EstimatesSensitivity(r.model);
  const bool angles = EstimatesNonorthogonality(r.model);
  j["offset_std"] =
      Estimated(r.uncertainty.covariance_ok, ToJson(r.uncertainty.offset_std));
  j["sensitivity_std"] = Estimated(r.uncertainty.covariance_ok && scales,
                                   ToJson(r.uncertainty.sensitivity_std));
  j["nonorthogonality_std_deg"] =
      Estimated(r.uncertainty.covariance_ok && angles,
                Angles(r.uncertainty.nonorthogonality_std_rad));
  j["residual_rms"] = Estimated(solved, r.points.residual_rms);
  j["residual_max"] = Estimated(solved, r.points.residual_max);
  j["residual_rms_start"] = Estimated(solved, r.points.residual_rms_start);
  j["residual_max_start"] = Estimated(solved, r.points.residual_max_start);
  j["reduced_chi_square"] = Estimated(solved, r.summary.reduced_chi_square);
  j["weighted"] = r.points.weighted;
  j["step_weighting"] = r.points.step_weighting;
  j["points"] = r.points.count;
  if (r.points.binned) {
    j["cells"] = {{"cells", r.points.count},
                  {"cell_size", r.points.cell_size},
                  {"samples", r.points.samples}};
  } else {
    j["cells"] = nullptr;
  }
  j["coverage"] = r.design.coverage_ratio;
  j["robust"] = ToString(r.points.loss);
  j["discounted"] = r.points.discounted;
  j["loss_scale"] = r.points.loss_scale;
  j["bias_ratio"] = r.bias.ratio;
  j["bias_correction"] = BiasCorrectionJson(r, scales, angles);
  j["iterations"] = r.summary.iterations;
  j["bias_iterations"] = r.bias.iterations;
  j["information_ratio"] = Estimated(solved, r.summary.information_ratio);
  j["design_std_ratio"] = Number(r.summary.design_std_ratio);
  j["held_offset_shift"] = Numbers(r.design.held_offset_shift);
  j["held_misfit"] = HeldMisfitJson(r);
  j["converged"] = r.summary.converged;
  j["termination"] = r.summary.termination;
  j["failure"] = r.IsSolutionUsable() ? nlohmann::json(nullptr)
                                      : nlohmann::json(ToString(r.summary.status));
  j["message"] = r.summary.message;
  return j;
}

nlohmann::json EllipsoidJson(const EllipsoidFitResult& r) {
  const bool usable = r.IsSolutionUsable();
  nlohmann::json j = CalibrationJson(r.calibration);
  if (!usable) NoCalibration(&j);
  const Calibration& c = r.calibration;
  j["field"] = r.field_magnitude;
  j["field_given"] = r.field_given;
  j["gauge"] = ToString(r.gauge);
  const GaugeFreeParameters g = GaugeFree(c);
  j["sensitivity"] = r.IsSolutionUsable() ? ToJson(g.sensitivity) : nlohmann::json(nullptr);
  j["nonorthogonality_deg"] =
      r.IsSolutionUsable() ? Angles(g.nonorthogonality_rad) : nlohmann::json(nullptr);
  j["residual_rms"] = Estimated(usable, r.residual_rms);
  j["residual_max"] = Estimated(usable, r.residual_max);
  j["points"] = r.points;
  j["coverage"] = r.coverage_ratio;
  j["failure"] = r.IsSolutionUsable() ? nlohmann::json(nullptr) : nlohmann::json(ToString(r.status));
  j["message"] = r.message;
  return j;
}

nlohmann::json TurntableJson(const TurntableFitResult& r) {
  const TurntableFitSummary& s = r.summary;
  nlohmann::json j;
  if (s.status == TurntableFitStatus::kNotRun) {
    j["status"] = ToString(s.status);
    j["failure"] = s.message;
    return j;
  }
  // The JSON spelling of the known-angle fit's success is "converged".
  j["status"] = s.IsSolutionUsable() ? "converged" : ToString(s.status);
  j["failure"] = s.IsSolutionUsable() ? nlohmann::json(nullptr) : nlohmann::json(s.message);
  // Failed before its solve (too few sweeps, no start): nothing estimated.
  const bool solved = s.status != TurntableFitStatus::kTooFewSweeps &&
                      s.status != TurntableFitStatus::kStartFailed;
  const bool se = solved && r.uncertainty.covariance_ok;
  j["matrix"] = Estimated(solved, ToJson(r.calibration.matrix));
  j["sensor_matrix"] = Estimated(solved, ToJson(r.sensor_matrix));
  j["offset"] = Estimated(solved, ToJson(r.offset));
  j["bias"] = Estimated(solved, ToJson(r.calibration.Bias()));
  j["offset_std"] = Estimated(se, ToJson(r.uncertainty.offset_std));
  j["sensitivity"] = Estimated(solved, ToJson(r.gauge_free.sensitivity));
  j["sensitivity_std"] = Estimated(se, ToJson(r.uncertainty.sensitivity_std));
  j["misalignment_deg"] = Estimated(solved, Numbers(r.misalignment_deg));
  j["misalignment_std_deg"] =
      Estimated(se, ToJson(r.uncertainty.misalignment_std_deg));
  j["field_magnitude"] = Estimated(solved, r.field_magnitude);
  j["field_elevation_deg"] = Estimated(solved, r.field_elevation_deg);
  j["field_elevation_std_deg"] =
      Estimated(se, r.uncertainty.field_elevation_std_deg);
  j["angle_zero_deg"] = Estimated(solved, PerSweep(r.angle_zero_deg));
  j["residual_rms_per_sweep"] =
      Estimated(solved, PerSweep(r.points.residual_rms));
  j["step_noise_per_sweep"] = PerSweep(r.points.step_noise);
  j["step_weighting"] = r.points.step_weighting;
  j["robust"] = ToString(r.points.loss);
  j["discounted"] = r.points.discounted;
  j["loss_scale"] = r.points.loss != RobustLoss::kNone
                        ? Number(r.points.loss_scale)
                        : nlohmann::json();
  j["reduced_chi2"] = Estimated(solved, Number(s.reduced_chi_square));
  j["information_ratio"] = Estimated(solved, s.information_ratio);
  j["design_std_ratio"] = Number(s.design_std_ratio);
  j["iterations"] = s.iterations;
  return j;
}

nlohmann::json NoiseJson(const NoiseEstimate& e) {
  return {{"per_channel", Numbers(e.per_channel)},
          {"degrees_of_freedom", e.degrees_of_freedom},
          {"steps_used", e.steps_used},
          {"source",
           "pooled within-step scatter, 1 sigma of one sample, "
           "input units"}};
}

nlohmann::json NonlinearityJson(const NonlinearityResult& r) {
  nlohmann::json j = nlohmann::json::object();
  for (const SweepNonlinearity& k : r.sweeps) {
    nlohmann::json s = ShapeJson(k.circle, true);
    s["turning_channels"] = {k.p, k.q};
    s["axial_stddev"] = k.axial_stddev;
    if (k.harmonics.valid) {
      s["harmonics"] = {{"h2", Numbers(k.harmonics.relative_h2)},
                        {"h3", Numbers(k.harmonics.relative_h3)},
                        {"h1_raw", ToJson(k.harmonics.h1)},
                        {"residual_rms_raw", ToJson(k.harmonics.residual_rms)}};
    } else {
      s["harmonics"] = nullptr;  // needs the table angle
    }
    j[ToString(k.sweep)] = s;
  }
  j["sphere"] = ShapeJson(r.sphere, false);
  j["noise_used"] = Numbers(r.noise_used);
  return j;
}

nlohmann::json CoverageJson(const SphereCoverage& c) {
  static const char* const kAxes[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};
  nlohmann::json axes = nlohmann::json::object();
  for (int a = 0; a < 6; ++a) axes[kAxes[a]] = c.axis_fraction[a];
  nlohmann::json hints = nlohmann::json::array();
  for (const std::string& h : c.hints) hints.push_back(h);
  return {{"samples", c.samples},
          {"cell_fraction", c.cell_fraction},
          {"mean_resultant", c.mean_resultant},
          {"mean_direction", ToJson(c.mean_direction)},
          {"axis_fraction", axes},
          {"plane_spread", c.plane_spread},
          {"plane_normal", ToJson(c.plane_normal)},
          {"hints", hints}};
}

nlohmann::json RecordingJson(const RecordingStructure& r) {
  if (!r.analyzed) return nullptr;
  return {{"samples", r.samples},
          {"sample_noise", ToJson(r.sample_noise)},
          {"rest_fraction", r.rest_fraction},
          {"moving_fraction", r.moving_fraction},
          {"static_positions", r.positions.size()},
          {"distinct_positions", r.distinct_positions},
          {"residual_rms_rest", Number(r.residual_rms_rest)},
          {"residual_rms_moving", Number(r.residual_rms_moving)},
          {"residual_ratio", Number(r.residual_ratio)},
          {"mixed", r.mixed},
          {"message", r.mixed ? nlohmann::json(r.message) : nlohmann::json(nullptr)}};
}

nlohmann::json StaticDetectJson(const StaticDetection& d) {
  nlohmann::json samples = nlohmann::json::array();
  nlohmann::json durations = nlohmann::json::array();
  nlohmann::json begins = nlohmann::json::array();
  for (const StaticInterval& i : d.intervals) {
    samples.push_back(i.count);
    durations.push_back(Number(i.duration_s));
    begins.push_back(i.begin);
  }
  nlohmann::json dropped = nlohmann::json::array();
  for (const DroppedInterval& i : d.dropped) {
    dropped.push_back({{"begin", i.begin}, {"end", i.end}, {"reason", i.reason}});
  }
  return {{"intervals", d.intervals.size()},
          {"samples", samples},
          {"duration_s", durations},
          {"begin", begins},
          {"dropped_short", d.dropped_short},
          {"dropped", dropped},
          {"moving_samples", d.moving_samples},
          {"transitions", d.transitions},
          {"quiet_level", Number(d.quiet_level)},
          {"threshold", Number(d.threshold)},
          {"accel_quiet_level", Number(d.accel_quiet_level)},
          {"accel_threshold", Number(d.accel_threshold)},
          {"summary", d.summary}};
}

nlohmann::json ToJson(const CalibrateResults& r) {
  nlohmann::json j;
  j["units"] = ToString(r.units);
  if (r.literal) j["closed_form"]["literal"] = ClosedFormJson(*r.literal);
  if (r.sine_fit) j["closed_form"]["sine_fit"] = ClosedFormJson(*r.sine_fit);
  if (r.ellipsoid) j["ellipsoid"] = EllipsoidJson(*r.ellipsoid);
  if (r.fit) j["fit"] = FitJson(*r.fit);
  if (r.turntable) j["turntable"] = TurntableJson(*r.turntable);
  nlohmann::json outliers = nlohmann::json::array();
  for (const OutlierPoint& p : r.outliers) {
    outliers.push_back({{"line", p.line > 0 ? nlohmann::json(p.line) : nlohmann::json()},
                        {"sweep", p.sweep == Sweep::kNone ? nlohmann::json()
                                                          : nlohmann::json(ToString(p.sweep))},
                        {"angle_deg", p.sweep == Sweep::kNone ? nlohmann::json()
                                                              : nlohmann::json(p.angle_deg)},
                        {"score", Number(p.score)},
                        {"reason", p.reason}});
  }
  j["outliers"] = outliers;
  // No usable calibration: null, never an identity standing in for one,
  // and the reason beside it.
  if (r.calibration) {
    j["calibration"] = CalibrationJson(r.calibration->calibration);
    j["calibration"]["method"] = ToString(r.calibration->method);
    j["calibration"]["reason"] = r.calibration->reason;
    j["calibration"]["units"] = ToString(r.units);
    j["calibration"]["field"] = r.calibration->field_given
                                    ? nlohmann::json(r.calibration->field_magnitude)
                                    : nlohmann::json(nullptr);
    j["no_calibration_reason"] = nullptr;
  } else {
    j["calibration"] = nullptr;
    j["no_calibration_reason"] = r.no_calibration_reason;
  }
  const std::string method = r.calibration ? ToString(r.calibration->method) : "none";
  j["noise"] = NoiseJson(r.noise);
  if (r.nonlinearity && r.calibration) {
    j["nonlinearity"] = NonlinearityJson(*r.nonlinearity);
    j["nonlinearity"]["calibration"] = method;
  } else {
    j["nonlinearity"] = nullptr;
  }
  if (r.coverage && r.coverage->analyzed) j["coverage"] = CoverageJson(*r.coverage);
  if (r.recording) j["recording"] = RecordingJson(*r.recording);
  nlohmann::json warnings = nlohmann::json::array();
  nlohmann::json codes = nlohmann::json::array();
  for (const Warning& w : r.warnings) {
    warnings.push_back(w.message);
    codes.push_back(ToString(w.code));
  }
  j["warnings"] = warnings;
  j["warning_codes"] = codes;
  return j;
}

}  // namespace magcal::cli
