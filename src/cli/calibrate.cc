#include "cli/calibrate.h"

#include <cstdio>
#include <sstream>

#include "cli/nonlinearity_json.h"
#include "cli/turntable_json.h"
#include "magcal/closed_form.h"

namespace magcal::cli {
namespace {

nlohmann::json ClosedFormJson(const ClosedFormResult& r) {
  nlohmann::json j;
  j["additive"] = ToJson(r.additive);
  j["multiplicative"] = ToJson(r.multiplicative);
  nlohmann::json sweeps = nlohmann::json::object();
  for (const SweepConstants& s : r.sweeps) {
    sweeps[ToString(s.sweep)] = {{"offset", ToJson(s.offset)},
                                 {"amplitude", ToJson(s.amplitude)},
                                 {"steps", s.steps},
                                 {"span_deg", s.span_deg}};
  }
  j["sweeps"] = sweeps;
  j["failure"] = r.IsSolutionUsable() ? nlohmann::json(nullptr) : nlohmann::json(r.message);
  return j;
}

void ClosedFormReport(const ClosedFormResult& r, std::ostream& out) {
  out << "Closed form, " << ToString(r.method)
      << (r.method == ClosedFormMethod::kLiteral
              ? " (eqs 6-11 as written; amplitude = RMS about the mean)\n"
              : " (least-squares sine fit per sweep; amplitude = A)\n");
  if (!r.IsSolutionUsable()) {
    out << "  failed: " << r.message << "\n";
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

}  // namespace

std::string FormatVector(const Eigen::Vector3d& v, const char* format) {
  std::string s;
  char buf[64];
  for (int j = 0; j < 3; ++j) {
    std::snprintf(buf, sizeof buf, format, v(j));
    s += buf;
  }
  return s;
}

nlohmann::json CalibrationJson(const Calibration& c) {
  return {{"matrix", ToJson(c.matrix)},
          {"offset", ToJson(c.offset)},
          {"bias", ToJson(c.Bias())}};
}

nlohmann::json ToJson(const Eigen::Vector3d& v) {
  return nlohmann::json::array({v(0), v(1), v(2)});
}

nlohmann::json ToJson(const Eigen::Matrix3d& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) {
    rows.push_back(nlohmann::json::array({m(i, 0), m(i, 1), m(i, 2)}));
  }
  return rows;
}

CalibrateOutput RunCalibrate(const Dataset& data,
                             const CalibrateOptions& options) {
  CalibrateOutput out;
  nlohmann::json& j = out.json;
  std::ostringstream report;
  nlohmann::json warnings = nlohmann::json::array();
  for (const std::string& w : data.warnings) warnings.push_back(w);

  report << "magcal calibrate: " << data.source << "\n"
         << "  " << ToString(data.kind) << " data, " << data.SampleCount()
         << " samples";
  if (data.kind == DataKind::kTurntable) {
    report << " in " << data.steps.size() << " steps, sweeps";
    for (Sweep k : data.SweepsPresent()) report << " " << ToString(k);
  }
  report << "\n\n";

  Calibration calibration;
  std::string method = "none";
  if (data.kind == DataKind::kTurntable) {
    const ClosedFormResult literal =
        ComputeClosedForm(data, ClosedFormMethod::kLiteral);
    const ClosedFormResult sine =
        ComputeClosedForm(data, ClosedFormMethod::kSineFit);
    j["closed_form"]["literal"] = ClosedFormJson(literal);
    j["closed_form"]["sine_fit"] = ClosedFormJson(sine);
    ClosedFormReport(literal, report);
    report << "\n";
    ClosedFormReport(sine, report);
    report << "\n";
    for (const std::string& w : literal.warnings) warnings.push_back("literal: " + w);
    for (const std::string& w : sine.warnings) warnings.push_back("sine_fit: " + w);
    if (options.method == "literal" && literal.IsSolutionUsable()) {
      calibration = literal.calibration;
      method = "literal";
    } else if (sine.IsSolutionUsable()) {
      calibration = sine.calibration;
      method = "sine_fit";
    } else {
      warnings.push_back("no closed-form calibration: " + sine.message);
    }
  } else if (options.method == "sine_fit" || options.method == "literal") {
    warnings.push_back(
        "free-rotation data: the closed form needs turntable sweeps");
  }
  RunFitEstimators(data, options, &j, report, &warnings, &calibration, &method);
  if (options.method == "turntable" || options.method == "all") {
    TurntableFitOptions t;
    t.field_magnitude = options.field_magnitude;
    t.reverse_angles = options.reverse_angles;
    Calibration known_angle;
    if (AddTurntableFit(data, t, &j, &warnings, report, &known_angle)) {
      calibration = known_angle;
      method = "turntable";
    }
  }
  j["calibration"] = CalibrationJson(calibration);
  j["calibration"]["method"] = method;
  std::ostringstream nonlinearity_report;  // issue 4: circles, sphere, noise
  AddNonlinearity(data, calibration, method, &j, &warnings, nonlinearity_report);
  j["warnings"] = warnings;
  if (method != "none") CalibrationReport(calibration, method, report);
  report << nonlinearity_report.str();
  if (!warnings.empty()) {
    report << "\nWarnings:\n";
    for (const auto& w : warnings) report << "  - " << w.get<std::string>() << "\n";
  }
  out.report = report.str();
  return out;
}

}  // namespace magcal::cli
