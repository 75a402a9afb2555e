#include "cli/nonlinearity_json.h"

#include <cmath>
#include <cstdio>

#include "cli/calibrate.h"

namespace magcal::cli {
namespace {

nlohmann::json Number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

nlohmann::json Numbers(const Eigen::Vector3d& v) {
  return nlohmann::json::array({Number(v(0)), Number(v(1)), Number(v(2))});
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

std::string Fmt(const char* format, double v) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

}  // namespace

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
                  Fmt("%.1f", s.angle_deg_at_max).c_str(), s.rms_deviation,
                  Fmt("%.4g", s.noise_floor).c_str());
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

void AddNonlinearity(const Dataset& data, const Calibration& calibration,
                     const std::string& method, nlohmann::json* json,
                     nlohmann::json* warnings, std::ostream& report) {
  const NoiseEstimate noise = EstimateStepNoise(data);
  (*json)["noise"] = NoiseJson(noise);
  if (method == "none") {
    (*json)["nonlinearity"] = nullptr;
  } else {
    const NonlinearityResult r = AnalyzeNonlinearity(data, calibration);
    (*json)["nonlinearity"] = NonlinearityJson(r);
    (*json)["nonlinearity"]["calibration"] = method;
    report << "\n";
    NonlinearityReport(r, method, report);
    for (const std::string& w : r.warnings)
      warnings->push_back("nonlinearity: " + w);
  }
  if (noise.valid()) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "Noise per sample (pooled within-step scatter, %ld dof): "
                  "%.4g %.4g %.4g\n",
                  noise.degrees_of_freedom, noise.per_channel(0),
                  noise.per_channel(1), noise.per_channel(2));
    report << "\n" << buf;
  }
}

}  // namespace magcal::cli
