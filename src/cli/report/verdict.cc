// The report's verdict: the evidence for it (the calibrated norm against
// the noise, the nonlinearity, the coverage, the offset's standard errors,
// the observability), the failures and warnings with what to do about
// them, and the verdict section of the page.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "cli/report/report_parts.h"

namespace magcal::cli::internal {

const char* MethodInWords(CalibrationMethod m) {
  switch (m) {
    case CalibrationMethod::kFit:
      return "the norm fit (least squares of |M (b - o)| = F)";
    case CalibrationMethod::kSineFit:
      return "the paper's closed form with a sine fit per sweep";
    case CalibrationMethod::kLiteral:
      return "the paper's closed form, eqs 6-11 as written";
    case CalibrationMethod::kEllipsoid:
      return "the algebraic ellipsoid fit";
    case CalibrationMethod::kTurntable:
      return "the known-angle turntable fit";
    case CalibrationMethod::kAll:
      break;
  }
  return "?";
}

namespace {

// An estimator's failure as the report shows it: where ("closed_form.
// sine_fit"), why, and its status's stable name.
struct Failure {
  std::string text;    // "path: reason"
  std::string status;  // e.g. "no_convergence"
};

// Failure reasons anywhere in the result: keys named "failure" that are not
// null. Their status is the "status" beside them, or the failure itself
// where it is the status's name (the norm and ellipsoid fits).
void CollectFailures(const nlohmann::json& v, const std::string& path,
                     std::vector<Failure>* out) {
  if (!v.is_object()) return;
  for (const auto& [key, value] : v.items()) {
    const std::string p = path.empty() ? key : path + "." + key;
    if (key == "failure" && value.is_string()) {
      const auto status = v.find("status");
      out->push_back({p + ": " + value.get<std::string>(),
                      status != v.end() && status->is_string()
                          ? status->get<std::string>()
                          : value.get<std::string>()});
    } else {
      CollectFailures(value, p, out);
    }
  }
}

// What to do about a failed estimator, by its status.
std::string Advice(const std::string& status) {
  const std::pair<const char*, const char*> advice[] = {
      {"too_few_points", "record more orientations (steps or samples)"},
      {"single_sweep", "record turns about a second and a third axis"},
      {"coplanar", "the data lie in one plane: turn the sensor about other axes too"},
      {"start_failed", "check the data for outliers or a sensor that saturates"},
      {"not_positive_definite",
       "the data do not determine an ellipsoid: cover more directions"},
      {"no_convergence", "check for outliers; try --robust huber"},
      {"too_few_sweeps", "the known-angle fit needs at least two sweeps with angles"},
      {"angles_reversed", "the table turns the other way: rerun with --reverse-angles"},
      {"large_residuals",
       "the residuals exceed the noise: check the angles and the fixture"},
  };
  for (const auto& [key, what] : advice) {
    if (status == key) return what;
  }
  return "";
}

// What to do about a warning, by its code. An estimator's failure has its
// advice on its own line (Advice).
std::string WarningAdvice(WarningCode code) {
  using W = WarningCode;
  const std::pair<W, const char*> advice[] = {
      {W::kCoverageGap,
       "turn the sensor towards the white areas of the coverage map and "
       "record again"},
      {W::kMixedRecording,
       "calibrate the still positions alone (--static-detect) or the "
       "motion alone"},
      {W::kNoiseUnknown,
       "record several samples in each orientation (turntable "
       "steps, or still positions with --static-detect), so that the "
       "noise floors can be computed"},
      {W::kModelFallback,
       "cover more directions (see the coverage map): the model asked "
       "for needs them"},
  };
  for (const auto& [key, what] : advice) {
    if (code == key) return what;
  }
  return "";
}

enum class Level { kGood, kCheck, kFail };

struct Finding {
  Level level;
  std::string text;  // HTML
};

// The calibrated norm against F and against the noise, where there are
// points; *noise_known false where no noise apart from the fit is known.
void AddNormFinding(const Dataset& data, const CalibrateResults& results,
                    const AxisUnits& units, double limit, bool* noise_known,
                    std::vector<Finding>* out) {
  if (!results.norm_check || results.norm_check->points == 0) return;
  const NormCheck& n = *results.norm_check;
  const double F = results.calibration->field_magnitude;
  const double rms = n.rms;
  const double noise = n.noise;
  const std::string noise_source =
      n.noise_from_static_record ? "the static record's white noise alone" : "noise alone";
  std::string t = "Calibrated norm: |M (b - o)| - F has RMS " + Brief(rms) + " " +
                  units.cal + " (" + Brief(100.0 * rms / F) + " % of F), max " +
                  Brief(n.max) + " over " + std::to_string(n.points) +
                  (data.kind == DataKind::kTurntable ? " steps" : " samples");
  Level level = Level::kGood;
  if (std::isfinite(noise) && noise > 0.0) {
    const double ratio = rms / noise;
    t += "; " + noise_source + " gives " + Brief(noise) + " (ratio " + Brief(ratio) +
         ")";
    if (ratio > limit) {
      level = Level::kCheck;
      t += ": more than the noise explains (nonlinearity, interference, the "
           "sensor moving within steps, or a noise record from elsewhere)";
    } else {
      t += ": consistent with the noise";
    }
  } else {
    // No noise apart from the fit: the residuals are the noise's estimate,
    // which says nothing against the calibration.
    *noise_known = false;
    t += "; the per-sample noise is not measured apart from the fit (free rotation "
         "without repeated samples), so this RMS is itself its estimate: give a "
         "static record of the sensor with --static to compare it with an "
         "independent one";
  }
  out->push_back({level, Html(t) + "."});
}

// Each sweep's largest deviation from its circle against the noise floor.
void AddNonlinearityFindings(const NonlinearityResult& nonlinearity,
                             const AxisUnits& units, double limit,
                             std::vector<Finding>* out) {
  for (const SweepNonlinearity& s : nonlinearity.sweeps) {
    const ShapeDeviation& c = s.circle;
    if (!c.IsSolutionUsable()) continue;
    std::string t = std::string("Sweep ") + ToString(s.sweep) +
                    " nonlinearity: max deviation from the circle " +
                    Brief(c.max_deviation) + " " + units.cal + " (" +
                    Brief(c.max_deviation_percent) + " % of R)";
    if (std::isfinite(c.angle_deg_at_max)) t += " at " + Brief(c.angle_deg_at_max) + " deg";
    Level level = Level::kGood;
    if (std::isfinite(c.noise_floor) && c.noise_floor > 0.0) {
      const double ratio = c.max_deviation / c.noise_floor;
      t += ", noise floor " + Brief(c.noise_floor);
      if (ratio > 1.0) {
        level = ratio > limit ? Level::kCheck : Level::kGood;
        t += " (" + Brief(ratio) + " times: " +
             (ratio > limit ? "a deviation the linear model does not remove"
                            : "at the noise") +
             ")";
      } else {
        t += " (within it)";
      }
    }
    out->push_back({level, Html(t) + "."});
  }
}

// The sweeps of turntable data, else the sphere coverage where analyzed.
void AddCoverageFinding(const Dataset& data, const CalibrateResults& results,
                        std::vector<Finding>* out) {
  if (data.kind == DataKind::kTurntable) {
    std::string t = "Coverage: sweeps";
    for (Sweep k : data.SweepsPresent()) {
      const std::vector<Step> steps = data.StepsOf(k);
      double lo = 1e300, hi = -1e300;
      for (const Step& s : steps) {
        lo = std::min(lo, s.angle_deg);
        hi = std::max(hi, s.angle_deg);
      }
      t += std::string(" ") + ToString(k) + " (" + std::to_string(steps.size()) +
           " steps over " + Brief(hi - lo) + " deg)";
    }
    const bool all3 = data.SweepsPresent().size() == 3;
    out->push_back({all3 ? Level::kGood : Level::kCheck,
                    Html(t + (all3 ? "" : ": turns about all three axes determine the "
                                          "whole matrix")) + "."});
  } else if (results.coverage && results.coverage->analyzed) {
    const SphereCoverage& c = *results.coverage;
    std::string t = "Coverage: " + Brief(100.0 * c.cell_fraction) + " % of " +
                    std::to_string(c.cell_counts.size()) +
                    " equal-area cells of the sphere hold samples (the coverage map "
                    "below uses finer cells)";
    if (!c.hints.empty()) t += "; " + c.Summary();
    out->push_back({c.hints.empty() ? Level::kGood : Level::kCheck, Html(t) + "."});
  }
}

// The offset's standard errors from the chosen estimator.
Finding OffsetErrorFinding(const CalibrateResults& results, const AxisUnits& units) {
  const ChosenCalibration& chosen = *results.calibration;
  const Eigen::Vector3d* se = nullptr;
  if (chosen.method == CalibrationMethod::kFit && results.fit &&
      results.fit->uncertainty.covariance_ok) {
    se = &results.fit->uncertainty.offset_std;
  } else if (chosen.method == CalibrationMethod::kTurntable &&
             results.turntable) {
    se = &results.turntable->uncertainty.offset_std;
  }
  if (se != nullptr && se->allFinite()) {
    return {Level::kGood, Html("Offset standard errors: " + Brief((*se)(0)) + ", " +
                               Brief((*se)(1)) + ", " + Brief((*se)(2)) + " " +
                               units.raw + " (x, y, z).")};
  }
  return {Level::kGood,
          Html(std::string("Offset standard errors: none from ") +
               MethodInWords(chosen.method) + " (--method fit or turntable gives them).")};
}

// Observability: the norm fit's design against a full sphere's, and the
// model it fell back to.
void AddObservabilityFindings(const FitResult& f, std::vector<Finding>* out) {
  if (std::isfinite(f.summary.design_std_ratio) &&
      f.summary.design_std_ratio > f.summary.max_design_std_ratio) {
    out->push_back(
        {Level::kCheck,
         Html("Observability: the offset's standard error is " +
              Brief(f.summary.design_std_ratio) +
              " times what as many points over the whole sphere would give: "
              "cover more directions.")});
  }
  if (!f.model_reason.empty()) {
    out->push_back({Level::kCheck,
                    Html(std::string("Observability: the norm fit used the ") +
                         ToString(f.model) + " model: " + f.model_reason + ".")});
  }
}

// The evidence of the verdict: each with its level; *noise_known false
// where no noise apart from the fit's residuals is known (free rotation
// without a static record).
std::vector<Finding> Evidence(const Dataset& data,
                              const CalibrateResults& results,
                              const Calibration& cal, const AxisUnits& units,
                              const VerdictLimits& limits, bool* noise_known) {
  std::vector<Finding> out;
  *noise_known = true;
  if (!results.calibration) return out;
  AddNormFinding(data, results, units, limits.norm_to_noise, noise_known, &out);
  if (results.nonlinearity) {
    AddNonlinearityFindings(*results.nonlinearity, units,
                            limits.nonlinearity_to_floor, &out);
  }
  // Coverage.
  AddCoverageFinding(data, results, &out);
  out.push_back(OffsetErrorFinding(results, units));
  if (results.fit) AddObservabilityFindings(*results.fit, &out);
  return out;
}

// The verdict's level: a failure without a calibration, else a check
// where a finding or a warning asks for one.
Level VerdictLevel(const CalibrateResults& results, const std::vector<Finding>& evidence) {
  Level level = !results.calibration ? Level::kFail : Level::kGood;
  for (const Finding& f : evidence) {
    if (f.level == Level::kCheck && level == Level::kGood) level = Level::kCheck;
  }
  if (level == Level::kGood && !results.warnings.empty()) level = Level::kCheck;
  return level;
}

// The verdict in words.
const char* VerdictTitle(Level level, bool noise_known) {
  if (level == Level::kFail) {
    return "Verdict: no calibration";
  } else if (level == Level::kCheck) {
    return "Verdict: calibrated, with points to check";
  } else if (noise_known) {
    return "Verdict: good calibration, consistent with the noise";
  }
  return "Verdict: good calibration (the noise estimated from its residuals)";
}

// Failures and warnings first, in words, with what to do.
void WriteAlerts(const CalibrateResults& results,
                 const std::vector<Failure>& failures, std::ostream& h) {
  if (!results.calibration || !failures.empty() || !results.warnings.empty()) {
    h << "<ul class='alerts'>";
    if (!results.calibration) {
      h << "<li class='fail'>No estimator gave a usable calibration: "
        << Html(results.no_calibration_reason) << "</li>";
    }
    for (const Failure& f : failures) {
      const std::string todo = Advice(f.status);
      h << "<li class='" << (results.calibration ? "check" : "fail")
        << "'>Failed: " << Html(f.text)
        << (todo.empty()
                ? ""
                : " <span class='todo'>What to do: " + Html(todo) + ".</span>")
        << "</li>";
    }
    constexpr std::size_t kShown = 4;
    for (std::size_t i = 0; i < results.warnings.size() && i < kShown; ++i) {
      const std::string todo = WarningAdvice(results.warnings[i].code);
      h << "<li class='check'>Warning: " << Html(results.warnings[i].message)
        << (todo.empty()
                ? ""
                : " <span class='todo'>What to do: " + Html(todo) + ".</span>")
        << "</li>";
    }
    if (results.warnings.size() > kShown) {
      h << "<li class='check'><details><summary>" << results.warnings.size() - kShown
        << " more warnings</summary><ul>";
      for (std::size_t i = kShown; i < results.warnings.size(); ++i) {
        h << "<li>" << Html(results.warnings[i].message) << "</li>";
      }
      h << "</ul></details></li>";
    }
    h << "</ul>\n";
  }
}

}  // namespace

void VerdictSection(const Dataset& data, const CalibrateResults& results,
                    const nlohmann::json& result, const Calibration& cal,
                    const AxisUnits& units, const VerdictLimits& limits,
                    std::ostream& h) {
  bool noise_known = true;
  std::vector<Finding> evidence =
      Evidence(data, results, cal, units, limits, &noise_known);
  std::vector<Failure> failures;
  CollectFailures(result, "", &failures);
  const Level level = VerdictLevel(results, evidence);
  const char* cls = level == Level::kGood ? "good" : level == Level::kCheck ? "check" : "fail";
  h << "<section id='verdict' class='verdict " << cls << "'>\n<h2>";
  h << VerdictTitle(level, noise_known);
  h << "</h2>\n";
  WriteAlerts(results, failures, h);
  if (!evidence.empty()) {
    h << "<h2>Evidence</h2><ul class='evidence'>";
    for (const Finding& f : evidence) {
      h << "<li class='" << (f.level == Level::kGood ? "good" : "check") << "'>"
        << f.text << "</li>";
    }
    h << "</ul>\n";
  }
  h << "</section>\n";
}

}  // namespace magcal::cli::internal
