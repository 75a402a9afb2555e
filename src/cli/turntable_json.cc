#include "cli/turntable_json.h"

#include <cmath>
#include <cstdio>
#include <string>

#include "cli/calibrate.h"

namespace magcal::cli {
namespace {

// NaN -> null (JSON has no NaN).
nlohmann::json Number(double x) {
  return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr);
}
nlohmann::json Vector(const Eigen::Vector3d& v) {
  return nlohmann::json::array({Number(v(0)), Number(v(1)), Number(v(2))});
}
// {x, y, z}, present sweeps only (NaN marks an absent sweep).
nlohmann::json PerSweep(const Eigen::Vector3d& v) {
  nlohmann::json j = nlohmann::json::object();
  for (Sweep k : kAllSweeps) {
    if (std::isfinite(v(SweepIndex(k)))) j[ToString(k)] = v(SweepIndex(k));
  }
  return j;
}

std::string Row(const Eigen::Vector3d& v, const char* format = "%12.6g") {
  return FormatVector(v, format);
}

}  // namespace

nlohmann::json TurntableJson(const TurntableFitResult& r) {
  const TurntableFitSummary& s = r.summary;
  nlohmann::json j;
  // The JSON spelling of success is "converged".
  j["status"] = s.IsSolutionUsable() ? "converged" : ToString(s.status);
  j["failure"] =
      s.IsSolutionUsable() ? nlohmann::json(nullptr) : nlohmann::json(s.message);
  j["matrix"] = ToJson(r.calibration.matrix);
  j["sensor_matrix"] = ToJson(r.sensor_matrix);
  j["offset"] = ToJson(r.offset);
  j["bias"] = ToJson(r.calibration.Bias());
  j["offset_std"] = ToJson(r.offset_std);
  j["sensitivity"] = ToJson(r.gauge_free.sensitivity);
  j["sensitivity_std"] = ToJson(r.sensitivity_std);
  j["misalignment_deg"] = Vector(r.misalignment_deg);
  j["misalignment_std_deg"] = ToJson(r.misalignment_std_deg);
  j["field_magnitude"] = r.field_magnitude;
  j["field_elevation_deg"] = r.field_elevation_deg;
  j["field_elevation_std_deg"] = r.field_elevation_std_deg;
  j["angle_zero_deg"] = PerSweep(r.angle_zero_deg);
  j["residual_rms_per_sweep"] = PerSweep(r.residual_rms);
  j["step_noise_per_sweep"] = PerSweep(r.step_noise);
  j["reduced_chi2"] = Number(s.reduced_chi_square);
  j["iterations"] = s.iterations;
  return j;
}

void TurntableReport(const TurntableFitResult& r, std::ostream& out) {
  const TurntableFitSummary& s = r.summary;
  out << "Known-angle turntable fit (b = W R_k(-theta) C_k f + o; MATH.md "
         "sections 2 and 4)\n";
  out << "  " << s.BriefReport() << "\n";
  if (s.status == TurntableFitStatus::kNotRun ||
      s.status == TurntableFitStatus::kTooFewSweeps ||
      s.status == TurntableFitStatus::kStartFailed) {
    return;
  }
  for (int i = 0; i < 3; ++i) {
    out << (i == 0 ? "  W  " : "     ")
        << Row(r.sensor_matrix.row(i).transpose()) << "\n";
  }
  out << "  o  " << Row(r.offset) << "   +- " << Row(r.offset_std, "%10.3g")
      << "\n";
  out << "  sensitivity      " << Row(r.gauge_free.sensitivity) << "   +- "
      << Row(r.sensitivity_std, "%10.3g") << "\n";
  out << "  misalignment deg " << Row(r.misalignment_deg) << "   +- "
      << Row(r.misalignment_std_deg, "%10.3g") << "\n";
  out << "  field elevation from the turning plane " << r.field_elevation_deg
      << " deg +- " << r.field_elevation_std_deg << " (field magnitude "
      << r.field_magnitude << ")\n";
  out << "  sweep  angle zero deg  residual RMS  step noise\n";
  for (Sweep k : kAllSweeps) {
    const int i = SweepIndex(k);
    if (!std::isfinite(r.residual_rms(i))) continue;
    char buf[128];
    std::snprintf(buf, sizeof buf, "  %s     %12.6g  %12.4g  %10.4g\n",
                  ToString(k), r.angle_zero_deg(i), r.residual_rms(i),
                  r.step_noise(i));
    out << buf;
  }
}

bool AddTurntableFit(const Dataset& data, const TurntableFitOptions& options,
                     nlohmann::json* json, nlohmann::json* warnings,
                     std::ostream& report, Calibration* calibration) {
  if (data.kind != DataKind::kTurntable) {
    (*json)["turntable"] = {
        {"status", "not_run"},
        {"failure",
         "the known-angle fit needs turntable data (sweep and angle columns)"}};
    warnings->push_back(
        "turntable: the known-angle fit needs turntable data (sweep and angle "
        "columns)");
    return false;
  }
  const TurntableFitResult r = FitTurntable(data, options);
  (*json)["turntable"] = TurntableJson(r);
  TurntableReport(r, report);
  report << "\n";
  for (const std::string& w : r.summary.warnings)
    warnings->push_back("turntable: " + w);
  if (!r.summary.IsSolutionUsable()) {
    warnings->push_back("turntable: " + r.summary.message);
    return false;
  }
  *calibration = r.calibration;
  return true;
}

}  // namespace magcal::cli
