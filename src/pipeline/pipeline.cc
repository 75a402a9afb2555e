// The calibrate pipeline (pipeline.h): the estimators, the choice, the diagnostics.
#include "magcal/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>
#include <utility>

#include "internal/enum_table.h"
#include "diagnostics/outliers.h"
#include "internal/text_format.h"
#include "pipeline/norm_check.h"

namespace magcal {
namespace {

constexpr const char* kNeedsTurntableData =
    "the known-angle fit needs turntable data (sweep and angle columns)";

FitOptions MakeFitOptions(const CalibrateOptions& options) {
  FitOptions o = options.fit;
  o.gauge = options.gauge;
  o.field_magnitude = options.field_magnitude;
  o.loss = options.robust;
  o.step_weighting = options.step_weighting;
  if (options.progress) {
    const auto progress = options.progress;
    o.bootstrap_progress = [progress](int done, int total) {
      progress("bootstrap", done, total);
    };
  }
  // Every core for the bootstrap's refits (and Ceres' blocks with a loss).
  o.num_threads =
      options.num_threads > 0
          ? options.num_threads
          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return o;
}

EllipsoidFitOptions MakeEllipsoidFitOptions(const CalibrateOptions& options) {
  EllipsoidFitOptions o;
  o.gauge = options.gauge;
  o.field_magnitude = options.field_magnitude;
  return o;
}

// The choice as it is made: each success replaces the calibration, each
// failure is remembered for the reason when none is left.
class Choice {
 public:
  void Choose(const Calibration& c, CalibrationMethod method,
              std::string reason) {
    chosen_ = ChosenCalibration{c, method, std::move(reason)};
  }
  void Failed(const std::string& why) {
    failures_.push_back(why);
    if (chosen_) chosen_->reason += "; " + why;
  }
  const std::optional<ChosenCalibration>& chosen() const { return chosen_; }
  std::string Reason() const {
    std::string s;
    for (const std::string& f : failures_) s += (s.empty() ? "" : "; ") + f;
    return s.empty() ? "no estimator ran" : s;
  }

 private:
  std::optional<ChosenCalibration> chosen_;
  std::vector<std::string> failures_;
};

// A failure that is both a warning and a reason in the choice.
void Failed(const std::string& why, CalibrateResults* r, Choice* choice,
            WarningCode code = WarningCode::kEstimatorFailed) {
  r->warnings.push_back({code, why});
  choice->Failed(why);
}

// Each of `from`'s warnings into *to, its message prefixed by its source.
void AddWarnings(const std::string& source, const std::vector<Warning>& from,
                 std::vector<Warning>* to) {
  for (const Warning& w : from) to->push_back({w.code, source + w.message});
}

// The closed forms of turntable data, and the choice among them.
void RunClosedForms(const Dataset& data, const CalibrateOptions& options,
                    CalibrateResults* r, Choice* choice) {
  using M = CalibrationMethod;
  const M m = options.method;
  if (data.kind != DataKind::kTurntable) {
    if (m == M::kSineFit || m == M::kLiteral) {
      Failed("free-rotation data: the closed form needs turntable sweeps", r,
             choice, WarningCode::kMethodNotApplicable);
    }
    return;
  }
  ClosedFormOptions o;
  o.field_magnitude = options.field_magnitude;
  r->literal = ComputeClosedForm(data, ClosedFormMethod::kLiteral, o);
  r->sine_fit = ComputeClosedForm(data, ClosedFormMethod::kSineFit, o);
  AddWarnings("literal: ", r->literal->warnings, &r->warnings);
  AddWarnings("sine_fit: ", r->sine_fit->warnings, &r->warnings);
  for (const std::string& w : r->sine_fit->assumption_warnings) {
    r->warnings.push_back(
        {WarningCode::kClosedFormAssumptions, "sine_fit: " + w});
  }
  if (m == M::kLiteral && r->literal->IsSolutionUsable()) {
    choice->Choose(r->literal->calibration, M::kLiteral,
                   "method literal: the closed form of eqs 6-11 as written");
  } else if (r->sine_fit->IsSolutionUsable()) {
    choice->Choose(r->sine_fit->calibration, M::kSineFit,
                   m == M::kLiteral
                       ? "the closed form with sine fits, as the literal one "
                         "failed: " + r->literal->message
                       : "the closed form with sine fits of the turntable sweeps");
  } else if (r->sine_fit->status == ClosedFormStatus::kWeak) {
    Failed("no closed-form calibration: " + r->sine_fit->message, r, choice);
  } else if (r->sine_fit->status == ClosedFormStatus::kAssumptionsViolated) {
    Failed("no closed-form calibration: its assumptions fail (the sine_fit "
           "warnings say which and by how much)",
           r, choice);
  } else {
    Failed("no closed-form calibration: " + r->sine_fit->message, r, choice);
  }
}

// The algebraic ellipsoid fit (methods ellipsoid and all), the calibration
// with method ellipsoid.
void RunEllipsoidFit(const Dataset& data, const CalibrateOptions& options,
                     CalibrateResults* r, Choice* choice) {
  using M = CalibrationMethod;
  const M m = options.method;
  if (m != M::kEllipsoid && m != M::kAll) return;
  r->ellipsoid = FitEllipsoid(data, MakeEllipsoidFitOptions(options));
  if (m != M::kEllipsoid) return;
  if (r->ellipsoid->IsSolutionUsable()) {
    choice->Choose(r->ellipsoid->calibration, M::kEllipsoid, "method ellipsoid");
  } else {
    Failed("ellipsoid fit failed (" + std::string(ToString(r->ellipsoid->status)) +
               "): " + r->ellipsoid->message,
           r, choice);
  }
}

// The norm fit (methods fit, turntable and all).
void RunNormFit(const Dataset& data, const CalibrateOptions& options,
                CalibrateResults* r, Choice* choice) {
  using M = CalibrationMethod;
  const M m = options.method;
  if (m != M::kFit && m != M::kAll && m != M::kTurntable) return;
  r->fit = FitCalibration(data, MakeFitOptions(options));
  const FitResult& f = *r->fit;
  AddWarnings("fit: ", f.summary.warnings, &r->warnings);
  if (f.IsSolutionUsable()) {
    // A smaller model than asked for says so in the reason (its warning,
    // among f.warnings, says why).
    const std::string model =
        f.model == options.fit.model ? ""
                                     : std::string(", its ") + ToString(f.model) +
                                           " model (the data do not determine the " +
                                           ToString(options.fit.model) + " one)";
    choice->Choose(f.calibration, M::kFit,
                   (m == M::kFit ? "method fit"
                                 : std::string("the norm fit (method ") + ToString(m) +
                                       "), before the known-angle fit") +
                       model);
    return;
  }
  const std::string why = "fit failed (" + std::string(ToString(f.summary.status)) +
                          "): " + f.summary.message;
  r->warnings.push_back(
      {WarningCode::kEstimatorFailed,
       why + (choice->chosen()
                  ? "; the calibration is the " +
                        std::string(ToString(choice->chosen()->method)) + " one"
                  : std::string("; no calibration"))});
  choice->Failed(why);
}

// The known-angle fit (methods turntable and all; turntable data only).
void RunKnownAngleFit(const Dataset& data, const CalibrateOptions& options,
                      CalibrateResults* r, Choice* choice) {
  using M = CalibrationMethod;
  const M m = options.method;
  if (m != M::kTurntable && m != M::kAll) return;
  if (data.kind != DataKind::kTurntable) {
    TurntableFitResult t;
    t.summary.status = TurntableFitStatus::kNotRun;
    t.summary.message = kNeedsTurntableData;
    r->turntable = std::move(t);
    Failed(std::string("turntable: ") + kNeedsTurntableData, r, choice,
           WarningCode::kMethodNotApplicable);
    return;
  }
  TurntableFitOptions t = options.turntable;
  t.field_magnitude = options.field_magnitude;
  t.step_weighting = options.step_weighting;
  t.loss = options.robust;
  r->turntable = FitTurntable(data, t);
  const TurntableFitSummary& s = r->turntable->summary;
  AddWarnings("turntable: ", s.warnings, &r->warnings);
  if (s.IsSolutionUsable()) {
    choice->Choose(r->turntable->calibration, M::kTurntable,
                   std::string("method ") + ToString(m) + ": the known-angle fit converged");
  } else {
    Failed("turntable: " + s.message, r, choice);
  }
}

// The diagnostics: the step noise, the nonlinearity under the chosen
// calibration (of the raw readings without one), the sine fit of each
// sweep for the figures, the Allan deviation of the static record.
void ComputeDiagnostics(const Dataset& data, const CalibrateOptions& options,
                        CalibrateResults* r) {
  r->noise = EstimateStepNoise(data);
  if (r->calibration) {
    r->nonlinearity = AnalyzeNonlinearity(data, r->calibration->calibration);
    AddWarnings("nonlinearity: ", r->nonlinearity->warnings, &r->warnings);
  } else if (data.kind == DataKind::kTurntable) {
    r->uncalibrated_nonlinearity = AnalyzeNonlinearity(data, Calibration());
  }
  if (data.kind == DataKind::kTurntable) {
    for (Sweep k : data.SweepsPresent()) {
      const SweepConstants* s = r->sine_fit ? r->sine_fit->Find(k) : nullptr;
      r->sweep_sine_fits.push_back(s != nullptr ? *s
                                                : SineFitSweepConstants(k, data.StepsOf(k)));
    }
  }
  const std::vector<Eigen::Vector3d>& y = options.static_record;
  if (y.size() >= 16 && options.static_rate_hz > 0) {
    Eigen::MatrixX3d samples(y.size(), 3);
    for (std::size_t i = 0; i < y.size(); ++i) samples.row(i) = y[i].transpose();
    AllanOptions allan_options;
    allan_options.rate_hz = options.static_rate_hz;
    r->allan = ComputeAllan(samples, allan_options);
  }
}

// The calibration to map free-rotation samples to directions with: the
// chosen one, else the norm fit's start (the ellipsoid fit: a failed fit's
// own end point can be far off) or the ellipsoid fit's estimate where it is
// finite and not singular.
std::optional<Calibration> DirectionMap(const CalibrateResults& r) {
  if (r.calibration) return r.calibration->calibration;
  for (const Calibration* c : {r.fit ? &r.fit->start : nullptr,
                               r.ellipsoid ? &r.ellipsoid->calibration : nullptr}) {
    if (c != nullptr && c->matrix.allFinite() && c->offset.allFinite() &&
        std::abs(c->matrix.determinant()) > 0.0) {
      return *c;
    }
  }
  return std::nullopt;
}

// Free-rotation data: where on the sphere the samples lie and what to add
// (a warning, and part of the reason when there is no calibration), and
// whether the recording mixes static positions with motion.
void CheckFreeRotation(const Dataset& data, CalibrateResults* r) {
  if (data.kind != DataKind::kFreeRotation || data.samples.empty()) return;
  std::vector<Eigen::Vector3d> samples;
  samples.reserve(data.samples.size());
  for (const Sample& s : data.samples) samples.push_back(s.b);
  if (const std::optional<Calibration> map = DirectionMap(*r)) {
    r->coverage = AnalyzeSphereCoverage(samples, *map);
    const std::string hints = r->coverage->Summary();
    if (!hints.empty()) {
      r->warnings.push_back({WarningCode::kCoverageGap, "coverage: " + hints});
      if (!r->calibration) r->no_calibration_reason += "; coverage: " + hints;
    }
  }
  if (r->calibration) {
    r->recording = AnalyzeRecording(samples, r->calibration->calibration);
    if (r->recording->mixed) {
      r->warnings.push_back({WarningCode::kMixedRecording,
                             "recording: " + r->recording->message});
    }
  }
}

// Runs `stage_fn` and, where `ran()` says it did something, records its
// wall time under `stage` in r->timings.
template <typename Stage, typename Ran>
void Timed(const char* stage, CalibrateResults* r, Stage&& stage_fn, Ran&& ran) {
  const auto start = std::chrono::steady_clock::now();
  stage_fn();
  const std::chrono::duration<double> elapsed = std::chrono::steady_clock::now() - start;
  if (ran()) r->timings.emplace_back(stage, elapsed.count());
}

}  // namespace

namespace {

constexpr internal::EnumName<CalibrationMethod> kMethodNames[] = {
    {CalibrationMethod::kFit, "fit"},
    {CalibrationMethod::kSineFit, "sine_fit"},
    {CalibrationMethod::kLiteral, "literal"},
    {CalibrationMethod::kEllipsoid, "ellipsoid"},
    {CalibrationMethod::kTurntable, "turntable"},
    {CalibrationMethod::kAll, "all"},
};

}  // namespace

const char* ToString(CalibrationMethod method) {
  return internal::NameOf(method, kMethodNames);
}

bool CalibrationMethodFromString(const std::string& text, CalibrationMethod* method) {
  return internal::ValueOf(text, kMethodNames, method);
}

namespace {

// The estimators and diagnostics on `data` as it is.
CalibrateResults CalibrateAll(const Dataset& data, const CalibrateOptions& options) {
  CalibrateResults r;
  r.units = data.units;
  r.warnings = data.warnings;
  Choice choice;
  const bool turntable = data.kind == DataKind::kTurntable;
  Timed("closed_forms", &r, [&] { RunClosedForms(data, options, &r, &choice); },
        [&] { return turntable; });
  Timed("ellipsoid_fit", &r, [&] { RunEllipsoidFit(data, options, &r, &choice); },
        [&] { return r.ellipsoid.has_value(); });
  Timed("norm_fit", &r, [&] { RunNormFit(data, options, &r, &choice); },
        [&] { return r.fit.has_value(); });
  Timed("known_angle_fit", &r, [&] { RunKnownAngleFit(data, options, &r, &choice); },
        [&] { return turntable && r.turntable.has_value(); });
  r.calibration = choice.chosen();
  if (r.calibration && !(r.calibration->calibration.matrix.allFinite() &&
                         r.calibration->calibration.offset.allFinite())) {
    // Readings so small (subnormal) that the matrix mapping them onto the
    // field lies beyond the doubles: no calibration rather than infinities.
    Failed(internal::Format(
               "the %s calibration is not representable in doubles (its "
               "matrix maps readings of this size onto F = %g): give the "
               "field in the readings' units (--field), or rescale them",
               ToString(r.calibration->method),
               options.field_magnitude > 0.0 ? options.field_magnitude : 1.0),
           &r, &choice, WarningCode::kNotRepresentable);
    r.calibration.reset();
  }
  if (r.calibration) {
    r.calibration->field_given = options.field_magnitude > 0.0;
    r.calibration->field_magnitude =
        r.calibration->field_given ? options.field_magnitude : 1.0;
  } else {
    r.no_calibration_reason = choice.Reason();
  }
  Timed("diagnostics", &r, [&] { ComputeDiagnostics(data, options, &r); },
        [] { return true; });
  Timed("free_rotation_checks", &r, [&] { CheckFreeRotation(data, &r); },
        [&] { return !turntable && !data.samples.empty(); });
  return r;
}

// The flagged points of `data` as OutlierPoints, and a warning for each (the
// first 20; then how many more).
void AddOutliers(const Dataset& data, const std::vector<internal::FlaggedPoint>& flagged,
                 CalibrateResults* r) {
  constexpr std::size_t kNamed = 20;
  const bool turntable = data.kind == DataKind::kTurntable;
  std::vector<Warning> named;
  for (const internal::FlaggedPoint& f : flagged) {
    OutlierPoint p;
    p.score = f.score;
    p.reason = f.reason;
    if (turntable) {
      const Step& s = data.steps[f.index];
      p.line = s.first_line;
      p.sweep = s.sweep;
      p.angle_deg = s.angle_deg;
    } else {
      p.line = data.samples[f.index].line;
    }
    if (named.size() < kNamed) {
      const std::string where =
          p.line > 0 ? data.source + ":" + std::to_string(p.line)
                     : (turntable ? "step " : "sample ") + std::to_string(f.index + 1);
      named.push_back({WarningCode::kOutlier,
                       "outlier: " + where + ": " + p.reason + "; left out"});
    }
    r->outliers.push_back(std::move(p));
  }
  if (flagged.size() > kNamed) {
    named.push_back({WarningCode::kOutlier,
                     "outlier: " + std::to_string(flagged.size() - kNamed) +
                         " more left out (the JSON's outliers list them all)"});
  }
  r->warnings.insert(r->warnings.begin(), named.begin(), named.end());
}

}  // namespace

CalibrateResults Calibrate(const Dataset& data, const CalibrateOptions& options) {
  if (!options.screen_outliers) {
    CalibrateResults r = CalibrateAll(data, options);
    internal::AddNormCheck(data, &r);
    return r;
  }
  // Before: points no calibration of the rest could explain.
  std::vector<internal::FlaggedPoint> before = data.kind == DataKind::kTurntable
                                                   ? internal::FlagTurntableSteps(data)
                                                   : internal::FlagFarSamples(data);
  Dataset screened = internal::WithoutFlagged(data, before);
  CalibrateResults r = CalibrateAll(screened, options);
  // After: free-rotation readings whose calibrated norm the rest contradict;
  // the calibration made once more without them.
  if (r.calibration && data.kind == DataKind::kFreeRotation) {
    const std::vector<internal::FlaggedPoint> after = internal::FlagNormResiduals(
        screened, r.calibration->calibration, r.calibration->field_magnitude);
    if (!after.empty()) {
      Dataset again = internal::WithoutFlagged(screened, after);
      r = CalibrateAll(again, options);
      AddOutliers(screened, after, &r);
      screened = std::move(again);
    }
  }
  AddOutliers(data, before, &r);
  internal::AddNormCheck(data, &r);
  return r;
}

}  // namespace magcal
