// Nonlinearity: the deviation from the best circle of each sweep and from
// the best sphere, harmonics against the table angle (docs/MATH.md section 6).
#include "magcal/nonlinearity.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include <Eigen/QR>

#include "diagnostics/best_sphere.h"
#include "internal/enum_table.h"
#include "magcal/units.h"
#include "internal/text_format.h"

namespace magcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// One calibrated point with what is needed for its noise.
struct Point {
  Eigen::Vector3d field;  // M (b - o)
  double angle_deg = kNaN;
  int samples = 1;  // averaged into the point
};

constexpr internal::EnumName<ShapeFitStatus> kStatusNames[] = {
    {ShapeFitStatus::kNotRun, "not_run"},
    {ShapeFitStatus::kSuccess, "converged"},
    {ShapeFitStatus::kMaxIterations, "max_iterations"},
    {ShapeFitStatus::kDegenerate, "degenerate"},
};

// Variance of the radial deviation of one point along the 3-D unit vector
// u: u^T M diag(sigma^2 / n) M^T u = sum_j (sigma_j^2 / n) (M^T u)_j^2.
double RadialVariance(const Eigen::Matrix3d& m, const Eigen::Vector3d& sigma,
                      int samples, const Eigen::Vector3d& u) {
  const Eigen::Vector3d mu = m.transpose() * u;
  return (sigma.cwiseAbs2().cwiseProduct(mu.cwiseAbs2())).sum() /
         static_cast<double>(std::max(samples, 1));
}

// Fills the deviation statistics of a fitted shape. `radial(i)` is the
// 3-D vector from the centre to point i; `fitted` the number of unknowns.
template <typename RadialFn>
void Deviations(const std::vector<Point>& points, RadialFn radial,
                const Eigen::Matrix3d& m, const Eigen::Vector3d& sigma,
                int fitted, bool keep, ShapeDeviation* s) {
  const std::size_t n = points.size();
  std::vector<double> d(n);
  double sum_sq = 0.0, var_sum = 0.0;
  s->max_deviation = 0.0;
  s->index_at_max = -1;
  const bool noise_known = sigma.allFinite();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d v = radial(i);
    const double dist = v.norm();
    d[i] = dist - s->radius;
    sum_sq += d[i] * d[i];
    if (s->index_at_max < 0 || std::abs(d[i]) > s->max_deviation) {
      s->max_deviation = std::abs(d[i]);
      s->index_at_max = static_cast<int>(i);
    }
    if (noise_known && dist > 0.0) {
      var_sum += RadialVariance(m, sigma, points[i].samples, v / dist);
    }
  }
  s->rms_deviation = n > 0 ? std::sqrt(sum_sq / static_cast<double>(n)) : 0.0;
  s->max_deviation_percent =
      s->radius > 0.0 ? 100.0 * s->max_deviation / s->radius : kNaN;
  if (noise_known && n > static_cast<std::size_t>(fitted)) {
    const double nn = static_cast<double>(n);
    s->radial_noise = std::sqrt(var_sum / nn);
    // noise_floor = sigma_r sqrt(1 - k / N) E[max |Z|] (header).
    s->noise_floor = s->radial_noise * std::sqrt(1.0 - fitted / nn) *
                     ExpectedMaxAbsNormal(static_cast<long>(n));
  }
  if (keep) s->deviations = std::move(d);
}

internal::BestSphereOptions FitOptions(const NonlinearityOptions& o) {
  internal::BestSphereOptions f;
  f.max_iterations = o.max_iterations;
  f.tolerance = o.tolerance;
  return f;
}

// The best circle (Dim = 2) or sphere (Dim = 3) through the coordinates
// xy of the points into *fit, with the points, status and iterations in s;
// true when the fit is usable (s stays kNotRun without points).
template <int Dim>
bool RunFit(const std::vector<Eigen::Matrix<double, Dim, 1>>& xy,
            const internal::BestSphereOptions& options, ShapeDeviation* s,
            internal::BestSphere<Dim>* fit) {
  s->points = static_cast<int>(xy.size());
  if (xy.empty()) return false;
  *fit = internal::FitBestSphere<Dim>(xy, options);
  s->status = fit->status;
  s->iterations = fit->iterations;
  return s->IsSolutionUsable();
}

// Harmonics 1..4 of the radial deviations against each point's own polar
// angle phi_i in the (p, q) plane (ShapeDeviation::radial_harmonics); left
// NaN with fewer than 9 points or angles that do not determine the fit.
template <typename RadialFn>
void RadialHarmonics(RadialFn radial, int p, int q, ShapeDeviation* s) {
  const auto n = static_cast<Eigen::Index>(s->deviations.size());
  if (n < 9) return;
  Eigen::MatrixXd a(n, 9);
  Eigen::VectorXd y(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d v = radial(static_cast<std::size_t>(i));
    const double phi = std::atan2(v(q), v(p));
    a(i, 0) = 1.0;
    for (int k = 1; k <= 4; ++k) {
      a(i, 2 * k - 1) = std::cos(k * phi);
      a(i, 2 * k) = std::sin(k * phi);
    }
    y(i) = s->deviations[static_cast<std::size_t>(i)];
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  qr.setThreshold(1e-10);
  if (qr.rank() != 9) return;
  const Eigen::VectorXd x = qr.solve(y);
  for (int k = 1; k <= 4; ++k) {
    s->radial_harmonics(k - 1) = std::hypot(x(2 * k - 1), x(2 * k));
  }
}

// The circle of one sweep: the turning channels p and q of the calibrated
// points; the axial component of its centre is the axial channel's mean.
ShapeDeviation FitCircle(const std::vector<Point>& points, int p, int q,
                         const Eigen::Matrix3d& m, const Eigen::Vector3d& sigma,
                         const NonlinearityOptions& options) {
  ShapeDeviation s;
  std::vector<Eigen::Vector2d> xy;
  xy.reserve(points.size());
  for (const Point& pt : points) xy.emplace_back(pt.field(p), pt.field(q));
  internal::BestSphere<2> fit;
  if (!RunFit<2>(xy, FitOptions(options), &s, &fit)) return s;
  const int axial = 3 - p - q;
  double axial_mean = 0.0;
  for (const Point& pt : points) axial_mean += pt.field(axial);
  s.centre(p) = fit.centre(0);
  s.centre(q) = fit.centre(1);
  s.centre(axial) = axial_mean / static_cast<double>(points.size());
  s.radius = fit.radius;
  auto radial = [&](std::size_t i) {
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    v(p) = xy[i](0) - fit.centre(0);
    v(q) = xy[i](1) - fit.centre(1);
    return v;
  };
  Deviations(points, radial, m, sigma, 3, /*keep=*/true, &s);
  RadialHarmonics(radial, p, q, &s);
  if (!options.keep_deviations) s.deviations.clear();
  const std::size_t imax = static_cast<std::size_t>(s.index_at_max);
  const Eigen::Vector3d v = radial(imax);
  s.polar_angle_deg_at_max = std::atan2(v(q), v(p)) * kRadToDeg;
  s.angle_deg_at_max = points[imax].angle_deg;
  return s;
}

// The sphere through all calibrated points, its centre and radius free or
// fixed as the options say.
ShapeDeviation FitSphere(const std::vector<Point>& points,
                         const Eigen::Matrix3d& m, const Eigen::Vector3d& sigma,
                         const NonlinearityOptions& options) {
  ShapeDeviation s;
  std::vector<Eigen::Vector3d> xyz;
  xyz.reserve(points.size());
  for (const Point& pt : points) xyz.push_back(pt.field);
  internal::BestSphereOptions f = FitOptions(options);
  f.fit_centre = options.sphere_fit_centre;
  f.fixed_radius = options.field_magnitude;
  internal::BestSphere<3> fit;
  if (!RunFit<3>(xyz, f, &s, &fit)) return s;
  s.centre = fit.centre;
  s.radius = fit.radius;
  const int fitted = (options.sphere_fit_centre ? 3 : 0) +
                     (options.field_magnitude > 0.0 ? 0 : 1);
  auto radial = [&](std::size_t i) -> Eigen::Vector3d {
    return xyz[i] - fit.centre;
  };
  Deviations(points, radial, m, sigma, fitted, options.keep_deviations, &s);
  const Eigen::Vector3d v = radial(static_cast<std::size_t>(s.index_at_max));
  if (v.norm() > 0.0) s.direction_at_max = v.normalized();
  return s;
}

}  // namespace

double ExpectedMaxAbsNormal(long n) {
  if (n <= 0) return 0.0;
  // 8,000 erfc, log1p and expm1 a call (about 0.3 ms), and the circles of
  // one test (and the files of a batch) share their n: each thread
  // remembers the values it has computed.
  thread_local std::unordered_map<long, double> computed;
  if (const auto it = computed.find(n); it != computed.end()) return it->second;
  // integral_0^40 (1 - erf(x / sqrt 2)^n) dx, composite Simpson. The
  // survival function is written -expm1(n log1p(-erfc(x / sqrt 2))) so that
  // it keeps its relative precision where erf^n is close to 1.
  const int intervals = 8000;  // h = 0.005: the integrand varies on ~0.3
  const double upper = 40.0;
  const double h = upper / intervals;
  const double nn = static_cast<double>(n);
  auto survival = [nn](double x) {
    const double tail = std::erfc(x / std::sqrt(2.0));
    if (tail >= 1.0) return 1.0;
    return -std::expm1(nn * std::log1p(-tail));
  };
  double sum = survival(0.0) + survival(upper);
  for (int i = 1; i < intervals; ++i) {
    sum += (i % 2 == 1 ? 4.0 : 2.0) * survival(i * h);
  }
  const double expected = sum * h / 3.0;
  if (computed.size() < 4096) computed.emplace(n, expected);
  return expected;
}

HarmonicAnalysis FitHarmonics(const std::vector<double>& angle_deg,
                              const std::vector<Eigen::Vector3d>& values,
                              int axial) {
  HarmonicAnalysis h;
  if (angle_deg.size() != values.size()) {
    throw std::invalid_argument(
        "FitHarmonics: angles and values differ in size");
  }
  const auto n = static_cast<Eigen::Index>(angle_deg.size());
  if (n < 7) return h;
  Eigen::MatrixXd a(n, 7);
  Eigen::MatrixXd y(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = angle_deg[static_cast<std::size_t>(i)] * kDegToRad;
    if (!std::isfinite(t)) return h;
    a(i, 0) = 1.0;
    for (int k = 1; k <= 3; ++k) {
      a(i, 2 * k - 1) = std::cos(k * t);
      a(i, 2 * k) = std::sin(k * t);
    }
    y.row(i) = values[static_cast<std::size_t>(i)].transpose();
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  qr.setThreshold(1e-10);
  if (qr.rank() < 7) return h;  // fewer than 7 distinct angles (mod 360)
  const Eigen::MatrixXd x = qr.solve(y);
  const Eigen::MatrixXd r = y - a * x;
  for (int j = 0; j < 3; ++j) {
    h.mean(j) = x(0, j);
    h.h1(j) = std::hypot(x(1, j), x(2, j));
    h.h2(j) = std::hypot(x(3, j), x(4, j));
    h.h3(j) = std::hypot(x(5, j), x(6, j));
    h.residual_rms(j) =
        std::sqrt(r.col(j).squaredNorm() / static_cast<double>(n));
    if (j != axial && h.h1(j) > 0.0) {
      h.relative_h2(j) = h.h2(j) / h.h1(j);
      h.relative_h3(j) = h.h3(j) / h.h1(j);
    }
  }
  h.valid = true;
  return h;
}

const char* ToString(ShapeFitStatus status) {
  return internal::NameOf(status, kStatusNames);
}

bool NonlinearityOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (max_iterations < 1) return fail("max_iterations must be at least 1");
  if (!(tolerance >= 0.0)) return fail("tolerance must be >= 0");
  if (!std::isfinite(field_magnitude))
    return fail("field_magnitude must be finite");
  for (int j = 0; j < 3; ++j) {
    if (!std::isnan(sample_noise(j)) &&
        !(sample_noise(j) >= 0.0 && std::isfinite(sample_noise(j)))) {
      return fail("sample_noise must be NaN (estimate) or finite and >= 0");
    }
  }
  return true;
}

std::string NonlinearityResult::BriefReport() const {
  std::ostringstream out;
  auto line = [&out](const std::string& name, const ShapeDeviation& s) {
    out << name << ": ";
    if (!s.IsSolutionUsable()) {
      out << ToString(s.status) << " (" << s.points << " points)\n";
      return;
    }
    out << "R " << internal::Format("%.6g", s.radius) << ", max |d| "
        << internal::Format("%.4g", s.max_deviation) << " ("
        << internal::Format("%.3g", s.max_deviation_percent) << " % of R), rms "
        << internal::Format("%.4g", s.rms_deviation) << ", noise floor "
        << (std::isnan(s.noise_floor) ? std::string("unknown")
                                      : internal::Format("%.4g", s.noise_floor))
        << " (" << s.points << " points)\n";
  };
  for (const SweepNonlinearity& k : sweeps) {
    line(std::string("circle ") + ToString(k.sweep), k.circle);
  }
  line("sphere", sphere);
  return out.str();
}

namespace {

// The per-sample noise behind the noise floors: the options' if given, else
// the pooled within-step scatter (result->noise), else unknown (with a
// warning on turntable data, where repeated samples would have given it).
void ChooseNoise(const Dataset& data, const NonlinearityOptions& options,
                 NonlinearityResult* result) {
  result->noise = EstimateStepNoise(data);
  if (options.sample_noise.allFinite()) {
    result->noise_used = options.sample_noise;
  } else if (result->noise.valid()) {
    result->noise_used = result->noise.per_channel;
  } else if (data.kind == DataKind::kTurntable) {
    // Free rotation never repeats a sample: its floors are null without a
    // word, and the report says the residuals estimate the noise.
    result->warnings.push_back(
        {WarningCode::kNoiseUnknown,
         "per-sample noise unknown (no step has two or more samples "
         "and none was given): noise floors are not computed"});
  }
}

// The calibrated points: all of them (step means of turntable data, else
// samples) in *all, and those of each sweep in per_sweep.
void CalibratedPoints(const Dataset& data, const Calibration& calibration,
                      bool turntable, std::vector<Point>* all,
                      std::vector<Point> per_sweep[3]) {
  if (turntable) {
    all->reserve(data.steps.size());
    for (const Step& s : data.steps) {
      all->push_back(
          {calibration.Apply(s.mean), s.angle_deg, std::max(s.count, 1)});
      if (s.sweep != Sweep::kNone)
        per_sweep[SweepIndex(s.sweep)].push_back(all->back());
    }
  } else {
    all->reserve(data.samples.size());
    for (const Sample& s : data.samples) {
      all->push_back({calibration.Apply(s.b), s.angle_deg, 1});
      if (s.sweep != Sweep::kNone)
        per_sweep[SweepIndex(s.sweep)].push_back(all->back());
    }
  }
}

// The sample standard deviation of the calibrated axial channel.
double AxialStddev(const std::vector<Point>& pts, int axial) {
  double mean = 0.0, sq = 0.0;
  for (const Point& p : pts) mean += p.field(axial);
  mean /= static_cast<double>(pts.size());
  for (const Point& p : pts)
    sq += (p.field(axial) - mean) * (p.field(axial) - mean);
  return pts.size() > 1 ? std::sqrt(sq / static_cast<double>(pts.size() - 1))
                        : 0.0;
}

// FitHarmonics of sweep k's raw values (see FitHarmonics in the header for
// why raw): step means of turntable data, else samples.
HarmonicAnalysis RawHarmonics(const Dataset& data, Sweep k, bool turntable) {
  std::vector<double> angles;
  std::vector<Eigen::Vector3d> raw;
  if (turntable) {
    for (const Step& s : data.steps) {
      if (s.sweep != k) continue;
      angles.push_back(s.angle_deg);
      raw.push_back(s.mean);
    }
  } else {
    for (const Sample& s : data.samples) {
      if (s.sweep != k) continue;
      angles.push_back(s.angle_deg);
      raw.push_back(s.b);
    }
  }
  return FitHarmonics(angles, raw, SweepIndex(k));
}

// The circle, axial scatter and harmonics of sweep k, from its calibrated
// points pts.
SweepNonlinearity AnalyzeSweep(const Dataset& data, Sweep k, bool turntable,
                               const std::vector<Point>& pts,
                               const Eigen::Matrix3d& m,
                               const NonlinearityOptions& options,
                               NonlinearityResult* result) {
  SweepNonlinearity sn;
  sn.sweep = k;
  TurningAxes(k, &sn.p, &sn.q);
  sn.has_angles = std::all_of(pts.begin(), pts.end(), [](const Point& p) {
    return std::isfinite(p.angle_deg);
  });
  sn.circle = FitCircle(pts, sn.p, sn.q, m, result->noise_used, options);
  if (!sn.circle.IsSolutionUsable()) {
    result->warnings.push_back({WarningCode::kNonlinearityFitFailed,
                                std::string("circle ") + ToString(k) + ": " +
                                    ToString(sn.circle.status)});
  }
  sn.axial_stddev = AxialStddev(pts, SweepIndex(k));
  if (sn.has_angles) sn.harmonics = RawHarmonics(data, k, turntable);
  return sn;
}

}  // namespace

NonlinearityResult AnalyzeNonlinearity(const Dataset& data,
                                       const Calibration& calibration,
                                       const NonlinearityOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) {
    throw std::invalid_argument("AnalyzeNonlinearity: " + why);
  }
  NonlinearityResult result;
  ChooseNoise(data, options, &result);
  const Eigen::Matrix3d& m = calibration.matrix;
  const bool turntable =
      data.kind == DataKind::kTurntable && !data.steps.empty();
  std::vector<Point> all;
  std::vector<Point> per_sweep[3];
  CalibratedPoints(data, calibration, turntable, &all, per_sweep);
  for (Sweep k : kAllSweeps) {
    const std::vector<Point>& pts = per_sweep[SweepIndex(k)];
    if (pts.empty()) continue;
    result.sweeps.push_back(
        AnalyzeSweep(data, k, turntable, pts, m, options, &result));
  }
  result.sphere = FitSphere(all, m, result.noise_used, options);
  if (!result.sphere.IsSolutionUsable()) {
    result.warnings.push_back(
        {WarningCode::kNonlinearityFitFailed,
         std::string("sphere: ") + ToString(result.sphere.status)});
  }
  return result;
}

}  // namespace magcal
