// Gross outliers by residuals against a median-based scale.
#include "diagnostics/outliers.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <Eigen/Cholesky>

#include "internal/text_format.h"

namespace magcal::internal {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
// 1 / Phi^-1(3/4): the MAD of a normal sample times this is its sigma.
constexpr double kMadToSigma = 1.4826;
// Not more than this share of a sweep's steps is taken for outliers.
constexpr double kMaxStepShare = 0.2;
// Not more than this share of free-rotation samples.
constexpr double kMaxSampleShare = 0.01;
constexpr int kRounds = 3;
// The MAD's relative standard error is about 1.167 / sqrt(n) (its
// efficiency at the normal is 37 %); the threshold allows the scale to be
// low by three of those, so that a scale estimated from few points does not
// turn the normal tail into outliers.
double ScaleAllowance(std::size_t n) {
  return 1.0 + 3.0 * 1.167 / std::sqrt(static_cast<double>(std::max<std::size_t>(n, 1)));
}

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  const double upper = v[mid];
  if (v.size() % 2 == 1) return upper;
  return 0.5 * (upper + *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid)));
}

// The median and the robust scale 1.4826 MAD of v, the scale at least
// `floor`.
void RobustLocationScale(const std::vector<double>& v, double floor, double* median,
                         double* scale) {
  *median = Median(v);
  std::vector<double> dev(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) dev[i] = std::abs(v[i] - *median);
  *scale = std::max(kMadToSigma * Median(dev), floor);
}

// The weighted sine fit (weights: the steps' counts) of the steps not
// `left_out`, in *x (rows c, u, v; columns the channels), and in *largest the
// largest |mean| of all the steps. False where the fit is singular or not
// finite.
bool FitKeptSine(const Dataset& data, const std::vector<std::size_t>& steps,
                 const std::vector<bool>& left_out, Eigen::Matrix3d* x, double* largest) {
  const std::size_t n = steps.size();
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d aty = Eigen::Matrix3d::Zero();
  *largest = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const Step& s = data.steps[steps[i]];
    *largest = std::max(*largest, s.mean.cwiseAbs().maxCoeff());
    if (left_out[i]) continue;
    const double th = s.angle_deg * kDegToRad;
    const Eigen::Vector3d a(1.0, std::cos(th), std::sin(th));
    const double w = static_cast<double>(std::max(s.count, 1));
    ata += w * a * a.transpose();
    aty += w * a * s.mean.transpose();
  }
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
  if (ldlt.info() != Eigen::Success) return false;
  *x = ldlt.solve(aty);
  return x->allFinite();
}

// Per channel, the steps' residuals from the sine fit x times sqrt(count):
// one sample's noise, whatever the count.
std::vector<std::vector<double>> SineResiduals(const Dataset& data,
                                               const std::vector<std::size_t>& steps,
                                               const Eigen::Matrix3d& x) {
  const std::size_t n = steps.size();
  std::vector<std::vector<double>> u(3, std::vector<double>(n));
  for (std::size_t i = 0; i < n; ++i) {
    const Step& s = data.steps[steps[i]];
    const double th = s.angle_deg * kDegToRad;
    const Eigen::Vector3d a(1.0, std::cos(th), std::sin(th));
    const Eigen::Vector3d r = s.mean - x.transpose() * a;
    const double w = std::sqrt(static_cast<double>(std::max(s.count, 1)));
    for (int j = 0; j < 3; ++j) u[j][i] = w * r(j);
  }
  return u;
}

// Each step's score, its largest |u - median| / scale over the channels (that
// channel in *channel), the median and scale of each channel from the steps
// not `left_out`, the scale at least `floor`.
void ScoreSteps(const std::vector<std::vector<double>>& u, const std::vector<bool>& left_out,
                double floor, std::vector<double>* score, std::vector<int>* channel) {
  const std::size_t n = left_out.size();
  std::fill(score->begin(), score->end(), 0.0);
  for (int j = 0; j < 3; ++j) {
    std::vector<double> kept;
    for (std::size_t i = 0; i < n; ++i) {
      if (!left_out[i]) kept.push_back(u[j][i]);
    }
    double median = 0.0, scale = 0.0;
    RobustLocationScale(kept, floor, &median, &scale);
    for (std::size_t i = 0; i < n; ++i) {
      const double z = std::abs(u[j][i] - median) / scale;
      if (z > (*score)[i]) {
        (*score)[i] = z;
        (*channel)[i] = j;
      }
    }
  }
}

// Why step s is flagged: its score in `channel` beyond the threshold t for
// the sweep's n steps.
std::string StepReason(const Step& s, double score, int channel, double t, std::size_t n) {
  return Format("the step of sweep %s at %.6g deg (", ToString(s.sweep), s.angle_deg) +
         std::to_string(s.count) + (s.count == 1 ? " sample" : " samples") +
         Format(") lies %.3g robust standard errors from the sweep's sinusoid in "
                "channel ",
                score) +
         "xyz"[channel] +
         Format(" (beyond %.3g for %zu steps): a wrong sweep label or angle, or a "
                "saturated, dropped or spiked reading",
                t, n);
}

// One sweep's steps (indices into data.steps) screened against their
// sinusoid, refitted without the flagged steps up to kRounds times; the
// flagged ones appended to *out.
void ScreenSweep(const Dataset& data, const std::vector<std::size_t>& steps,
                 std::vector<FlaggedPoint>* out) {
  const std::size_t n = steps.size();
  if (n < 8) return;
  const double t = OutlierThreshold(3 * n) * ScaleAllowance(n);
  std::vector<bool> left_out(n, false);
  std::vector<double> score(n, 0.0);
  std::vector<int> channel(n, 0);
  for (int round = 0; round < kRounds; ++round) {
    Eigen::Matrix3d x;
    double largest = 0.0;
    if (!FitKeptSine(data, steps, left_out, &x, &largest)) return;
    const std::vector<std::vector<double>> u = SineResiduals(data, steps, x);
    // The scales from the steps kept; a floor at the rounding level of the
    // readings, so that noise-free data flag nothing.
    ScoreSteps(u, left_out, 1e-9 * largest, &score, &channel);
    std::vector<bool> flag(n, false);
    std::size_t flagged = 0;
    for (std::size_t i = 0; i < n; ++i) {
      flag[i] = score[i] > t;
      flagged += flag[i];
    }
    if (static_cast<double>(flagged) > kMaxStepShare * static_cast<double>(n)) return;
    if (flag == left_out) break;
    left_out = flag;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!left_out[i]) continue;
    FlaggedPoint p;
    p.index = steps[i];
    p.score = score[i];
    p.reason = StepReason(data.steps[steps[i]], score[i], channel[i], t, n);
    out->push_back(p);
  }
}

// Keeps `flagged` only where it is at most `share` of n.
std::vector<FlaggedPoint> AtMost(std::vector<FlaggedPoint> flagged, std::size_t n,
                                 double share) {
  if (static_cast<double>(flagged.size()) > share * static_cast<double>(n)) flagged.clear();
  return flagged;
}

}  // namespace

double OutlierThreshold(std::size_t n, double alpha) {
  // The upper p quantile of N(0, 1), p = alpha / (2 n): erfc(t / sqrt 2) = 2 p,
  // by Newton's method on log erfc from t = 3 (monotone and convex there).
  const double p = alpha / (2.0 * static_cast<double>(std::max<std::size_t>(n, 1)));
  double t = 3.0;
  for (int k = 0; k < 60; ++k) {
    const double tail = 0.5 * std::erfc(t / std::sqrt(2.0));
    const double density = std::exp(-0.5 * t * t) / std::sqrt(2.0 * M_PI);
    const double step = (std::log(tail) - std::log(p)) * tail / density;
    t += step;
    if (std::abs(step) < 1e-12) break;
  }
  return t;
}

std::vector<FlaggedPoint> FlagTurntableSteps(const Dataset& data) {
  std::vector<FlaggedPoint> out;
  if (data.kind != DataKind::kTurntable) return out;
  for (Sweep k : data.SweepsPresent()) {
    std::vector<std::size_t> steps;
    for (std::size_t i = 0; i < data.steps.size(); ++i) {
      if (data.steps[i].sweep == k) steps.push_back(i);
    }
    ScreenSweep(data, steps, &out);
  }
  std::sort(out.begin(), out.end(),
            [](const FlaggedPoint& a, const FlaggedPoint& b) { return a.index < b.index; });
  return out;
}

namespace {

// The samples i whose score |v_i - median(v)| / (1.4826 MAD(v)) (signed
// with `one_sided`: only above the median) is beyond the threshold for n
// samples and for which `also` holds, with the reason `why` gives; at most
// kMaxSampleShare of them, else none.
template <typename Also, typename Why>
std::vector<FlaggedPoint> FlagSamples(const std::vector<double>& v, double floor,
                                      bool one_sided, Also also, Why why) {
  std::vector<FlaggedPoint> out;
  const std::size_t n = v.size();
  double median = 0.0, scale = 0.0;
  RobustLocationScale(v, floor, &median, &scale);
  const double t = OutlierThreshold(n) * ScaleAllowance(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double z = one_sided ? (v[i] - median) / scale : std::abs(v[i] - median) / scale;
    if (!(z > t) || !also(i, median)) continue;
    out.push_back(FlaggedPoint{i, z, why(i, z, t, median)});
  }
  return AtMost(std::move(out), n, kMaxSampleShare);
}

// "the reading (x, y, z)" of sample i.
std::string Reading(const Dataset& data, std::size_t i) {
  const Eigen::Vector3d& b = data.samples[i].b;
  return Format("the reading (%.6g, %.6g, %.6g)", b(0), b(1), b(2));
}

}  // namespace

std::vector<FlaggedPoint> FlagFarSamples(const Dataset& data) {
  const std::size_t n = data.samples.size();
  if (data.kind != DataKind::kFreeRotation || n < 20 || !data.cells.empty()) return {};
  Eigen::Vector3d centre;
  for (int j = 0; j < 3; ++j) {
    std::vector<double> v(n);
    for (std::size_t i = 0; i < n; ++i) v[i] = data.samples[i].b(j);
    centre(j) = Median(v);
  }
  std::vector<double> r(n);
  for (std::size_t i = 0; i < n; ++i) r[i] = (data.samples[i].b - centre).norm();
  return FlagSamples(
      r, 1e-9 * centre.norm(), true,
      [&r](std::size_t i, double median) { return r[i] > 20.0 * median; },
      [&](std::size_t i, double, double, double median) {
        return Reading(data, i) +
               Format(" lies %.3g times as far from the samples' median as the median "
                      "sample: a saturated or wildly wrong reading",
                      r[i] / median);
      });
}

std::vector<FlaggedPoint> FlagNormResiduals(const Dataset& data, const Calibration& c,
                                            double field) {
  const std::size_t n = data.samples.size();
  if (data.kind != DataKind::kFreeRotation || n < 20 || !data.cells.empty()) return {};
  std::vector<double> e(n);
  for (std::size_t i = 0; i < n; ++i) e[i] = c.Apply(data.samples[i].b).norm() - field;
  return FlagSamples(
      e, 1e-9 * field, false, [](std::size_t, double) { return true; },
      [&](std::size_t i, double z, double t, double) {
        return Reading(data, i) +
               Format(" calibrates to a norm %.3g robust standard errors from the others' "
                      "(beyond %.3g for %zu samples): a dropped, saturated or disturbed "
                      "reading",
                      z, t, n);
      });
}

Dataset WithoutFlagged(const Dataset& data, const std::vector<FlaggedPoint>& flagged) {
  if (flagged.empty()) return data;
  std::vector<bool> drop(data.kind == DataKind::kTurntable ? data.steps.size()
                                                           : data.samples.size(),
                         false);
  for (const FlaggedPoint& p : flagged) {
    if (p.index < drop.size()) drop[p.index] = true;
  }
  Dataset d = data;
  if (data.kind == DataKind::kTurntable) {
    d.steps.clear();
    for (std::size_t i = 0; i < data.steps.size(); ++i) {
      if (!drop[i]) d.steps.push_back(data.steps[i]);
    }
  } else {
    d.samples.clear();
    for (std::size_t i = 0; i < data.samples.size(); ++i) {
      if (!drop[i]) d.samples.push_back(data.samples[i]);
    }
  }
  return d;
}

}  // namespace magcal::internal
