#include "magcal/closed_form.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <Eigen/QR>

namespace magcal {
namespace {
constexpr double kDegToRad = M_PI / 180.0;

std::string Fmt(const char* format, double a, double b = 0.0) {
  char buf[128];
  std::snprintf(buf, sizeof buf, format, a, b);
  return buf;
}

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

double Span(const std::vector<Step>& steps) {
  if (steps.empty()) return 0.0;
  return std::abs(steps.back().angle_deg - steps.front().angle_deg) +
         TypicalStep(steps);
}
}  // namespace

const char* ToString(ClosedFormMethod method) {
  return method == ClosedFormMethod::kLiteral ? "literal" : "sine_fit";
}

const SweepConstants* ClosedFormResult::Find(Sweep sweep) const {
  for (const SweepConstants& s : sweeps) {
    if (s.sweep == sweep) return &s;
  }
  return nullptr;
}

SweepConstants LiteralSweepConstants(Sweep sweep,
                                     const std::vector<Step>& steps) {
  SweepConstants c;
  c.sweep = sweep;
  c.steps = static_cast<int>(steps.size());
  c.span_deg = Span(steps);
  if (steps.empty()) return c;
  const double n = static_cast<double>(steps.size());
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Step& s : steps) sum += s.mean;
  c.offset = sum / n;  // eq 6: b_jk0 = 1/N sum_i b_jki
  Eigen::Vector3d sq = Eigen::Vector3d::Zero();
  for (const Step& s : steps) sq += (s.mean - c.offset).cwiseAbs2();
  c.amplitude = (sq / n).cwiseSqrt();  // eq 7: b_jkA = sqrt(1/N sum (b - b0)^2)
  return c;
}

SweepConstants SineFitSweepConstants(Sweep sweep,
                                     const std::vector<Step>& steps) {
  SweepConstants c;
  c.sweep = sweep;
  c.steps = static_cast<int>(steps.size());
  c.span_deg = Span(steps);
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
  // IEEE Std 1057 three-parameter fit: b = c + u cos(theta) + v sin(theta).
  const Eigen::MatrixXd x = a.colPivHouseholderQr().solve(y);
  for (int j = 0; j < 3; ++j) {
    c.offset(j) = x(0, j);
    c.cos_coefficient(j) = x(1, j);
    c.sin_coefficient(j) = x(2, j);
    c.amplitude(j) = std::hypot(x(1, j), x(2, j));
  }
  const Eigen::MatrixXd r = y - a * x;
  for (int j = 0; j < 3; ++j) {
    c.residual_rms(j) = std::sqrt(r.col(j).squaredNorm() / static_cast<double>(n));
  }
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
                Fmt("%.6g and %.6g deg", steps.front().angle_deg,
                    steps.back().angle_deg) +
                "): the literal mean and RMS count that angle twice");
    return w;
  }
  const double span = covered + step;
  const double turns = span / 360.0;
  if (std::abs(turns - std::round(turns)) > 1e-6 || std::round(turns) < 1) {
    w.push_back(name + Fmt(" covers %.6g deg (%.4g turns)", span, turns) +
                ", not a whole number of turns: the literal mean and RMS are "
                "biased (the offset by up to 0.18 of the amplitude); the "
                "sine fit is not");
  }
  for (std::size_t i = 1; i < steps.size(); ++i) {
    const double d = std::abs(steps[i].angle_deg - steps[i - 1].angle_deg);
    if (std::abs(d - step) > 1e-6 * std::max(1.0, step)) {
      w.push_back(name + " has unevenly spaced angles (" +
                  Fmt("%.6g deg where the typical step is %.6g deg", d, step) +
                  "): the literal mean and RMS weight the angles unevenly");
      break;
    }
  }
  return w;
}

ClosedFormResult ComputeClosedForm(const Dataset& data,
                                   ClosedFormMethod method) {
  if (data.kind != DataKind::kTurntable) {
    throw std::invalid_argument(
        "ComputeClosedForm: needs turntable data (sweep and angle columns)");
  }
  ClosedFormResult r;
  r.method = method;
  // Whether sweeps are comparable is judged on the sine-fit amplitudes,
  // which stay unbiased where the literal RMS does not.
  std::vector<SweepConstants> sine_fits;
  for (Sweep k : data.SweepsPresent()) {
    const std::vector<Step> steps = data.StepsOf(k);
    if (steps.size() < 3) {
      r.failure = std::string("sweep ") + ToString(k) + " has " +
                  std::to_string(steps.size()) + " steps; at least 3 are needed";
      return r;
    }
    sine_fits.push_back(SineFitSweepConstants(k, steps));
    if (method == ClosedFormMethod::kLiteral) {
      r.sweeps.push_back(LiteralSweepConstants(k, steps));
      for (std::string& w : LiteralAssumptionWarnings(k, steps)) {
        r.warnings.push_back(std::move(w));
      }
    } else {
      r.sweeps.push_back(sine_fits.back());
    }
  }
  // eqs 8 and 9: each channel averaged over the sweeps in which it turns
  // (channel x turns in sweeps y and z).
  const char* names = "xyz";
  for (int j = 0; j < 3; ++j) {
    double offset_sum = 0.0, amp_sum = 0.0;
    std::vector<double> amps;  // sine-fit amplitudes, for the comparison
    std::string used;
    for (std::size_t i = 0; i < r.sweeps.size(); ++i) {
      const SweepConstants& s = r.sweeps[i];
      if (SweepIndex(s.sweep) == j) continue;
      offset_sum += s.offset(j);
      amp_sum += s.amplitude(j);
      amps.push_back(sine_fits[i].amplitude(j));
      used += ToString(s.sweep);
    }
    if (amps.empty()) {
      r.failure = std::string("channel ") + names[j] +
                  " turns in no sweep of the data: sweeps about at least two "
                  "axes are needed";
      return r;
    }
    const double count = static_cast<double>(amps.size());
    r.additive(j) = -offset_sum / count;        // eq 8
    r.channel_amplitude(j) = amp_sum / count;   // eq 9
    if (amps.size() == 1) {
      r.warnings.push_back(std::string("channel ") + names[j] +
                           " turns only in sweep " + used +
                           ": eqs 8-9 average over one sweep, not two");
    } else {
      const double spread =
          std::abs(amps[0] - amps[1]) / (0.5 * (amps[0] + amps[1]));
      if (spread > 0.02) {
        r.warnings.push_back(
            std::string("channel ") + names[j] + "'s amplitude differs by " +
            Fmt("%.3g %%", 100.0 * spread) + " between sweeps " + used[0] +
            " and " + used[1] +
            ": the sweeps are not comparable (the turntable axis pointed in "
            "different directions, or the field changed)");
      }
    }
    if (!(r.channel_amplitude(j) > 0.0)) {
      r.failure = std::string("channel ") + names[j] +
                  " does not change in the sweeps in which it should turn";
      return r;
    }
  }
  const double a_min = r.channel_amplitude.minCoeff();  // eq 10
  r.multiplicative = r.channel_amplitude.cwiseInverse() * a_min;  // eq 11
  r.calibration.matrix = r.multiplicative.asDiagonal();
  r.calibration.offset = -r.additive;
  return r;
}

}  // namespace magcal
