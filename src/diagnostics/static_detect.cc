// The static intervals of a hand-held recording (static_detect.h).
#include "magcal/static_detect.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace magcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// "%.3g" of a value, for the summary.
std::string Short(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// The variance of each window of `x` ([j, j + w) for j = 0 .. n - w),
// summed over the channels, with divisor w - 1; and the window mean's
// squared norm (for the relative floor). Two passes per window, so that a
// constant window has a variance of rounding only (not the cancellation of
// running sums of squares).
void WindowVariances(const std::vector<Eigen::Vector3d>& x, int w,
                     std::vector<double>* var, std::vector<double>* mean_sq) {
  const int n = static_cast<int>(x.size());
  var->assign(n - w + 1, 0.0);
  mean_sq->assign(n - w + 1, 0.0);
  for (int j = 0; j + w <= n; ++j) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int i = j; i < j + w; ++i) mean += x[i];
    mean /= w;
    double ss = 0.0;
    for (int i = j; i < j + w; ++i) ss += (x[i] - mean).squaredNorm();
    (*var)[j] = ss / (w - 1);
    (*mean_sq)[j] = mean.squaredNorm();
  }
}

// The quiet level of window variances `var`: the mean over the windows
// inside the first init_samples samples, or the quantile.
double QuietLevel(const std::vector<double>& var, const StaticDetectOptions& o) {
  if (o.init_samples > 0) {
    const int windows = o.init_samples - o.window + 1;
    if (windows < 1 || windows > static_cast<int>(var.size())) {
      throw std::invalid_argument(
          "DetectStaticIntervals: init_samples must hold at least one window and lie "
          "within the recording");
    }
    double sum = 0.0;
    for (int j = 0; j < windows; ++j) sum += var[j];
    return sum / windows;
  }
  std::vector<double> v = var;
  const std::size_t k = std::min(
      v.size() - 1, static_cast<std::size_t>(o.quiet_quantile * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// Marks still[j .. j + w) for every still window j of series x; returns the
// quiet level and the threshold.
void MarkStill(const std::vector<Eigen::Vector3d>& x, const StaticDetectOptions& o,
               std::vector<char>* window_still, double* quiet, double* threshold) {
  std::vector<double> var, mean_sq;
  WindowVariances(x, o.window, &var, &mean_sq);
  *quiet = QuietLevel(var, o);
  *threshold = o.threshold_factor * *quiet;
  for (std::size_t j = 0; j < var.size(); ++j) {
    const bool still = var[j] < *threshold || var[j] <= o.relative_floor * mean_sq[j];
    if (!still) (*window_still)[j] = 0;
  }
}

// The median spacing of the time stamps; NaN when any is not finite.
double SamplePeriod(const std::vector<Sample>& samples) {
  std::vector<double> dt;
  dt.reserve(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (!std::isfinite(samples[i].t_s)) return kNaN;
    if (i > 0) dt.push_back(samples[i].t_s - samples[i - 1].t_s);
  }
  if (dt.empty()) return kNaN;
  std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2),
                   dt.end());
  return dt[dt.size() / 2];
}

// Trims the still run [*begin, *end) (StaticDetectOptions::edge_chi2): its
// core's mean and per-channel variance (floored at relative_floor times the
// squared mean, for noise-free data), then the end samples farther than
// edge_chi2 from it.
void TrimEdges(const std::vector<Sample>& samples, const StaticDetectOptions& o, int* begin,
               int* end) {
  int cb = *begin + o.window / 2, ce = *end - o.window / 2;
  if (ce - cb < 10) cb = *begin, ce = *end;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i = cb; i < ce; ++i) mean += samples[i].b;
  mean /= ce - cb;
  Eigen::Vector3d var = Eigen::Vector3d::Zero();
  for (int i = cb; i < ce; ++i) var += (samples[i].b - mean).cwiseAbs2();
  var /= std::max(ce - cb - 1, 1);
  var = var.cwiseMax(o.relative_floor * mean.squaredNorm());
  const auto far = [&](int i) {
    if (!(var.array() > 0.0).all()) return (samples[i].b - mean).squaredNorm() > 0.0;
    return ((samples[i].b - mean).cwiseAbs2().array() / var.array()).sum() > o.edge_chi2;
  };
  while (*begin < *end && far(*begin)) ++*begin;
  while (*end > *begin && far(*end - 1)) --*end;
}

StaticInterval MakeInterval(const std::vector<Sample>& samples, int begin, int end,
                            double period) {
  StaticInterval s;
  s.begin = begin;
  s.end = end;
  s.count = end - begin;
  for (int i = begin; i < end; ++i) s.mean += samples[i].b;
  s.mean /= s.count;
  Eigen::Vector3d ss = Eigen::Vector3d::Zero();
  for (int i = begin; i < end; ++i) ss += (samples[i].b - s.mean).cwiseAbs2();
  if (s.count > 1) s.stddev = (ss / (s.count - 1)).cwiseSqrt();
  s.duration_s = std::isfinite(period)
                     ? samples[end - 1].t_s - samples[begin].t_s + period
                     : kNaN;
  return s;
}

void Summarize(const StaticDetectOptions& o, bool with_accel, StaticDetection* d) {
  std::string s = std::to_string(d->intervals.size()) + " static interval(s)";
  if (!d->intervals.empty()) {
    int lo = d->intervals[0].count, hi = lo;
    double tlo = d->intervals[0].duration_s, thi = tlo;
    for (const StaticInterval& i : d->intervals) {
      lo = std::min(lo, i.count);
      hi = std::max(hi, i.count);
      tlo = std::min(tlo, i.duration_s);
      thi = std::max(thi, i.duration_s);
    }
    s += " of " + std::to_string(lo) + " to " + std::to_string(hi) + " samples";
    if (std::isfinite(tlo)) s += " (" + Short(tlo) + " to " + Short(thi) + " s)";
  }
  s += "; " + std::to_string(d->moving_samples) + " samples moving or dropped, " +
       std::to_string(d->transitions) + " transition(s) between intervals";
  if (d->dropped_short > 0) {
    s += "; " + std::to_string(d->dropped_short) + " still run(s) dropped as too short (";
    for (std::size_t k = 0; k < d->dropped.size() && k < 8; ++k) {
      s += (k ? ", " : "") + std::to_string(d->dropped[k].end - d->dropped[k].begin);
    }
    s += std::string(d->dropped.size() > 8 ? ", ..." : "") + " samples, minimum " +
         std::to_string(o.min_samples) +
         (o.min_duration_s > 0 ? " and " + Short(o.min_duration_s) + " s" : "") + ")";
  }
  s += "; window " + std::to_string(o.window) + " samples, threshold " +
       Short(o.threshold_factor) + " x quiet level " + Short(d->quiet_level) +
       (o.init_samples > 0 ? " (the first " + std::to_string(o.init_samples) + " samples)"
                           : " (the " + Short(100 * o.quiet_quantile) +
                                 " % quantile of the window variances)");
  if (with_accel) s += ", accelerometer quiet level " + Short(d->accel_quiet_level);
  d->summary = s;
}

}  // namespace

bool StaticDetectOptions::IsValid(std::string* why) const {
  auto fail = [why](const char* text) {
    if (why != nullptr) *why = text;
    return false;
  };
  if (window < 2) return fail("window must be at least 2 samples");
  if (!(quiet_quantile > 0.0 && quiet_quantile < 1.0)) {
    return fail("quiet_quantile must lie in (0, 1)");
  }
  if (!(threshold_factor > 1.0) || !std::isfinite(threshold_factor)) {
    return fail("threshold_factor must be finite and above 1");
  }
  if (!(edge_chi2 > 0.0)) return fail("edge_chi2 must be positive");
  if (!(relative_floor >= 0.0)) return fail("relative_floor must not be negative");
  if (init_samples < 0) return fail("init_samples must not be negative");
  if (min_samples < 2) return fail("min_samples must be at least 2");
  if (!(min_duration_s >= 0.0)) return fail("min_duration_s must not be negative");
  return true;
}

namespace {

// Valid options, at least one window of samples and, when given, one
// accelerometer reading per sample; std::invalid_argument otherwise.
void CheckDetectInput(const std::vector<Sample>& samples,
                      const std::vector<Eigen::Vector3d>* accel,
                      const StaticDetectOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("StaticDetectOptions: " + why);
  const int n = static_cast<int>(samples.size());
  if (n < options.window) {
    throw std::invalid_argument("DetectStaticIntervals: " + std::to_string(n) +
                                " samples, fewer than one window of " +
                                std::to_string(options.window));
  }
  if (accel != nullptr && static_cast<int>(accel->size()) != n) {
    throw std::invalid_argument("DetectStaticIntervals: " + std::to_string(accel->size()) +
                                " accelerometer readings for " + std::to_string(n) +
                                " samples");
  }
}

// Which of n samples are still: those a still window (of `window` samples,
// window_still[j] for the window starting at j) covers.
std::vector<char> StillSamples(const std::vector<char>& window_still, int n, int window) {
  std::vector<char> still(n, 0);
  int covered = 0;  // still[0 .. covered) is set where due
  for (int j = 0; j < static_cast<int>(window_still.size()); ++j) {
    if (!window_still[j]) continue;
    for (int i = std::max(j, covered); i < j + window; ++i) still[i] = 1;
    covered = std::max(covered, j + window);
  }
  return still;
}

// The runs of still samples, their edges trimmed, as intervals and steps in
// *d, or as dropped where too short; returns the samples the kept ones hold.
int CollectIntervals(const std::vector<Sample>& samples, const std::vector<char>& still,
                     const StaticDetectOptions& options, StaticDetection* d) {
  const int n = static_cast<int>(samples.size());
  const double period = SamplePeriod(samples);
  int kept = 0;
  for (int i = 0; i < n;) {
    if (!still[i]) {
      ++i;
      continue;
    }
    int end = i;
    while (end < n && still[end]) ++end;
    const int run_end = end;
    int begin = i;
    TrimEdges(samples, options, &begin, &end);
    i = run_end;
    if (end - begin < 2) {
      ++d->dropped_short;
      d->dropped.push_back({begin, end, kNaN, "too short"});
      continue;
    }
    StaticInterval s = MakeInterval(samples, begin, end, period);
    const bool too_short =
        s.count < options.min_samples ||
        (std::isfinite(s.duration_s) && s.duration_s < options.min_duration_s);
    if (too_short) {
      ++d->dropped_short;
      d->dropped.push_back({begin, end, s.duration_s, "too short"});
    } else {
      kept += s.count;
      Step step;
      step.mean = s.mean;
      step.stddev = s.stddev;
      step.count = s.count;
      step.first_line = static_cast<std::size_t>(begin) + 1;
      d->steps.push_back(step);
      d->intervals.push_back(s);
    }
  }
  return kept;
}

}  // namespace

StaticDetection DetectStaticIntervals(const std::vector<Sample>& samples,
                                      const std::vector<Eigen::Vector3d>* accel,
                                      const StaticDetectOptions& options) {
  CheckDetectInput(samples, accel, options);
  const int n = static_cast<int>(samples.size());
  StaticDetection d;
  std::vector<Eigen::Vector3d> field(samples.size());
  for (int i = 0; i < n; ++i) field[i] = samples[i].b;
  std::vector<char> window_still(n - options.window + 1, 1);
  MarkStill(field, options, &window_still, &d.quiet_level, &d.threshold);
  d.accel_quiet_level = d.accel_threshold = kNaN;
  if (accel != nullptr) {
    MarkStill(*accel, options, &window_still, &d.accel_quiet_level, &d.accel_threshold);
  }
  const std::vector<char> still = StillSamples(window_still, n, options.window);
  const int kept = CollectIntervals(samples, still, options, &d);
  d.moving_samples = n - kept;
  d.transitions = d.intervals.empty() ? 0 : static_cast<int>(d.intervals.size()) - 1;
  Summarize(options, accel != nullptr, &d);
  return d;
}

Dataset StaticDataset(const Dataset& recording, const StaticDetection& detection) {
  Dataset d;
  d.kind = DataKind::kFreeRotation;
  d.source = recording.source;
  d.units = recording.units;
  d.warnings = recording.warnings;
  d.steps = detection.steps;
  for (const StaticInterval& i : detection.intervals) {
    Sample s;
    s.b = i.mean;
    if (i.begin < static_cast<int>(recording.samples.size())) {
      s.t_s = recording.samples[i.begin].t_s;
    }
    d.samples.push_back(s);
  }
  return d;
}

}  // namespace magcal
