// The per-sweep constants of the closed form (magcal/closed_form.h): the
// literal mean and RMS (eqs 6-7) with the warnings on their assumptions, the
// sine fit, and each sweep's span and design ratio.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include "estimators/closed_form/angle_span.h"
#include "estimators/closed_form/parts.h"
#include "magcal/closed_form.h"
#include "magcal/units.h"
#include "internal/text_format.h"

namespace magcal {
namespace internal {

double ScaledRms(const Eigen::VectorXd& x) {
  const double scale = x.cwiseAbs().maxCoeff();
  if (!(scale > 0.0) || !std::isfinite(scale)) return scale;
  return scale * std::sqrt((x / scale).squaredNorm() /
                           static_cast<double>(x.size()));
}

}  // namespace internal

Eigen::Vector3d SweepConstants::SineFitAt(double angle_deg) const {
  const double t = angle_deg * kDegToRad;
  return offset + cos_coefficient * std::cos(t) + sin_coefficient * std::sin(t);
}

namespace {

// Typical angle step: the median of |successive differences|.
double TypicalStep(const std::vector<Step>& steps) {
  std::vector<double> d;
  for (std::size_t i = 1; i < steps.size(); ++i) {
    d.push_back(std::abs(steps[i].angle_deg - steps[i - 1].angle_deg));
  }
  if (d.empty()) return 0.0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

// The angle the steps cover, deg: |last - first| plus a typical step.
double Span(const std::vector<Step>& steps) {
  if (steps.empty()) return 0.0;
  // A shuffled file, or angles logged modulo 360 deg (estimators/closed_form/angle_span.h).
  if (!internal::AnglesMonotonic(steps)) {
    return internal::UnorderedSpanDeg(steps);
  }
  return std::abs(steps.back().angle_deg - steps.front().angle_deg) +
         TypicalStep(steps);
}

// sqrt(N P_00), P = (A^T A)^-1 of the sine fit's design [1 cos sin] over
// the steps' angles: the offset's standard error over sigma / sqrt(N).
// Infinite where the design is singular (fewer than 3 positions).
double DesignStdRatio(const std::vector<Step>& steps) {
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  for (const Step& s : steps) {
    const double t = s.angle_deg * kDegToRad;
    const Eigen::Vector3d a(1.0, std::cos(t), std::sin(t));
    ata += a * a.transpose();
  }
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
  const Eigen::Vector3d p0 = ldlt.solve(Eigen::Vector3d::UnitX());
  const double ratio = std::sqrt(static_cast<double>(steps.size()) * p0(0));
  return ldlt.info() == Eigen::Success && std::isfinite(ratio) && p0(0) > 0.0
             ? ratio
             : std::numeric_limits<double>::infinity();
}

// The constants of a sweep before any are computed: which sweep, its steps
// and its span.
SweepConstants Describe(Sweep sweep, const std::vector<Step>& steps) {
  SweepConstants c;
  c.sweep = sweep;
  c.steps = static_cast<int>(steps.size());
  c.span_deg = Span(steps);
  c.design_std_ratio = DesignStdRatio(steps);
  return c;
}

}  // namespace

SweepConstants LiteralSweepConstants(Sweep sweep,
                                     const std::vector<Step>& steps) {
  SweepConstants c = Describe(sweep, steps);
  if (steps.empty()) return c;
  const Eigen::Index n = static_cast<Eigen::Index>(steps.size());
  // Summing b / N rather than b keeps the sum finite for |b| near the
  // largest double; noise-free it is the same mean to rounding.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Step& s : steps) sum += s.mean / static_cast<double>(n);
  c.offset = sum;  // eq 6: b_jk0 = 1/N sum_i b_jki
  Eigen::MatrixXd d(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    d.row(i) = (steps[i].mean - c.offset).transpose();
  }
  // eq 7: b_jkA = sqrt(1/N sum (b - b0)^2)
  for (int j = 0; j < 3; ++j) c.amplitude(j) = internal::ScaledRms(d.col(j));
  return c;
}

SweepConstants SineFitSweepConstants(Sweep sweep,
                                     const std::vector<Step>& steps) {
  SweepConstants c = Describe(sweep, steps);
  if (steps.size() < 3) return c;
  const Eigen::Index n = static_cast<Eigen::Index>(steps.size());
  Eigen::MatrixXd a(n, 3);
  Eigen::MatrixXd y(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = steps[i].angle_deg * kDegToRad;
    a(i, 0) = 1.0;
    a(i, 1) = std::cos(t);
    a(i, 2) = std::sin(t);
    y.row(i) = steps[i].mean.transpose();
  }
  // Each channel is scaled by a power of two near its largest |b| (exact in
  // floating point) so that the Householder products cannot overflow for
  // readings near the largest double; the fit is linear in b.
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  for (int j = 0; j < 3; ++j) {
    const double m = y.col(j).cwiseAbs().maxCoeff();
    if (m > 0.0 && std::isfinite(m)) scale(j) = std::ldexp(1.0, std::ilogb(m));
    y.col(j) /= scale(j);
  }
  // IEEE Std 1057 three-parameter fit: b = c + u cos(theta) + v sin(theta).
  Eigen::MatrixXd x = a.colPivHouseholderQr().solve(y);
  const Eigen::MatrixXd r = (y - a * x) * scale.asDiagonal();
  x = x * scale.asDiagonal();
  for (int j = 0; j < 3; ++j) {
    c.offset(j) = x(0, j);
    c.cos_coefficient(j) = x(1, j);
    c.sin_coefficient(j) = x(2, j);
    c.amplitude(j) = std::hypot(x(1, j), x(2, j));
  }
  for (int j = 0; j < 3; ++j) c.residual_rms(j) = internal::ScaledRms(r.col(j));
  return c;
}

std::vector<std::string> LiteralAssumptionWarnings(
    Sweep sweep, const std::vector<Step>& steps) {
  std::vector<std::string> w;
  if (steps.size() < 2) return w;
  const std::string name = std::string("sweep ") + ToString(sweep);
  const double step = TypicalStep(steps);
  const double covered = std::abs(steps.back().angle_deg - steps.front().angle_deg);
  const double turns_closed = covered / 360.0;
  if (covered > 0.0 && std::abs(turns_closed - std::round(turns_closed)) < 1e-9) {
    w.push_back(name + " records its end point twice (" +
                internal::Format("%.6g and %.6g deg", steps.front().angle_deg,
                    steps.back().angle_deg) +
                "): the literal mean and RMS count that angle twice");
    return w;
  }
  const double span = covered + step;
  const double turns = span / 360.0;
  if (std::abs(turns - std::round(turns)) > 1e-6 || std::round(turns) < 1) {
    w.push_back(name + internal::Format(" covers %.6g deg (%.4g turns)", span, turns) +
                ", not a whole number of turns: the literal mean and RMS are "
                "biased (the offset by up to 0.18 of the amplitude); the "
                "sine fit is not");
  }
  for (std::size_t i = 1; i < steps.size(); ++i) {
    const double d = std::abs(steps[i].angle_deg - steps[i - 1].angle_deg);
    if (std::abs(d - step) > 1e-6 * std::max(1.0, step)) {
      w.push_back(name + " has unevenly spaced angles (" +
                  internal::Format("%.6g deg where the typical step is %.6g deg", d, step) +
                  "): the literal mean and RMS weight the angles unevenly");
      break;
    }
  }
  return w;
}

}  // namespace magcal
