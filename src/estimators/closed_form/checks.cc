// The closed form's assumption checks: per channel the two sweeps' offsets
// against their noise, and the axial wobble (magcal/closed_form.h).
#include "estimators/closed_form/checks.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include <Eigen/LU>

#include "magcal/units.h"
#include "internal/text_format.h"

namespace magcal::internal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kChannelNames = "xyz";
// Standard errors are at least this fraction of the channel's largest
// |offset| or amplitude: the rounding level of noise-free data.
constexpr double kRoundingFloor = 1e-9;

// One sweep's noise per channel: the standard errors of its sine fit's
// offset and amplitude, the RMS of its step means about their mean and the
// RMS of the step noise.
struct SweepNoise {
  Eigen::Vector3d offset_se = Eigen::Vector3d::Constant(kNaN);
  Eigen::Vector3d amplitude_se = Eigen::Vector3d::Constant(kNaN);
  Eigen::Vector3d rms_about_mean = Eigen::Vector3d::Constant(kNaN);
  Eigen::Vector3d noise_rms = Eigen::Vector3d::Constant(kNaN);
  int steps = 0;
  long degrees_of_freedom = 0;  // of the noise estimate
};

// Per channel the largest |c_jk| or A_jk over the sweeps.
Eigen::Vector3d ChannelSizes(const std::vector<SweepConstants>& fits) {
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  for (const SweepConstants& f : fits) {
    size = size.cwiseMax(f.offset.cwiseAbs()).cwiseMax(f.amplitude);
  }
  return size;
}

// A power of two near each channel's size (exact in floating point), so
// that the squares below cannot overflow for readings near the largest
// double.
Eigen::Vector3d ChannelScales(const Eigen::Vector3d& size) {
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  for (int j = 0; j < 3; ++j) {
    if (size(j) > 0.0 && std::isfinite(size(j))) {
      scale(j) = std::ldexp(1.0, std::ilogb(size(j)));
    }
  }
  return scale;
}

// sigma_ij^2 / scale_j^2, the noise variance of step mean i of channel j:
// stddev^2 / count when every step has at least 2 samples (sum_i (count_i -
// 1) degrees of freedom), else the sine fit's residual variance
// N rms^2 / (N - 3) for every step (N - 3 degrees of freedom; NaN for N = 3).
Eigen::MatrixXd StepVariances(const std::vector<Step>& steps,
                              const SweepConstants& fit,
                              const Eigen::Vector3d& scale, long* dof) {
  const auto n = static_cast<Eigen::Index>(steps.size());
  const bool within = std::all_of(steps.begin(), steps.end(),
                                  [](const Step& s) { return s.count >= 2; });
  *dof = static_cast<long>(n) - 3;
  if (within) {
    *dof = 0;
    for (const Step& s : steps) *dof += s.count - 1;
  }
  Eigen::MatrixXd v(n, 3);
  for (int j = 0; j < 3; ++j) {
    const double r = fit.residual_rms(j) / scale(j);
    const double pooled =
        n > 3 ? r * r * static_cast<double>(n) / static_cast<double>(n - 3)
              : kNaN;
    for (Eigen::Index i = 0; i < n; ++i) {
      const Step& s = steps[static_cast<std::size_t>(i)];
      const double sd = s.stddev(j) / scale(j);
      v(i, j) = within ? sd * sd / static_cast<double>(s.count) : pooled;
    }
  }
  return v;
}

// The standard errors of the sine fit c + u cos + v sin of one sweep: with
// P = (A^T A)^-1 the covariance of (c, u, v) is P (sum_i sigma_i^2 a_i
// a_i^T) P; the amplitude's variance by the delta method, gradient
// (0, u, v) / A.
SweepNoise SineFitNoise(const std::vector<Step>& steps,
                        const SweepConstants& fit,
                        const Eigen::Vector3d& scale) {
  SweepNoise s;
  const auto n = static_cast<Eigen::Index>(steps.size());
  s.steps = static_cast<int>(n);
  Eigen::MatrixXd a(n, 3);
  Eigen::MatrixXd y(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Step& st = steps[static_cast<std::size_t>(i)];
    const double t = st.angle_deg * kDegToRad;
    a.row(i) << 1.0, std::cos(t), std::sin(t);
    y.row(i) = st.mean.cwiseQuotient(scale).transpose();
  }
  const Eigen::Matrix3d p = (a.transpose() * a).inverse();
  const Eigen::MatrixXd var = StepVariances(steps, fit, scale, &s.degrees_of_freedom);
  for (int j = 0; j < 3; ++j) {
    const Eigen::Matrix3d cov =
        p * (a.transpose() * var.col(j).asDiagonal() * a) * p;
    const double u = fit.cos_coefficient(j) / scale(j);
    const double v = fit.sin_coefficient(j) / scale(j);
    const double amp = std::hypot(u, v);
    const Eigen::Vector3d g = amp > 0.0 ? Eigen::Vector3d(0.0, u / amp, v / amp)
                                        : Eigen::Vector3d(0.0, 1.0, 0.0);
    s.offset_se(j) = std::sqrt(cov(0, 0)) * scale(j);
    s.amplitude_se(j) = std::sqrt(g.dot(cov * g)) * scale(j);
    s.noise_rms(j) = std::sqrt(var.col(j).mean()) * scale(j);
    const Eigen::VectorXd centred =
        y.col(j).array() - y.col(j).mean();
    s.rms_about_mean(j) =
        std::sqrt(centred.squaredNorm() / static_cast<double>(n)) * scale(j);
  }
  return s;
}

// The indices of the sweeps in which channel j turns, and of sweep j (-1:
// absent).
struct ChannelSweeps {
  std::vector<std::size_t> turning;
  int axial = -1;
};

ChannelSweeps SweepsOfChannel(int j, const std::vector<SweepConstants>& fits) {
  ChannelSweeps c;
  for (std::size_t i = 0; i < fits.size(); ++i) {
    if (SweepIndex(fits[i].sweep) == j) {
      c.axial = static_cast<int>(i);
    } else {
      c.turning.push_back(i);
    }
  }
  return c;
}

// The turning sweeps' offsets and their disagreement, eq 8's offset and the
// mean amplitude with their standard errors (at least `floor`).
struct TurningEstimates {
  double offset = 0.0;     // eq 8's, -additive
  double amplitude = 0.0;  // eq 9's, sine-fit A
  double disagreement = 0.0;
};

TurningEstimates TurningChecks(int j, const ChannelSweeps& sweeps,
                               const std::vector<SweepConstants>& fits,
                               const std::vector<SweepNoise>& noise,
                               double floor, ChannelCheck* c) {
  TurningEstimates e;
  const std::size_t count = std::min<std::size_t>(sweeps.turning.size(), 2);
  Eigen::Vector2d amp_se = Eigen::Vector2d::Zero();
  c->noise_degrees_of_freedom = std::numeric_limits<long>::max();
  for (std::size_t m = 0; m < count; ++m) {
    const std::size_t i = sweeps.turning[m];
    const Eigen::Index k = static_cast<Eigen::Index>(m);
    c->sweeps[m] = fits[i].sweep;
    c->offset_estimate(k) = fits[i].offset(j);
    c->offset_standard_error(k) = std::max(noise[i].offset_se(j), floor);
    e.offset += fits[i].offset(j) / static_cast<double>(count);
    e.amplitude += fits[i].amplitude(j) / static_cast<double>(count);
    amp_se(k) = std::max(noise[i].amplitude_se(j), floor);
    c->noise_degrees_of_freedom =
        std::min(c->noise_degrees_of_freedom, noise[i].degrees_of_freedom);
  }
  c->amplitude_sigma =
      e.amplitude / (std::hypot(amp_se(0), amp_se(1)) / static_cast<double>(count));
  if (count == 2) {
    e.disagreement = c->offset_estimate(0) - c->offset_estimate(1);
    const double sd =
        std::hypot(c->offset_standard_error(0), c->offset_standard_error(1));
    c->disagreement_sigma = std::abs(e.disagreement) / sd;
    c->additive_standard_error = sd / 2.0;
  } else {
    c->additive_standard_error = c->offset_standard_error(0);
  }
  return e;
}

// The wobble of channel j in sweep j against its noise, the axial reading
// a_j and the error of eq 8 they imply (magcal/closed_form.h).
void AxialChecks(int j, const SweepConstants& axial_fit,
                 const SweepNoise& noise, const TurningEstimates& e,
                 bool two_sweeps, double floor, ChannelCheck* c) {
  const double n = static_cast<double>(noise.steps);
  c->noise_degrees_of_freedom =
      std::min(c->noise_degrees_of_freedom, noise.degrees_of_freedom);
  c->axial_wobble_rms = noise.rms_about_mean(j);
  c->axial_noise_rms = std::max(noise.noise_rms(j), floor);
  const double ratio = c->axial_wobble_rms / c->axial_noise_rms;
  c->axial_wobble_ratio = ratio;
  // N rms^2 / sigma^2 is chi-square with N - 1 degrees of freedom.
  c->axial_wobble_z = (n * ratio * ratio - (n - 1.0)) / std::sqrt(2.0 * (n - 1.0));
  c->axial_field = axial_fit.offset(j) - e.offset;
  c->axial_field_standard_error = std::hypot(
      std::max(noise.offset_se(j), floor), c->additive_standard_error);
  c->field_angle_deg = std::atan2(std::abs(c->axial_field), e.amplitude) * kRadToDeg;
  // E[rms^2] = A_w^2 / 2 + sigma^2 (N - 1) / N (docs/MATH.md section 2.8).
  const double wobble_amplitude =
      c->axial_noise_rms *
      std::sqrt(2.0 * std::max(ratio * ratio - (n - 1.0) / n, 0.0));
  const double kappa_a = wobble_amplitude / e.amplitude * std::abs(c->axial_field);
  if (!two_sweeps) {
    c->implied_offset_error = kappa_a;
    c->implied_offset_error_bound = kappa_a;
    return;
  }
  // |e| = sqrt(2 Q - d^2) / 2, scaled by the larger term against overflow.
  const double m = std::max(kappa_a, std::abs(e.disagreement));
  const double q = m > 0.0 ? kappa_a / m : 0.0, d = m > 0.0 ? e.disagreement / m : 0.0;
  c->implied_offset_error = m * std::sqrt(std::max(2.0 * q * q - d * d, 0.0)) / 2.0;
  c->implied_offset_error_bound = kappa_a / std::sqrt(2.0);
}

// The checks of channel j.
ChannelCheck CheckChannel(int j, const std::vector<SweepConstants>& fits,
                          const std::vector<SweepNoise>& noise, double floor) {
  ChannelCheck c;
  const ChannelSweeps sweeps = SweepsOfChannel(j, fits);
  if (sweeps.turning.empty()) return c;
  const TurningEstimates e = TurningChecks(j, sweeps, fits, noise, floor, &c);
  if (sweeps.axial >= 0) {
    const std::size_t i = static_cast<std::size_t>(sweeps.axial);
    AxialChecks(j, fits[i], noise[i], e, sweeps.turning.size() >= 2, floor, &c);
  }
  return c;
}

// The channel whose axial reading a_i is the most standard errors from its
// offset (the field along the axis is common to all sweeps); -1 if none is
// beyond `threshold`.
int MostAxialField(const std::array<ChannelCheck, 3>& checks, double threshold) {
  int best = -1;
  double best_z = threshold;
  for (int i = 0; i < 3; ++i) {
    const double z =
        std::abs(checks[i].axial_field) / checks[i].axial_field_standard_error;
    if (z > best_z) {
      best = i;
      best_z = z;
    }
  }
  return best;
}

// Why channel j's check failed: the field along the axis, with a sensor off
// the fixture if the axial channel wobbles; else sweeps not comparable.
std::string Cause(int j, const std::array<ChannelCheck, 3>& checks,
                  const ClosedFormOptions& options) {
  const int axial = MostAxialField(checks, options.max_disagreement_sigma);
  if (axial < 0) {
    return "the sweeps are not comparable: the offset or the field changed "
           "between them (drift, a magnetic object moved), the turntable "
           "axis pointed differently, or the channel responds nonlinearly";
  }
  std::string cause = Format(
      "the field is %.3g deg out of the plane across the turntable axis (the "
      "axis is not horizontal, or not magnetic east-west: the field is not "
      "across it)",
      checks[axial].field_angle_deg);
  const ChannelCheck& c = checks[j];
  if (c.axial_wobble_z > options.min_wobble_sigma) {
    cause += Format(", and the sensor's axes are off the fixture's "
                 "(misalignment or non-orthogonality: channel %c wobbles in "
                 "sweep %c at %.3g times its noise)",
                 kChannelNames[j], kChannelNames[j], c.axial_wobble_ratio);
  } else {
    cause += ", seen through the sensor's cross terms (misalignment or "
             "non-orthogonality)";
  }
  return cause;
}

// The size of eq 8's error: from the wobble where it is significant, else
// half the disagreement.
std::string ErrorSize(const ChannelCheck& c, const ClosedFormOptions& options) {
  if (c.axial_wobble_z > options.min_wobble_sigma) {
    return Format("eq 8's additive constant is off by about %.3g (at most %.3g)",
               c.implied_offset_error, c.implied_offset_error_bound);
  }
  return Format("eq 8's additive constant is off by up to about %.3g (half "
             "the disagreement)",
             std::abs(c.offset_estimate(0) - c.offset_estimate(1)) / 2.0);
}

// The warning of channel j's failed check; empty when it passes.
std::string ChannelWarning(int j, const std::array<ChannelCheck, 3>& checks,
                           const ClosedFormOptions& options) {
  const ChannelCheck& c = checks[j];
  const std::string channel = std::string("channel ") + kChannelNames[j];
  if (c.noise_degrees_of_freedom < options.min_noise_degrees_of_freedom) {
    return std::string();
  }
  if (c.disagreement_sigma > options.max_disagreement_sigma) {
    return channel +
           Format(": sweeps %s and %s give offsets %.4g and %.4g (standard "
               "errors %.2g, %.2g), %.3g standard errors apart: ",
               ToString(c.sweeps[0]), ToString(c.sweeps[1]),
               c.offset_estimate(0), c.offset_estimate(1),
               c.offset_standard_error(0), c.offset_standard_error(1),
               c.disagreement_sigma) +
           Cause(j, checks, options) + "; " + ErrorSize(c, options);
  }
  if (c.axial_wobble_z > options.min_wobble_sigma &&
      c.implied_offset_error >
          options.max_implied_error_sigma * c.additive_standard_error) {
    return channel +
           Format(": its wobble in sweep %c (%.3g times its noise) and its axial "
               "reading %.4g (%.3g standard errors from its offset) imply that ",
               kChannelNames[j], c.axial_wobble_ratio, c.axial_field,
               std::abs(c.axial_field) / c.axial_field_standard_error) +
           ErrorSize(c, options) +
           Format(", %.3g standard errors: ",
               c.implied_offset_error / c.additive_standard_error) +
           Cause(j, checks, options);
  }
  return std::string();
}

}  // namespace

void CheckClosedFormAssumptions(const Dataset& data,
                                const std::vector<SweepConstants>& sine_fits,
                                const ClosedFormOptions& options,
                                ClosedFormResult* r) {
  if (r->status != ClosedFormStatus::kSuccess) return;
  const Eigen::Vector3d size = ChannelSizes(sine_fits);
  const Eigen::Vector3d scale = ChannelScales(size);
  std::vector<SweepNoise> noise;
  for (const SweepConstants& f : sine_fits) {
    noise.push_back(SineFitNoise(data.StepsOf(f.sweep), f, scale));
  }
  for (int j = 0; j < 3; ++j) {
    r->checks[j] = CheckChannel(j, sine_fits, noise, kRoundingFloor * size(j));
  }
  for (int j = 0; j < 3; ++j) {
    const ChannelCheck& c = r->checks[j];
    if (c.noise_degrees_of_freedom >= options.min_noise_degrees_of_freedom &&
        c.amplitude_sigma < options.min_amplitude_sigma) {
      r->status = ClosedFormStatus::kChannelNotTurning;
      r->message =
          std::string("channel ") + kChannelNames[j] +
          Format(" does not turn above its noise (amplitude %.3g standard "
              "errors, fewer than %.3g): the field lies (nearly) along the "
              "turntable axis",
              c.amplitude_sigma, options.min_amplitude_sigma);
      return;
    }
  }
  for (int j = 0; j < 3; ++j) {
    std::string w = ChannelWarning(j, r->checks, options);
    if (!w.empty()) r->assumption_warnings.push_back(std::move(w));
  }
  if (!r->assumption_warnings.empty()) {
    r->status = ClosedFormStatus::kAssumptionsViolated;
    r->message = "the closed form's assumptions fail: " + r->assumption_warnings[0];
  }
}

}  // namespace magcal::internal
