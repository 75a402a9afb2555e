// calibrate's current compensation: cli/commands/current_check.h.
#include "cli/commands/current_check.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "cli/io.h"
#include "cli/views/format.h"
#include "internal/text_format.h"
#include "magcal/ellipsoid_fit.h"
#include "magcal/units.h"

namespace magcal::cli {
namespace {

using internal::Format;

std::string Fixed(double v, int digits) { return Format("%.*f", digits, v); }
std::string General(double v) { return Format("%.4g", v); }

}  // namespace

CurrentRun CompensateCurrent(const std::string& choice, const Dataset& data,
                             const LogContents& log, const ModelField& model) {
  CurrentRun run;
  if (choice == "off") return run;
  const bool on = choice == "on";
  if (log.battery.empty()) {
    if (on) {
      throw CLI::ValidationError(
          "--current-compensation",
          data.source +
              " has no battery current (PX4 battery_status "
              "current_a, ArduPilot BAT Curr)");
    }
    return run;
  }
  if (data.kind != DataKind::kFreeRotation || data.samples.empty()) return run;
  std::vector<double> times;
  std::vector<Eigen::Vector3d> readings;
  times.reserve(data.samples.size());
  readings.reserve(data.samples.size());
  for (const Sample& s : data.samples) {
    times.push_back(s.t_s);
    readings.push_back(s.b);
  }
  CurrentFitOptions options;
  if (model.used) options.inclination_deg = model.earth.inclination_deg;
  // The battery's readings in time order (a log's are in file order).
  std::vector<BatteryReading> battery = log.battery;
  std::stable_sort(battery.begin(), battery.end(),
                   [](const BatteryReading& a, const BatteryReading& b) {
                     return a.t_s < b.t_s;
                   });
  const std::vector<double> current =
      CurrentAtSamples(times, battery, options.max_gap_s);
  // The start: the algebraic ellipsoid fit of the readings (with the
  // interference in them; the joint fit takes it out).
  std::vector<Eigen::Vector3d> known;
  for (std::size_t i = 0; i < readings.size(); ++i)
    if (std::isfinite(current[i])) known.push_back(readings[i]);
  run.fitted = true;
  const EllipsoidFitResult start = known.size() >= options.min_samples
                                       ? FitEllipsoid(known)
                                       : EllipsoidFitResult{};
  if (known.size() < options.min_samples) {
    // The estimator's own too_few_samples, with the current's statistics
    // (no start needed).
    run.fit =
        FitCurrentInterference(readings, current, Calibration{}, 1.0, options);
  } else if (!start.IsSolutionUsable()) {
    // The current's statistics from the estimator's own too_few_samples
    // (an impossible minimum), the status and reason of the start.
    CurrentFitOptions stats = options;
    stats.min_samples = readings.size() + 1;
    run.fit =
        FitCurrentInterference(readings, current, Calibration{}, 1.0, stats);
    run.fit.status = CurrentFitStatus::kUndetermined;
    run.fit.message =
        "no start for the current fit: the " + std::to_string(known.size()) +
        " readings with a current fit no ellipsoid (" + start.message + ")";
  } else {
    run.fit = FitCurrentInterference(readings, current, start.calibration,
                                     start.field_magnitude, options);
  }
  const bool determined = run.fit.status == CurrentFitStatus::kDetermined;
  // Auto applies k only where the current covers (nearly) every reading:
  // the readings without one would be left out.
  run.without_current = readings.size() - known.size();
  const bool covered = 10 * run.without_current <= readings.size();
  run.applied = determined && (on || (run.fit.significant && covered));
  run.failed = on && !determined;
  if (run.applied) {
    run.corrected = data;
    run.left_out = RemoveCurrentInterference(run.fit.per_amp, current,
                                             &run.corrected.samples);
    // The cells binned while reading hold the readings with the
    // interference: the fit bins the corrected samples itself.
    run.corrected.cells = DirectionCells{};
  }
  return run;
}

void AddCurrentCompensation(const CurrentRun& run, FieldUnits units,
                            CalibrateOutput* out) {
  if (!run.fitted) return;
  const CurrentFitResult& f = run.fit;
  const std::string per = std::string(ToString(units)) + "/A";
  nlohmann::json j = {{"status", ToString(f.status)},
                      {"applied", run.applied},
                      {"samples", f.samples}};
  if (f.samples > 0) {
    j["current_a"] = {{"mean", f.current_mean_a},
                      {"std", f.current_std_a},
                      {"min", f.current_min_a},
                      {"max", f.current_max_a}};
  }
  std::string line;
  if (f.status == CurrentFitStatus::kDetermined) {
    j["per_amp"] = ToJson(f.per_amp);
    j["per_amp_std"] = ToJson(f.standard_error);
    j["units"] = per;
    j["chi_square"] = f.chi_square;
    j["significant"] = f.significant;
    const double field = f.field > 0.0 ? f.field : 1.0;
    j["norm_rms_relative"] = {{"without", f.norm_rms_without / field},
                              {"with", f.norm_rms_with / field}};
    j["heading_error_deg"] = {{"without", f.heading_error_without_deg},
                              {"with", f.heading_error_with_deg},
                              {"horizontal_field_known", f.horizontal_known}};
    if (run.applied) {
      j["samples_without_current"] = run.left_out;
      // The calibration's offset is at zero current, o = o_c - k I_mean:
      // its standard errors beside k's, sqrt(SE(o)^2 + I_mean^2 SE(k)^2)
      // (the fit's hold k fixed; the centred current leaves o_c and k
      // nearly uncorrelated).
      const CalibrateResults& r = out->results;
      if (r.fit && r.fit->uncertainty.covariance_ok) {
        nlohmann::json s = nlohmann::json::array();
        for (int a = 0; a < 3; ++a) {
          const double so = r.fit->uncertainty.offset_std(a);
          const double sk = f.standard_error(a) * f.current_mean_a;
          s.push_back(std::sqrt(so * so + sk * sk));
        }
        j["offset_std_with_k"] = s;
      }
    }
    line = "current compensation: k = (" + General(f.per_amp(0)) + ", " +
           General(f.per_amp(1)) + ", " + General(f.per_amp(2)) + ") +- (" +
           General(f.standard_error(0)) + ", " + General(f.standard_error(1)) +
           ", " + General(f.standard_error(2)) + ") " + per + " over " +
           Fixed(f.current_min_a, 1) + "-" + Fixed(f.current_max_a, 1) +
           " A; norm spread " + General(100.0 * f.norm_rms_without / field) +
           " % without, " + General(100.0 * f.norm_rms_with / field) +
           " % with; heading error up to " +
           Fixed(f.heading_error_without_deg, 2) + " deg without, " +
           Fixed(f.heading_error_with_deg, 2) + " deg (1 sigma) with" +
           (f.horizontal_known ? "" : " (no inclination: F stands in for H)") +
           (run.applied ? "; applied" : "; not significant, not applied");
  } else {
    j["message"] = f.message;
    line = std::string("current compensation: ") + ToString(f.status) + ": " +
           f.message;
  }
  if (run.applied && run.left_out > 0) {
    line += "; " + std::to_string(run.left_out) +
            " readings without a current left out";
  }
  if (f.status == CurrentFitStatus::kDetermined && run.applied &&
      j.contains("offset_std_with_k")) {
    line +=
        " (the offset's standard errors above hold k fixed; with k's: "
        "offset_std_with_k)";
  }
  out->json["current_compensation"] = j;
  if (run.without_current > 0) {
    const std::vector<Warning> w = {
        {WarningCode::kSamplesDropped,
         std::to_string(run.without_current) + " of " +
             std::to_string(run.without_current + f.samples) +
             " readings have no battery current within " +
             Format("%g", CurrentFitOptions{}.max_gap_s) +
             " s (outside the battery's readings): " +
             (run.applied ? "left out of the calibration"
                          : "not in the current fit")}};
    AppendWarnings(w, &out->json);
  }
  if (!run.applied) {
    const std::string what =
        f.status != CurrentFitStatus::kDetermined
            ? std::string("the battery current's field is not determined (") +
                  ToString(f.status) + "): " + f.message
        : f.significant
            ? "the battery current covers too few of the readings to take "
              "its field out of them all: not compensated; "
              "--current-compensation on applies it and leaves those "
              "readings out"
            : "the battery current's field is not significant (chi-square " +
                  General(f.chi_square) +
                  " of 3 degrees of freedom, 16.27 at p = 0.001): not "
                  "compensated; --current-compensation on applies it";
    const std::vector<Warning> w = {
        {WarningCode::kCurrentNotCompensated, what}};
    AppendWarnings(w, &out->json);
  }
  InsertReportLine(line, &out->report);
}

void AddCurrentToExport(const CurrentRun& run, const LogContents& log,
                        ExportInput* in) {
  if (run.applied) {
    in->has_current_compensation = true;
    in->current_per_amp = run.fit.per_amp;
    return;
  }
  // A log whose firmware compensated while logging: the readings as read
  // are raw (PX4's sensor_mag before Correct; ArduPilot's MOX undone), so
  // their calibration replaces the stored coefficients with zeros rather
  // than leave them in force on top of it.
  const char* type = log.format == LogFormat::kULog        ? "CAL_MAG_COMP_TYP"
                     : log.format == LogFormat::kDataFlash ? "COMPASS_MOTCT"
                                                           : nullptr;
  if (type == nullptr) return;
  const double stored = LastParameter(log.parameters, type);
  if (std::isfinite(stored) && stored != 0.0) {
    // The stored type kept: with --instance N the other compasses' stored
    // coefficients stay of that type.
    in->has_current_compensation = true;
    in->current_per_amp = Eigen::Vector3d::Zero();
    in->current_compensation_type = static_cast<int>(std::lround(stored));
  }
}

}  // namespace magcal::cli
