// The readable report of `magcal calibrate`, one section per estimator.
#include "cli/views/text_view.h"

#include <cmath>
#include <cstdio>
#include <optional>
#include <ostream>
#include <sstream>

#include "cli/views/format.h"
#include "internal/text_format.h"

namespace magcal::cli {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

std::string Vec(const Eigen::Vector3d& v) { return FormatVector(v, "%13.6g"); }

// "-" for a value that cannot be computed.
std::string FmtFinite(const char* format, double v) {
  return std::isfinite(v) ? Fmt(format, v) : "-";
}

// "value +- se" for three values.
std::string WithErrors(const Eigen::Vector3d& v, const Eigen::Vector3d& se,
                       bool have_se, double scale = 1.0) {
  std::string s;
  for (int j = 0; j < 3; ++j) {
    s += Fmt("%12.6g", scale * v(j));
    s += have_se ? " +- " + Fmt("%-9.3g", scale * se(j)) : std::string(13, ' ');
  }
  return s;
}

void MatrixLines(const Calibration& c, std::ostream& out) {
  for (int i = 0; i < 3; ++i) {
    out << (i == 0 ? "  M  " : "     ") << Vec(c.matrix.row(i).transpose()) << "\n";
  }
}

std::string FieldText(double field, bool given) {
  return given ? "F = " + Fmt("%.6g", field) + " (given)"
               : "F = 1 (field magnitude unknown: calibrated magnitudes are "
                 "relative to the local field)";
}

void ClosedFormReport(const ClosedFormResult& r, std::ostream& out) {
  out << "Closed form, " << ToString(r.method)
      << (r.method == ClosedFormMethod::kLiteral
              ? " (eqs 6-11 as written; amplitude = RMS about the mean)\n"
              : " (least-squares sine fit per sweep; amplitude = A)\n");
  if (!r.IsSolutionUsable()) {
    out << "  failed: " << r.message << "\n";
    for (std::size_t i = 1; i < r.assumption_warnings.size(); ++i) {
      out << "  also: " << r.assumption_warnings[i] << "\n";
    }
    return;
  }
  out << "  sweep  channel offsets (x y z)            amplitudes (x y z)\n";
  for (const SweepConstants& s : r.sweeps) {
    out << "  " << ToString(s.sweep) << "     " << FormatVector(s.offset) << "  "
        << FormatVector(s.amplitude) << "   (" << s.steps << " steps, "
        << s.span_deg << " deg)\n";
  }
  out << "  additive constants b0 (eq 8)      " << FormatVector(r.additive) << "\n";
  out << "  multiplicative constants m (eq 11)" << FormatVector(r.multiplicative) << "\n";
}

void EllipsoidReport(const EllipsoidFitResult& r, std::ostream& out) {
  out << "Ellipsoid fit (algebraic, Li and Griffiths 2004), " << ToString(r.gauge)
      << " M, " << FieldText(r.field_magnitude, r.field_given) << "\n";
  if (!r.IsSolutionUsable()) {
    out << "  FAILED (" << ToString(r.status) << "): " << r.message << "\n";
    return;
  }
  MatrixLines(r.calibration, out);
  out << "  o  " << Vec(r.calibration.offset) << "\n";
  out << "  norm residual |B| - F: RMS " << Fmt("%.4g", r.residual_rms) << ", max "
      << Fmt("%.4g", r.residual_max) << ", " << r.points << " points\n";
}

// The norm fit's model and model_reason, when it is not the full one or
// the fallback found no smaller one.
void ModelLines(const FitResult& r, std::ostream& out) {
  if (r.model == FitModel::kFull && r.model_reason.empty()) return;
  out << "  model " << ToString(r.model);
  if (!r.model_reason.empty()) out << ": " << r.model_reason;
  out << "\n";
}

// What a model holds: its values without a standard error, and a note.
std::string Held(const Eigen::Vector3d& v, const FitResult& r, double scale = 1.0) {
  return WithErrors(v, v, false, scale) + " (held by the " + ToString(r.model) +
         " model: not estimated)";
}

// The offset, b0, sensitivities and non-orthogonality angles, with their
// standard errors where the model estimates them.
void GaugeFreeLines(const FitResult& r, std::ostream& out) {
  const GaugeFreeParameters& g = r.gauge_free;
  out << "  o  "
      << WithErrors(r.calibration.offset, r.uncertainty.offset_std,
                    r.uncertainty.covariance_ok)
      << "\n";
  out << "  b0 " << Vec(r.calibration.Bias()) << "   (b0 = -M o)\n";
  out << "  sensitivity s_j (raw units per field unit)\n     "
      << (EstimatesSensitivity(r.model)
              ? WithErrors(g.sensitivity, r.uncertainty.sensitivity_std,
                           r.uncertainty.covariance_ok)
              : Held(g.sensitivity, r))
      << "\n";
  out << "  non-orthogonality xy xz yz, deg\n     "
      << (EstimatesNonorthogonality(r.model)
              ? WithErrors(g.nonorthogonality_rad,
                           r.uncertainty.nonorthogonality_std_rad,
                           r.uncertainty.covariance_ok, kRadToDeg)
              : Held(g.nonorthogonality_rad, r, kRadToDeg))
      << "\n";
}

// The norm fit's design: its offset error over a full sphere's, and what
// the model holds would move or leave.
void DesignLines(const FitResult& r, std::ostream& out) {
  if (std::isfinite(r.summary.design_std_ratio)) {
    out << "  design_std_ratio " << Fmt("%.3g", r.summary.design_std_ratio)
        << " (the offset's standard error over what as many points spread over "
           "the sphere would give; above "
        << Fmt("%.3g", r.summary.max_design_std_ratio) << " is weak)\n";
  }
  if (r.model != FitModel::kFull && r.design.held_offset_shift.allFinite()) {
    out << "  held_offset_shift " << Vec(r.design.held_offset_shift)
        << " (the offset's move if the axes were 1 deg non-orthogonal or 1 % "
           "apart in "
           "sensitivity)\n";
  }
  if (r.design.held_misfit_dof > 0 &&
      std::isfinite(r.design.held_misfit_chi2)) {
    out << "  held_misfit chi^2 " << Fmt("%.3g", r.design.held_misfit_chi2)
        << " on " << r.design.held_misfit_dof << " dof, "
        << Fmt("%.2g", 100.0 * r.design.held_misfit_fraction)
        << " % of the field (the residuals' dependence on direction that what "
           "the model "
           "holds leaves; above the 0.999 quantile and what 1 deg and 1 % "
           "could leave, "
           "the data contradict the model)\n";
  }
}

// The norm fit's bias correction, where it made one.
void BiasCorrectionLines(const FitResult& r, std::ostream& out) {
  if (!r.bias.corrected) return;
  const bool bootstrap = r.bias.method == BiasCorrection::kBootstrap;
  out << "  bias-corrected ("
      << (bootstrap
              ? "bootstrap, " + std::to_string(r.bias.replicates) + " fits"
              : std::string("analytic, second order"))
      << ", noise " << Vec(r.bias.noise)
      << (r.bias.noise_estimated ? " from the residuals" : " as given") << ")\n"
      << "  removed bias: offset " << Vec(r.bias.estimated.offset) << "\n"
      << "                sensitivity " << Vec(r.bias.estimated.sensitivity)
      << "\n"
      << "                non-orthogonality deg "
      << Vec(kRadToDeg * r.bias.estimated.nonorthogonality_rad) << "\n";
  if (bootstrap)
    out << "  bootstrap std: offset " << Vec(r.bias.bootstrap_std.offset)
        << "\n";
}

void FitReport(const FitResult& r, std::ostream& out) {
  out << "Fit: least squares of |M (b - o)| = F (eqs 1-2), " << ToString(r.gauge)
      << " M, " << FieldText(r.field_magnitude, r.field_given) << "\n";
  ModelLines(r, out);
  if (!r.IsSolutionUsable()) {
    out << "  FAILED (" << ToString(r.summary.status) << "): "
        << r.summary.message << "\n";
    if (r.summary.status != FitStatus::kNoConvergence) return;
    out << "  the values below are where the solver stopped: do not use them\n";
  }
  out << "  " << r.points.count << " points"
      << (r.points.weighted ? ", weighted by their standard errors"
                            : ", unit weights")
      << ", start " << ToString(r.start_used) << ", " << r.summary.iterations
      << " iterations, "
      << (r.summary.converged ? "converged" : "NOT converged") << "\n";
  MatrixLines(r.calibration, out);
  GaugeFreeLines(r, out);
  if (!r.uncertainty.covariance_ok && r.IsSolutionUsable())
    out << "  (no standard errors)\n";
  DesignLines(r, out);
  out << "  norm residual |B| - F: RMS " << Fmt("%.4g", r.points.residual_rms)
      << ", max " << Fmt("%.4g", r.points.residual_max) << " (start: RMS "
      << Fmt("%.4g", r.points.residual_rms_start) << ", max "
      << Fmt("%.4g", r.points.residual_max_start) << ")\n";
  if (r.points.weighted) {
    out << "  reduced chi-square " << Fmt("%.4g", r.summary.reduced_chi_square)
        << "\n";
  }
  if (r.points.binned) {
    out << "  fitted " << r.points.count << " direction cells (side "
        << Fmt("%.4g", r.points.cell_size) << " raw units) of "
        << Fmt("%.0f", r.points.samples)
        << " samples; residuals are the cell means'\n";
  }
  if (r.points.loss_scale > 0.0) {
    out << "  robust loss scale " << Fmt("%.4g", r.points.loss_scale) << ": "
        << r.points.discounted << " points discounted\n";
  }
  BiasCorrectionLines(r, out);
}

void TurntableReport(const TurntableFitResult& r, std::ostream& out) {
  const TurntableFitSummary& s = r.summary;
  out << "Known-angle turntable fit (b = W R_k(-theta) C_k f + o; docs/MATH.md "
         "sections 2 and 4)\n";
  out << "  " << s.BriefReport() << "\n";
  if (s.status == TurntableFitStatus::kNotRun ||
      s.status == TurntableFitStatus::kTooFewSweeps ||
      s.status == TurntableFitStatus::kStartFailed) {
    return;
  }
  for (int i = 0; i < 3; ++i) {
    out << (i == 0 ? "  W  " : "     ")
        << FormatVector(r.sensor_matrix.row(i).transpose()) << "\n";
  }
  // Standard errors where the information determines them.
  const auto se = [&r](const Eigen::Vector3d& v) {
    return r.uncertainty.covariance_ok ? "   +- " + FormatVector(v, "%10.3g")
                                       : std::string("   +- not determined");
  };
  out << "  o  " << FormatVector(r.offset) << se(r.uncertainty.offset_std)
      << "\n";
  out << "  sensitivity      " << FormatVector(r.gauge_free.sensitivity)
      << se(r.uncertainty.sensitivity_std) << "\n";
  out << "  misalignment deg " << FormatVector(r.misalignment_deg)
      << se(r.uncertainty.misalignment_std_deg) << "\n";
  out << "  field elevation from the turning plane " << r.field_elevation_deg
      << " deg +- "
      << (r.uncertainty.covariance_ok
              ? Fmt("%g", r.uncertainty.field_elevation_std_deg)
              : "not determined")
      << " (field magnitude " << r.field_magnitude << ")\n";
  out << "  sweep  angle zero deg  residual RMS  step noise\n";
  for (Sweep k : kAllSweeps) {
    const int i = SweepIndex(k);
    if (!std::isfinite(r.points.residual_rms(i))) continue;
    char buf[128];
    std::snprintf(buf, sizeof buf, "  %s     %12.6g  %12.4g  %10.4g\n",
                  ToString(k), r.angle_zero_deg(i), r.points.residual_rms(i),
                  r.points.step_noise(i));
    out << buf;
  }
}

void CalibrationReport(const Calibration& c, const std::string& method,
                       std::ostream& out) {
  out << "Calibration B = M (b - o) = M b + b0, from " << method << "\n";
  for (int i = 0; i < 3; ++i) {
    out << (i == 0 ? "  M  " : "     ") << FormatVector(c.matrix.row(i).transpose())
        << "\n";
  }
  out << "  o  " << FormatVector(c.offset) << "\n";
  out << "  b0 " << FormatVector(c.Bias()) << "   (b0 = -M o; the paper's eq 8 "
      << "prints -o)\n";
}

void NonlinearityReport(const NonlinearityResult& r, const std::string& method,
                        std::ostream& out) {
  out << "Nonlinearity (calibration from " << method
      << "): radial deviation from the best circle of each sweep's turning\n"
         "channels and from the best sphere, calibrated units; harmonics of "
         "the raw channels\n"
         "against the table angle, relative to the fundamental\n";
  out << "  sweep   radius    max|d|     % R   at deg       rms  noise floor"
         "   h2 (p, q)            h3 (p, q)\n";
  auto row = [&out](const std::string& name, const ShapeDeviation& s,
                    const SweepNonlinearity* k) {
    char buf[256];
    if (!s.IsSolutionUsable()) {
      out << "  " << name << "  " << ToString(s.status) << "\n";
      return;
    }
    std::snprintf(buf, sizeof buf, "  %-6s %8.5g %9.4g %7.3g %8s %9.4g %12s",
                  name.c_str(), s.radius, s.max_deviation,
                  s.max_deviation_percent,
                  FmtFinite("%.1f", s.angle_deg_at_max).c_str(), s.rms_deviation,
                  FmtFinite("%.4g", s.noise_floor).c_str());
    out << buf;
    if (k != nullptr && k->harmonics.valid) {
      std::snprintf(
          buf, sizeof buf, "   %-9.3g %-9.3g  %-9.3g %-9.3g",
          k->harmonics.relative_h2(k->p), k->harmonics.relative_h2(k->q),
          k->harmonics.relative_h3(k->p), k->harmonics.relative_h3(k->q));
      out << buf;
    }
    out << "\n";
  };
  for (const SweepNonlinearity& k : r.sweeps)
    row(ToString(k.sweep), k.circle, &k);
  row("sphere", r.sphere, nullptr);
  out << "  (noise floor: the expected max |d| from noise alone; a max |d| "
         "well above it is shape, not noise)\n";
}

// One estimator's section and a blank line, where the estimator ran.
template <typename Result>
void Section(const std::optional<Result>& result,
             void (*report)(const Result&, std::ostream&), std::ostream& out) {
  if (!result) return;
  report(*result, out);
  out << "\n";
}

// The diagnostics after the calibration: the coverage of the sphere, the
// recording's structure and the noise per sample, where known.
void DiagnosticsLines(const CalibrateResults& r, std::ostream& out) {
  if (r.coverage && r.coverage->analyzed) {
    out << "\n"
        << magcal::internal::Format(
               "Coverage of the sphere of field directions: %.0f %% of %zu equal-area "
               "cells, mean resultant %.2f (0: all round, 1: one direction)\n",
               100.0 * r.coverage->cell_fraction, r.coverage->cell_counts.size(),
               r.coverage->mean_resultant);
  }
  if (r.recording && r.recording->analyzed) {
    // The ratio needs samples both at rest and moving.
    char ratio[48] = "not defined";
    if (std::isfinite(r.recording->residual_ratio)) {
      std::snprintf(ratio, sizeof ratio, "%.2f", r.recording->residual_ratio);
    }
    char buf[240];
    std::snprintf(buf, sizeof buf,
                  "Recording: %.0f %% at rest, %d distinct static positions, norm residual "
                  "moving / at rest %s%s\n",
                  100.0 * r.recording->rest_fraction, r.recording->distinct_positions, ratio,
                  r.recording->mixed ? " (mixed: see warnings)" : "");
    out << buf;
  }
  if (r.noise.valid()) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "Noise per sample (pooled within-step scatter, %ld dof): "
                  "%.4g %.4g %.4g\n",
                  r.noise.degrees_of_freedom, r.noise.per_channel(0),
                  r.noise.per_channel(1), r.noise.per_channel(2));
    out << "\n" << buf;
  }
}

}  // namespace

std::string TextReport(const Dataset& data, const CalibrateResults& r) {
  std::ostringstream out;
  out << "magcal calibrate: " << data.source << "\n"
      << "  " << ToString(data.kind) << " data, " << data.SampleCount()
      << " samples";
  if (data.kind == DataKind::kTurntable) {
    out << " in " << data.steps.size() << " steps, sweeps";
    for (Sweep k : data.SweepsPresent()) out << " " << ToString(k);
  }
  out << ", readings in " << ToString(data.units) << "\n\n";
  Section(r.literal, ClosedFormReport, out);
  Section(r.sine_fit, ClosedFormReport, out);
  Section(r.ellipsoid, EllipsoidReport, out);
  Section(r.fit, FitReport, out);
  // A known-angle fit that was not run (free-rotation data) has only its
  // warning.
  if (r.turntable && r.turntable->summary.status != TurntableFitStatus::kNotRun) {
    TurntableReport(*r.turntable, out);
    out << "\n";
  }
  if (r.calibration) {
    const std::string method = ToString(r.calibration->method);
    CalibrationReport(r.calibration->calibration, method, out);
    if (r.nonlinearity) {
      out << "\n";
      NonlinearityReport(*r.nonlinearity, method, out);
    }
  } else {
    out << "NO CALIBRATION: the data do not determine one.\n  "
        << r.no_calibration_reason << "\n";
  }
  DiagnosticsLines(r, out);
  if (!r.warnings.empty()) {
    out << "\nWarnings:\n";
    for (const Warning& w : r.warnings) out << "  - " << w.message << "\n";
  }
  return out.str();
}

}  // namespace magcal::cli
