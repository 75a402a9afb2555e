// The calibrate command's options and its run: read, Calibrate, render (JSON, text, report).
#include "cli/calibrate.h"

#include <chrono>
#include <cstdint>

#include "cli/views/json_view.h"
#include "cli/views/text_view.h"

namespace magcal::cli {
namespace {

// An option whose text names a value of an enum: checked and converted by
// `from_string` (the enum's FromString), `names` listed in the help.
template <typename Enum, typename Text>
CLI::Option* AddEnumOption(CLI::App* cmd, const std::string& name, Enum* value,
                           bool (*from_string)(Text, Enum*),
                           const std::string& names, const std::string& help) {
  CLI::Validator check(
      [from_string, names](std::string& text) {
        Enum e;
        return from_string(text.c_str(), &e)
                   ? std::string()
                   : "'" + text + "' is not one of " + names;
      },
      names);
  return cmd
      ->add_option_function<std::string>(
          name,
          [value, from_string](const std::string& text) {
            from_string(text.c_str(), value);
          },
          help)
      ->check(check)
      ->option_text(names);
}

bool MethodFromString(const char* text, CalibrationMethod* method) {
  return CalibrationMethodFromString(text, method);
}

}  // namespace

CalibrateOutput RunCalibrate(const Dataset& data,
                             const CalibrateOptions& options,
                             bool text_report) {
  using Clock = std::chrono::steady_clock;
  CalibrateOutput out;
  out.results = Calibrate(data, options);
  const Clock::time_point start = Clock::now();
  out.json = ToJson(out.results);
  const Clock::time_point json_done = Clock::now();
  out.results.timings.emplace_back(
      "json", std::chrono::duration<double>(json_done - start).count());
  if (text_report) {
    out.report = TextReport(data, out.results);
    out.results.timings.emplace_back(
        "text", std::chrono::duration<double>(Clock::now() - json_done).count());
  }
  return out;
}

void AddCalibrateOptions(CLI::App* cmd, CalibrateOptions* options, bool* imu,
                         bool* planar) {
  const std::string help =
      "Estimator for 'calibration': sine_fit, literal (closed "
      "forms, turntable data), ellipsoid (algebraic), fit "
      "(nonlinear least squares under |B| = F), turntable (the "
      "known-angle fit: all 12 parameters, misalignment included), "
      "all (default: fit)";
  if (imu == nullptr) {
    AddEnumOption(cmd, "--method", &options->method, MethodFromString,
                  "sine_fit|literal|ellipsoid|fit|turntable|all", help);
  } else {
    const std::string names =
        "sine_fit|literal|ellipsoid|fit|turntable|all|imu";
    CLI::Validator check(
        [names](std::string& text) {
          CalibrationMethod m;
          return text == "imu" || MethodFromString(text.c_str(), &m)
                     ? std::string()
                     : "'" + text + "' is not one of " + names;
        },
        names);
    cmd->add_option_function<std::string>(
           "--method",
           [options, imu](const std::string& text) {
             *imu = text == "imu";
             if (!*imu) MethodFromString(text.c_str(), &options->method);
           },
           help +
               "; imu: the magnetometer with its accelerometer (one row a "
               "static pose, --accel-columns), into the body frame")
        ->check(check)
        ->option_text(names);
  }
  AddEnumOption(cmd, "--gauge", &options->gauge, GaugeFromString,
                "triangular|symmetric",
                "Form of M: triangular (upper, default) or symmetric "
                "(as MATLAB magcal, PX4, Magneto)");
  cmd->add_option("--field", options->field_magnitude,
                  "Local field magnitude F in output units; omitted: F = 1 "
                  "(relative)")
      ->check(CLI::PositiveNumber);
  AddEnumOption(cmd, "--robust", &options->robust, RobustLossFromString,
                "none|huber|cauchy",
                "Robust loss against disturbances: none, huber, cauchy");
  AddEnumOption(cmd, "--bias-correction", &options->fit.bias_correction,
                BiasCorrectionFromString, "auto|analytic|bootstrap|none",
                "The fit's second-order noise bias: auto (remove it where the "
                "noise makes it matter, by the analytic correction), analytic "
                "(always), bootstrap (always, by 32 refits of simulated data), "
                "none");
  const std::string model_help =
      "The norm fit's model: full (M with its cross-axis terms, "
      "default), diagonal (a scale per axis), sphere (one scale), "
      "offset_only (M = I; needs --field); where the data do not "
      "determine it, the largest smaller one they do";
  if (planar == nullptr) {
    AddEnumOption(cmd, "--model", &options->fit.model, FitModelFromString,
                  "full|diagonal|sphere|offset_only", model_help);
  } else {
    const std::string names = "full|diagonal|sphere|offset_only|planar";
    CLI::Validator check(
        [names](std::string& text) {
          FitModel m;
          return text == "planar" || FitModelFromString(text, &m)
                     ? std::string()
                     : "'" + text + "' is not one of " + names;
        },
        names);
    cmd->add_option_function<std::string>(
           "--model",
           [options, planar](const std::string& text) {
             *planar = text == "planar";
             if (!*planar) FitModelFromString(text, &options->fit.model);
           },
           model_help +
               "; planar: a 2-D calibration in the plane of rotation of a "
               "vehicle that turns about one axis only, valid for that "
               "attitude (docs/cli.md)")
        ->check(check)
        ->option_text(names);
  }
  cmd->add_flag("--no-fallback", [options](std::int64_t) { options->fit.fallback = false; },
                "Fit the --model only: no smaller model where the data do not "
                "determine it");
  cmd->add_flag("--keep-outliers",
                [options](std::int64_t) { options->screen_outliers = false; },
                "Keep every point: no gross outlier (a saturated or dropped reading, "
                "a wrong label or angle) is found and left out (docs/MATH.md "
                "section 2.9)");
  AddEnumOption(cmd, "--weighting", &options->step_weighting,
                StepWeightingFromString, "auto|pooled|per_step",
                "Weights of the turntable step means in both fits: auto "
                "(the within-step noise pooled over the test, divided by "
                "each step's count, unless a channel's noise differs "
                "between steps by Bartlett's test; default), pooled "
                "(always), per_step (each step's own standard error)");
  AddEnumOption(cmd, "--bin", &options->fit.binning, BinningFromString, "auto|on|off",
                "Free rotation: fit direction cells (cell means, weighted by "
                "count) instead of every sample: auto (above 262,144 samples, "
                "default; the file is binned while read and keeps an evenly "
                "decimated series of 262,144 samples), on, off (every sample "
                "kept and fitted, memory growing with the rows)");
  cmd->add_flag("--reverse-angles", options->turntable.reverse_angles,
                "The table turns the other way round (angles -> -angles) for "
                "the known-angle fit");
}

}  // namespace magcal::cli
