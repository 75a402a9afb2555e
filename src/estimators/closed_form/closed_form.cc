// The paper's closed-form constants (eqs 6-11), ComputeClosedForm: the
// input's checks, each sweep's constants (sweep_constants.cc), their
// combination per channel by eqs 8-11 and the design verdict; the enum strings.
#include "magcal/closed_form.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "estimators/closed_form/checks.h"
#include "estimators/closed_form/parts.h"
#include "internal/enum_table.h"
#include "internal/text_format.h"

namespace magcal {
namespace {
constexpr const char* kOverflowMessage =
    "the constants are not finite (input values near the largest double, "
    "1.8e308, are beyond what the closed form can process)";
// A channel amplitude below this fraction of the channel's offset is at the
// rounding level of the fit (identical samples give about 1e-16).
constexpr double kMinRelativeAmplitude = 1e-10;
// Below DBL_MIN / DBL_EPSILON (about 1e-292) the amplitude's subnormal
// steps have fewer than 52 significant bits.
constexpr double kMinAmplitude =
    std::numeric_limits<double>::min() / std::numeric_limits<double>::epsilon();

// Two angles closer than this (modulo 360 deg) are one turntable position.
constexpr double kSamePositionDeg = 1e-9;

// The number of distinct turntable positions among the steps' angles,
// modulo 360 deg: 0, 360 and 720 deg are one position, and a sine through
// fewer than 3 positions is not determined (the columns 1, cos, sin of the
// fit are then linearly dependent).
int DistinctPositions(const std::vector<Step>& steps) {
  std::vector<double> p;
  p.reserve(steps.size());
  for (const Step& s : steps) {
    double a = std::fmod(s.angle_deg, 360.0);
    if (a < 0.0) a += 360.0;
    p.push_back(a);
  }
  std::sort(p.begin(), p.end());
  int distinct = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (i == 0 || p[i] - p[i - 1] > kSamePositionDeg) ++distinct;
  }
  // 359.9999999999 and 0 are the same position too.
  if (distinct > 1 && p.front() + 360.0 - p.back() <= kSamePositionDeg) {
    --distinct;
  }
  return distinct;
}

bool AllFinite(const SweepConstants& c) {
  return c.offset.allFinite() && c.amplitude.allFinite() &&
         c.cos_coefficient.allFinite() && c.sin_coefficient.allFinite() &&
         c.residual_rms.allFinite();
}

constexpr internal::EnumName<ClosedFormMethod> kMethodNames[] = {
    {ClosedFormMethod::kLiteral, "literal"},
    {ClosedFormMethod::kSineFit, "sine_fit"},
};

constexpr internal::EnumName<ClosedFormStatus> kStatusNames[] = {
    {ClosedFormStatus::kNotRun, "not_run"},
    {ClosedFormStatus::kSuccess, "success"},
    {ClosedFormStatus::kTooFewSteps, "too_few_steps"},
    {ClosedFormStatus::kChannelNotTurning, "channel_not_turning"},
    {ClosedFormStatus::kSubnormal, "subnormal"},
    {ClosedFormStatus::kOverflow, "overflow"},
    {ClosedFormStatus::kAssumptionsViolated, "assumptions_violated"},
    {ClosedFormStatus::kWeak, "weak"},
};
}  // namespace

const char* ToString(ClosedFormMethod method) {
  return internal::NameOf(method, kMethodNames);
}

bool ClosedFormMethodFromString(const std::string& text,
                                ClosedFormMethod* method) {
  return internal::ValueOf(text, kMethodNames, method);
}

const char* ToString(ClosedFormStatus status) {
  return internal::NameOf(status, kStatusNames);
}

bool ClosedFormStatusFromString(const std::string& text,
                                ClosedFormStatus* status) {
  return internal::ValueOf(text, kStatusNames, status);
}

std::string ClosedFormResult::BriefReport() const {
  return std::string("Closed form (") + ToString(method) +
         "): " + ToString(status) + (IsSolutionUsable() ? "" : ": " + message);
}

const SweepConstants* ClosedFormResult::Find(Sweep sweep) const {
  for (const SweepConstants& s : sweeps) {
    if (s.sweep == sweep) return &s;
  }
  return nullptr;
}

namespace {

constexpr const char* kChannelNames = "xyz";

// Sets r's failure status and message; false, for the callers' early return.
bool Fail(ClosedFormResult* r, ClosedFormStatus status, std::string message) {
  r->status = status;
  r->message = std::move(message);
  return false;
}

// Non-finite step means or angles are bad input (ReadCsv never makes them;
// a Dataset built by hand may): std::invalid_argument naming the step.
void CheckInput(const Dataset& data) {
  if (data.kind != DataKind::kTurntable) {
    throw std::invalid_argument(
        "ComputeClosedForm: needs turntable data (sweep and angle columns)");
  }
  for (const Step& s : data.steps) {
    if (!s.mean.allFinite() || !std::isfinite(s.angle_deg)) {
      throw std::invalid_argument(
          std::string("ComputeClosedForm: the step of sweep ") +
          ToString(s.sweep) + internal::Format(" at angle %.17g deg", s.angle_deg) +
          (s.first_line > 0 ? " (line " + std::to_string(s.first_line) + ")"
                            : std::string()) +
          " has a non-finite angle or mean: expected finite numbers");
    }
  }
}

// The per-sweep constants of r->method in r->sweeps (with the literal
// form's warnings), and the sine fits of the same sweeps in *sine_fits:
// whether sweeps are comparable is judged on the sine-fit amplitudes, which
// stay unbiased where the literal RMS does not. False for a sweep with
// fewer than 3 steps.
bool ComputeSweepConstants(const Dataset& data, ClosedFormResult* r,
                           std::vector<SweepConstants>* sine_fits) {
  for (Sweep k : data.SweepsPresent()) {
    const std::vector<Step> steps = data.StepsOf(k);
    if (steps.size() < 3) {
      return Fail(r, ClosedFormStatus::kTooFewSteps,
                  std::string("sweep ") + ToString(k) + " has " +
                      std::to_string(steps.size()) +
                      " steps; at least 3 are needed");
    }
    sine_fits->push_back(SineFitSweepConstants(k, steps));
    if (r->method == ClosedFormMethod::kLiteral) {
      r->sweeps.push_back(LiteralSweepConstants(k, steps));
      for (std::string& w : LiteralAssumptionWarnings(k, steps)) {
        r->warnings.push_back({WarningCode::kLiteralAssumptions, std::move(w)});
      }
    } else {
      r->sweeps.push_back(sine_fits->back());
    }
  }
  return true;
}

// Every sweep has at least 3 distinct turntable positions and finite
// constants.
bool CheckSweepConstants(const Dataset& data, ClosedFormResult* r) {
  for (const SweepConstants& s : r->sweeps) {
    const int positions = DistinctPositions(data.StepsOf(s.sweep));
    if (positions < 3) {
      return Fail(r, ClosedFormStatus::kTooFewSteps,
                  std::string("sweep ") + ToString(s.sweep) + " has " +
                      std::to_string(s.steps) + " steps at only " +
                      std::to_string(positions) +
                      " distinct turntable position" +
                      (positions == 1 ? "" : "s") +
                      " (angles modulo 360 deg); at least 3 are needed");
    }
    if (!AllFinite(s)) {
      return Fail(r, ClosedFormStatus::kOverflow,
                  std::string("numerical overflow in sweep ") +
                      ToString(s.sweep) + ": " + kOverflowMessage);
    }
  }
  return true;
}

// One channel's eqs 8 and 9: its offsets and amplitudes averaged over the
// sweeps in which it turns (channel x turns in sweeps y and z).
struct ChannelAverage {
  double additive = 0.0;               // eq 8: -1/2 (b_xy0 + b_xz0)
  double amplitude = 0.0;              // eq 9: 1/2 (b_xyA + b_xzA)
  std::vector<double> sine_amplitudes;  // of the same sweeps, to compare them
  std::string used;                     // the sweeps' names, "yz"
};

ChannelAverage AverageOverTurningSweeps(
    int j, const std::vector<SweepConstants>& sweeps,
    const std::vector<SweepConstants>& sine_fits) {
  ChannelAverage a;
  // Halves summed (a channel turns in at most two sweeps; halving is
  // exact), so that two offsets near the largest double average to theirs.
  double offset_half_sum = 0.0, amp_half_sum = 0.0;
  for (std::size_t i = 0; i < sweeps.size(); ++i) {
    const SweepConstants& s = sweeps[i];
    if (SweepIndex(s.sweep) == j) continue;
    offset_half_sum += 0.5 * s.offset(j);
    amp_half_sum += 0.5 * s.amplitude(j);
    a.sine_amplitudes.push_back(sine_fits[i].amplitude(j));
    a.used += ToString(s.sweep);
  }
  if (a.sine_amplitudes.empty()) return a;
  const double factor = 2.0 / static_cast<double>(a.sine_amplitudes.size());
  a.additive = -offset_half_sum * factor;  // eq 8
  a.amplitude = amp_half_sum * factor;     // eq 9
  return a;
}

// A channel's sine-fit amplitudes in its two sweeps: their difference over
// their mean (0 with one sweep).
double AmplitudeSpread(const ChannelAverage& a) {
  const std::vector<double>& amps = a.sine_amplitudes;
  if (amps.size() != 2) return 0.0;
  return std::abs(amps[0] - amps[1]) / (0.5 * (amps[0] + amps[1]));
}

// The warning that eqs 8-9 rest on one sweep, or on two sweeps whose
// amplitudes differ by more than 2 %; empty when neither.
std::string ComparabilityWarning(int j, const ChannelAverage& a) {
  const std::string channel = std::string("channel ") + kChannelNames[j];
  const std::vector<double>& amps = a.sine_amplitudes;
  if (amps.size() == 1) {
    return channel + " turns only in sweep " + a.used +
           ": eqs 8-9 average over one sweep, not two";
  }
  const double spread = AmplitudeSpread(a);
  if (!(spread > 0.02)) return std::string();
  return channel + "'s amplitude differs by " + internal::Format("%.3g %%", 100.0 * spread) +
         " between sweeps " + a.used[0] + " and " + a.used[1] +
         ": the sweeps are not comparable (the turntable axis pointed in "
         "different directions, or the field changed)";
}

// The sweeps' amplitudes of each channel and the sweeps' lengths against
// the form's limits: kWeak with the reason where either is beyond them.
void JudgeDesign(const std::vector<SweepConstants>& sine_fits,
                 const ClosedFormOptions& options, ClosedFormResult* r) {
  std::string why;
  for (const SweepConstants& s : sine_fits) {
    if (s.design_std_ratio > options.max_design_std_ratio) {
      why = std::string("sweep ") + ToString(s.sweep) +
            internal::Format(" spans %.4g deg, too short for its sinusoid: ", s.span_deg) +
            internal::Format("its offset's standard error is %.3g times ", s.design_std_ratio) +
            internal::Format("what whole turns give (above %.3g)", options.max_design_std_ratio);
      break;
    }
  }
  for (int j = 0; j < 3 && why.empty(); ++j) {
    const ChannelAverage a = AverageOverTurningSweeps(j, r->sweeps, sine_fits);
    const double spread = AmplitudeSpread(a);
    if (spread > options.max_amplitude_spread) {
      why = std::string("channel ") + kChannelNames[j] + "'s amplitude differs by " +
            internal::Format("%.3g %%", 100.0 * spread) + " between sweeps " + a.used[0] + " and " +
            a.used[1] + internal::Format(" (above %.3g %%)", 100.0 * options.max_amplitude_spread) +
            ": eq 11's relative scales are off by as much";
    }
  }
  if (why.empty()) return;
  r->status = ClosedFormStatus::kWeak;
  r->message = "weak: " + why + "; the constants start the fits, they are not a calibration";
}

// Channel j's averaged constants are finite and its amplitude neither at the
// rounding level of its offset nor subnormal: a channel that does not turn
// has an m_jj (eq 11) of noise.
bool CheckChannel(int j, ClosedFormResult* r) {
  const std::string channel = std::string("channel ") + kChannelNames[j];
  const double additive = r->additive(j);
  const double amplitude = r->channel_amplitude(j);
  if (!std::isfinite(additive) || !std::isfinite(amplitude)) {
    return Fail(r, ClosedFormStatus::kOverflow,
                std::string("numerical overflow in eqs 8-9, channel ") +
                    kChannelNames[j] + ": " + kOverflowMessage);
  }
  if (!(amplitude > kMinRelativeAmplitude * std::abs(additive))) {
    return Fail(r, ClosedFormStatus::kChannelNotTurning,
                channel + internal::Format(" does not change in the sweeps in which it "
                              "should turn (amplitude %.3g, at the rounding "
                              "level of its offset %.3g)",
                              amplitude, std::abs(additive)));
  }
  if (!(amplitude >= kMinAmplitude)) {
    return Fail(r, ClosedFormStatus::kSubnormal,
                channel + internal::Format("'s amplitude %.3g is below %.3g, where doubles "
                              "lose precision (subnormal numbers): rescale "
                              "the input",
                              amplitude, kMinAmplitude));
  }
  return true;
}

// eqs 8-9 for channel j into r, with its warnings and checks.
bool CombineChannel(int j, const std::vector<SweepConstants>& sine_fits,
                    ClosedFormResult* r) {
  const ChannelAverage a = AverageOverTurningSweeps(j, r->sweeps, sine_fits);
  if (a.sine_amplitudes.empty()) {
    return Fail(r, ClosedFormStatus::kChannelNotTurning,
                std::string("channel ") + kChannelNames[j] +
                    " turns in no sweep of the data: sweeps about at least "
                    "two axes are needed");
  }
  r->additive(j) = a.additive;
  r->channel_amplitude(j) = a.amplitude;
  std::string warning = ComparabilityWarning(j, a);
  if (!warning.empty())
    r->warnings.push_back({WarningCode::kSweepsDiffer, std::move(warning)});
  return CheckChannel(j, r);
}

// eqs 10-11, m_jj = A_min / A_jj, and the calibration B = M (b - o) with
// M = s diag(m), s such that the RMS of |M (b - o)| over the step means is
// the field (1 when not given).
void ApplyMultiplicative(const Dataset& data, const ClosedFormOptions& options,
                         ClosedFormResult* r) {
  const double a_min = r->channel_amplitude.minCoeff();  // eq 10
  r->multiplicative = r->channel_amplitude.cwiseInverse() * a_min;  // eq 11
  r->calibration.offset = -r->additive;
  r->field_given = options.field_magnitude > 0.0;
  r->field_magnitude = r->field_given ? options.field_magnitude : 1.0;
  // The RMS scaled by the largest norm, so that squares cannot overflow.
  Eigen::VectorXd norms(static_cast<Eigen::Index>(data.steps.size()));
  for (std::size_t i = 0; i < data.steps.size(); ++i) {
    norms(static_cast<Eigen::Index>(i)) =
        (r->multiplicative.asDiagonal() * (data.steps[i].mean - r->calibration.offset))
            .stableNorm();
  }
  const double rms = internal::ScaledRms(norms);
  r->calibration.matrix = (r->field_magnitude / rms) * r->multiplicative.asDiagonal().toDenseMatrix();
  bool finite = r->additive.allFinite() && r->channel_amplitude.allFinite() &&
                r->multiplicative.allFinite() && r->calibration.matrix.allFinite() &&
                rms > 0.0;
  for (const SweepConstants& s : r->sweeps) finite = finite && AllFinite(s);
  if (!finite) {
    Fail(r, ClosedFormStatus::kOverflow,
         std::string("numerical overflow: ") + kOverflowMessage);
  }
}

}  // namespace

ClosedFormResult ComputeClosedForm(const Dataset& data,
                                   ClosedFormMethod method,
                                   const ClosedFormOptions& options) {
  CheckInput(data);
  ClosedFormResult r;
  r.method = method;
  r.status = ClosedFormStatus::kSuccess;
  r.message = "ok";
  std::vector<SweepConstants> sine_fits;
  if (!ComputeSweepConstants(data, &r, &sine_fits) ||
      !CheckSweepConstants(data, &r)) {
    return r;
  }
  for (int j = 0; j < 3; ++j) {
    if (!CombineChannel(j, sine_fits, &r)) return r;
  }
  ApplyMultiplicative(data, options, &r);
  if (r.status != ClosedFormStatus::kSuccess) return r;
  internal::CheckClosedFormAssumptions(data, sine_fits, options, &r);
  if (r.status == ClosedFormStatus::kSuccess) JudgeDesign(sine_fits, options, &r);
  return r;
}

}  // namespace magcal
