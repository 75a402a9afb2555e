#include "cli/fit_json.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <thread>

#include "cli/calibrate.h"

namespace magcal::cli {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

std::string Fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

std::string Vec(const Eigen::Vector3d& v) { return FormatVector(v, "%13.6g"); }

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

nlohmann::json Angles(const Eigen::Vector3d& rad) {
  return {{"xy", rad(0) * kRadToDeg},
          {"xz", rad(1) * kRadToDeg},
          {"yz", rad(2) * kRadToDeg}};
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

}  // namespace

void AddFitOptions(CLI::App* cmd, CalibrateOptions* options) {
  cmd->add_option("--method", options->method,
                  "Estimator for 'calibration': sine_fit, literal (closed "
                  "forms, turntable data), ellipsoid (algebraic), fit "
                  "(nonlinear least squares under |B| = F), turntable (the "
                  "known-angle fit: all 12 parameters, misalignment included), "
                  "all")
      ->check(CLI::IsMember(
          {"sine_fit", "literal", "ellipsoid", "fit", "turntable", "all"}))
      ->capture_default_str();
  const std::map<std::string, Gauge> gauges = {
      {"triangular", Gauge::kUpperTriangular}, {"symmetric", Gauge::kSymmetric}};
  cmd->add_option("--gauge", options->gauge,
                  "Form of M: triangular (upper, default) or symmetric "
                  "(as MATLAB magcal, PX4, Magneto)")
      ->transform(CLI::CheckedTransformer(gauges))
      ->option_text("triangular|symmetric");
  cmd->add_option("--field", options->field_magnitude,
                  "Local field magnitude F in output units; omitted: F = 1 "
                  "(relative)")
      ->check(CLI::PositiveNumber);
  const std::map<std::string, RobustLoss> losses = {
      {"none", RobustLoss::kNone},
      {"huber", RobustLoss::kHuber},
      {"cauchy", RobustLoss::kCauchy}};
  cmd->add_option("--robust", options->robust,
                  "Robust loss against disturbances: none, huber, cauchy")
      ->transform(CLI::CheckedTransformer(losses))
      ->option_text("none|huber|cauchy");
  const std::map<std::string, BiasCorrection> corrections = {
      {"none", BiasCorrection::kNone},
      {"bootstrap", BiasCorrection::kBootstrap},
      {"auto", BiasCorrection::kAuto}};
  cmd->add_option("--bias-correction", options->bias_correction,
                  "The fit's second-order noise bias: auto (remove it by a "
                  "bootstrap where the noise makes it matter), bootstrap "
                  "(always), none")
      ->transform(CLI::CheckedTransformer(corrections))
      ->option_text("auto|bootstrap|none");
}

FitOptions MakeFitOptions(const CalibrateOptions& options) {
  FitOptions o;
  o.gauge = options.gauge;
  o.field_magnitude = options.field_magnitude;
  o.loss = options.robust;
  o.bias_correction = options.bias_correction;
  // Every core for the bootstrap's refits (and Ceres' blocks with a loss).
  o.num_threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return o;
}

EllipsoidFitOptions MakeEllipsoidFitOptions(const CalibrateOptions& options) {
  EllipsoidFitOptions o;
  o.gauge = options.gauge;
  o.field_magnitude = options.field_magnitude;
  return o;
}

nlohmann::json FitJson(const FitResult& r) {
  nlohmann::json j = CalibrationJson(r.calibration);
  j["field"] = r.field_magnitude;
  j["field_given"] = r.field_given;
  j["gauge"] = ToString(r.gauge);
  j["start"] = ToString(r.start_used);
  j["sensitivity"] = ToJson(r.gauge_free.sensitivity);
  j["nonorthogonality_deg"] = Angles(r.gauge_free.nonorthogonality_rad);
  if (r.covariance_ok) {
    j["offset_std"] = ToJson(r.offset_std);
    j["sensitivity_std"] = ToJson(r.sensitivity_std);
    j["nonorthogonality_std_deg"] = Angles(r.nonorthogonality_std_rad);
  } else {
    j["offset_std"] = nullptr;
    j["sensitivity_std"] = nullptr;
    j["nonorthogonality_std_deg"] = nullptr;
  }
  j["residual_rms"] = r.residual_rms;
  j["residual_max"] = r.residual_max;
  j["residual_rms_start"] = r.residual_rms_start;
  j["residual_max_start"] = r.residual_max_start;
  j["reduced_chi2"] = r.reduced_chi_square;
  j["weighted"] = r.weighted;
  j["points"] = r.points;
  j["coverage"] = r.coverage_ratio;
  j["robust"] = ToString(r.loss);
  j["discounted"] = r.discounted;
  j["loss_scale"] = r.loss_scale;
  j["bias_ratio"] = r.bias_ratio;
  if (r.bias_corrected) {
    j["bias_correction"] = {
        {"method", "bootstrap"},
        {"replicates", r.bias_replicates},
        {"offset_bias", ToJson(r.estimated_bias.offset)},
        {"sensitivity_bias", ToJson(r.estimated_bias.sensitivity)},
        {"nonorthogonality_bias_deg", Angles(r.estimated_bias.nonorthogonality_rad)},
        {"offset_std", ToJson(r.bootstrap_std.offset)},
        {"sensitivity_std", ToJson(r.bootstrap_std.sensitivity)},
        {"nonorthogonality_std_deg", Angles(r.bootstrap_std.nonorthogonality_rad)},
        {"noise", ToJson(r.bootstrap_noise)},
        {"noise_estimated", r.noise_estimated}};
  } else {
    j["bias_correction"] = nullptr;
  }
  j["iterations"] = r.summary.iterations;
  j["bias_iterations"] = r.bias_iterations;
  j["information_ratio"] = r.information_ratio;
  j["converged"] = r.summary.converged;
  j["termination"] = r.summary.termination;
  j["failure"] = r.IsSolutionUsable() ? nlohmann::json(nullptr)
                        : nlohmann::json(ToString(r.summary.status));
  j["message"] = r.summary.message;
  return j;
}

void FitReport(const FitResult& r, std::ostream& out) {
  out << "Fit: least squares of |M (b - o)| = F (eqs 1-2), " << ToString(r.gauge)
      << " M, " << FieldText(r.field_magnitude, r.field_given) << "\n";
  if (!r.IsSolutionUsable()) {
    out << "  FAILED (" << ToString(r.summary.status) << "): "
        << r.summary.message << "\n";
    if (r.summary.status != FitStatus::kNoConvergence) return;
    out << "  the values below are where the solver stopped: do not use them\n";
  }
  out << "  " << r.points << " points" << (r.weighted ? ", weighted by their standard errors" : ", unit weights")
      << ", start " << ToString(r.start_used) << ", " << r.summary.iterations
      << " iterations, " << (r.summary.converged ? "converged" : "NOT converged")
      << "\n";
  MatrixLines(r.calibration, out);
  out << "  o  " << WithErrors(r.calibration.offset, r.offset_std, r.covariance_ok)
      << "\n";
  out << "  b0 " << Vec(r.calibration.Bias()) << "   (b0 = -M o)\n";
  out << "  sensitivity s_j (raw units per field unit)\n     "
      << WithErrors(r.gauge_free.sensitivity, r.sensitivity_std, r.covariance_ok)
      << "\n";
  out << "  non-orthogonality xy xz yz, deg\n     "
      << WithErrors(r.gauge_free.nonorthogonality_rad, r.nonorthogonality_std_rad,
                    r.covariance_ok, kRadToDeg)
      << "\n";
  if (!r.covariance_ok && r.IsSolutionUsable()) out << "  (no standard errors)\n";
  out << "  norm residual |B| - F: RMS " << Fmt("%.4g", r.residual_rms) << ", max "
      << Fmt("%.4g", r.residual_max) << " (start: RMS "
      << Fmt("%.4g", r.residual_rms_start) << ", max "
      << Fmt("%.4g", r.residual_max_start) << ")\n";
  if (r.weighted) {
    out << "  reduced chi-square " << Fmt("%.4g", r.reduced_chi_square) << "\n";
  }
  if (r.loss_scale > 0.0) {
    out << "  robust loss scale " << Fmt("%.4g", r.loss_scale) << ": "
        << r.discounted << " points discounted\n";
  }
  if (r.bias_corrected) {
    out << "  bias-corrected (bootstrap, " << r.bias_replicates
        << " fits, noise " << Vec(r.bootstrap_noise)
        << (r.noise_estimated ? " from the residuals" : " as given") << ")\n"
        << "  removed bias: offset " << Vec(r.estimated_bias.offset) << "\n"
        << "                sensitivity " << Vec(r.estimated_bias.sensitivity) << "\n"
        << "                non-orthogonality deg "
        << Vec(kRadToDeg * r.estimated_bias.nonorthogonality_rad) << "\n"
        << "  bootstrap std: offset " << Vec(r.bootstrap_std.offset) << "\n";
  }
}

nlohmann::json EllipsoidJson(const EllipsoidFitResult& r) {
  nlohmann::json j = CalibrationJson(r.calibration);
  const Calibration& c = r.calibration;
  j["field"] = r.field_magnitude;
  j["field_given"] = r.field_given;
  j["gauge"] = ToString(r.gauge);
  const GaugeFreeParameters g = GaugeFree(c);
  j["sensitivity"] = r.IsSolutionUsable() ? ToJson(g.sensitivity) : nlohmann::json(nullptr);
  j["nonorthogonality_deg"] =
      r.IsSolutionUsable() ? Angles(g.nonorthogonality_rad) : nlohmann::json(nullptr);
  j["residual_rms"] = r.residual_rms;
  j["residual_max"] = r.residual_max;
  j["points"] = r.points;
  j["coverage"] = r.coverage_ratio;
  j["failure"] = r.IsSolutionUsable() ? nlohmann::json(nullptr) : nlohmann::json(ToString(r.status));
  j["message"] = r.message;
  return j;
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

void RunFitEstimators(const Dataset& data, const CalibrateOptions& options,
                      nlohmann::json* json, std::ostream& report,
                      nlohmann::json* warnings, Calibration* calibration,
                      std::string* method) {
  const std::string& m = options.method;
  if (m == "ellipsoid" || m == "all") {
    const EllipsoidFitResult e = FitEllipsoid(data, MakeEllipsoidFitOptions(options));
    (*json)["ellipsoid"] = EllipsoidJson(e);
    EllipsoidReport(e, report);
    report << "\n";
    if (m == "ellipsoid") {
      if (e.IsSolutionUsable()) {
        *calibration = e.calibration;
        *method = "ellipsoid";
      } else {
        warnings->push_back("ellipsoid fit failed (" + std::string(ToString(e.status)) +
                            "): " + e.message);
      }
    }
  }
  if (m == "fit" || m == "all" || m == "turntable") {
    const FitResult f = FitCalibration(data, MakeFitOptions(options));
    (*json)["fit"] = FitJson(f);
    FitReport(f, report);
    report << "\n";
    for (const std::string& w : f.warnings) warnings->push_back("fit: " + w);
    if (f.IsSolutionUsable()) {
      *calibration = f.calibration;
      *method = "fit";
    } else {
      warnings->push_back(
          "fit failed (" + std::string(ToString(f.summary.status)) + "): " +
          f.summary.message +
          (*method == "none" ? std::string("; no calibration")
                             : "; the calibration is the " + *method + " one"));
    }
  }
}

}  // namespace magcal::cli
