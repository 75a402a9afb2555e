// The paper's closed-form constants (eqs 6-11), in two forms
// (docs/MATH.md sections 2.6-2.8):
//   kLiteral  eqs 6-11 as written: per sweep and channel the mean (eq 6) and
//             the RMS about the mean (eq 7) of the step means. Right only over
//             whole turns with no repeated end point.
//   kSineFit  per sweep and channel the three-parameter fit of IEEE Std 1057,
//             c + u cos(theta) + v sin(theta) against the known angle:
//             unbiased for any sweep length.
// Both combine the sweeps by eqs 8-11. The checks of the form's own
// assumptions (ClosedFormOptions, ChannelCheck; section 2.8): two sweeps that
// disagree on a channel's offset, or an axial channel that wobbles with a
// field along the axis, and the error of eq 8 they imply. Standard errors
// come from the step noise (section 2.7), at least 1e-9 of the channel's
// |offset| + amplitude.
#ifndef MAGCAL_CLOSED_FORM_H_
#define MAGCAL_CLOSED_FORM_H_

#include <Eigen/Core>
#include <array>
#include <limits>
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/sweep_data.h"
#include "magcal/warning.h"

namespace magcal {

enum class ClosedFormMethod { kLiteral, kSineFit };
const char* ToString(ClosedFormMethod method);  // "literal", "sine_fit"
bool ClosedFormMethodFromString(const std::string& text,
                                ClosedFormMethod* method);

enum class ClosedFormStatus {
  kNotRun,            // ComputeClosedForm was not called
  kSuccess,
  kTooFewSteps,       // a sweep with < 3 steps or < 3 distinct positions
  kChannelNotTurning, // a channel turns in no sweep, or does not change
  kSubnormal,         // a channel amplitude in the subnormal range
  kOverflow,          // a numerical overflow
  // The constants are computed but the form's assumptions fail
  // (ClosedFormResult::assumption_warnings say which and how much): not a
  // calibration.
  kAssumptionsViolated,
  // The constants are computed, but they do not determine the calibration
  // within what the form assumes: a channel's amplitudes in its two sweeps
  // differ by more than ClosedFormOptions::max_amplitude_spread, or a sweep
  // is too short for its sinusoid (SweepConstants::design_std_ratio above
  // ClosedFormOptions::max_design_std_ratio). A start, not a calibration.
  kWeak,
};
const char* ToString(ClosedFormStatus status);  // "success", ...
bool ClosedFormStatusFromString(const std::string& text,
                                ClosedFormStatus* status);

// The thresholds of the assumption checks (see the top of this file).
struct ClosedFormOptions {
  // The two sweeps' offsets of a channel disagree when they differ by more
  // than this many standard errors of their difference. Noise alone gives
  // |N(0, 1)|: beyond 5 with probability 5.7e-7 per channel.
  double max_disagreement_sigma = 5.0;
  // The error of eq 8 implied by an axial wobble together with a field along
  // the axis fails the check above this many standard errors of the
  // additive constant (only when the wobble itself is significant, below).
  double max_implied_error_sigma = 5.0;
  // The axial channel wobbles when z = (N rms^2 / noise^2 - (N - 1)) /
  // sqrt(2 (N - 1)) (rms about the mean against the noise: the chi-square
  // statistic of N steps, about N(0, 1) without a wobble) exceeds this.
  double min_wobble_sigma = 5.0;
  // A channel turns when its amplitude is at least this many standard
  // errors; else the field lies (nearly) along the axis (kChannelNotTurning).
  double min_amplitude_sigma = 5.0;
  // The checks fail only where the step noise of every sweep involved rests
  // on at least this many degrees of freedom: with fewer, a standard error
  // is itself too uncertain for a test at 5 of them (Student's t with 20
  // degrees of freedom exceeds 5 with probability 7e-5, with 1 with 0.13).
  long min_noise_degrees_of_freedom = 20;
  // Eq 11 makes the channels' amplitudes equal, relative to the smallest;
  // the calibration maps onto this field magnitude (0: not given, 1 as the
  // other estimators do), scaled so that the RMS of |M (b - o)| over the
  // step means is F.
  double field_magnitude = 0.0;
  // The relative difference of a channel's sine-fit amplitudes in its two
  // sweeps above which the sweeps are not comparable (the form is weak):
  // eq 11's relative scales would be off by that much.
  double max_amplitude_spread = 0.02;
  // A sweep's offset standard error over what the same steps spread over
  // whole turns give, above which the form is weak (30, as the fits').
  double max_design_std_ratio = 30.0;
};

// The per-sweep constants of one sweep, per channel j = x, y, z.
struct SweepConstants {
  Sweep sweep = Sweep::kNone;
  int steps = 0;
  double span_deg = 0.0;  // last angle - first angle + step
  // The sine fit's offset standard error over what the same number of steps
  // spread over whole turns give, sqrt(N P_00) with P = (A^T A)^-1 of the
  // design [1 cos(theta) sin(theta)]: 1 on whole turns, 2.3 on a half turn,
  // 10 on 90 deg, 97 on 30 deg.
  double design_std_ratio = 1.0;
  // Literal: mean (eq 6). Sine fit: c.
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  // Literal: RMS about the mean (eq 7), A / sqrt(2) on whole turns.
  // Sine fit: the amplitude A = sqrt(u^2 + v^2).
  Eigen::Vector3d amplitude = Eigen::Vector3d::Zero();
  // Sine fit only: b_j = c_j + u_j cos(theta) + v_j sin(theta).
  Eigen::Vector3d cos_coefficient = Eigen::Vector3d::Zero();
  Eigen::Vector3d sin_coefficient = Eigen::Vector3d::Zero();
  // Sine fit only: RMS of the fit residual per channel.
  Eigen::Vector3d residual_rms = Eigen::Vector3d::Zero();

  // Sine fit only: the fitted reading at `angle_deg`,
  // c + u cos(theta) + v sin(theta).
  Eigen::Vector3d SineFitAt(double angle_deg) const;
};

// The assumption checks of one channel j, from the sine fits (for both
// forms: unbiased for any sweep length, so that they test the physics; the
// literal form's own whole-turn assumption is LiteralAssumptionWarnings).
// Raw units of the channel. NaN where the sweep is absent.
struct ChannelCheck {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  // The sweeps in which the channel turns (x, y, z order; kNone: absent),
  // their offsets c_jk and the standard errors of those.
  std::array<Sweep, 2> sweeps = {Sweep::kNone, Sweep::kNone};
  // The fewest degrees of freedom of the noise estimates behind the checks
  // (the sweeps above and sweep j).
  long noise_degrees_of_freedom = 0;
  Eigen::Vector2d offset_estimate = Eigen::Vector2d::Constant(kNaN);
  Eigen::Vector2d offset_standard_error = Eigen::Vector2d::Constant(kNaN);
  // |c_jk1 - c_jk2| / sqrt(se1^2 + se2^2).
  double disagreement_sigma = kNaN;
  // Of eq 8's offset, the mean of the estimates: sqrt(se1^2 + se2^2) / 2
  // (se1 with one sweep).
  double additive_standard_error = kNaN;
  // The sine-fit amplitude A_jj averaged over the turning sweeps, in its
  // standard errors.
  double amplitude_sigma = kNaN;
  // Sweep j, in which channel j is the axial channel: the RMS of its step
  // means about their mean, the RMS of the step noise, their ratio (about 1
  // without a wobble) and the chi-square statistic z (ClosedFormOptions).
  double axial_wobble_rms = kNaN;
  double axial_noise_rms = kNaN;
  double axial_wobble_ratio = kNaN;
  double axial_wobble_z = kNaN;
  // a_j = c_jj - (eq 8's offset): W_jj times the field along the axis, and
  // its standard error.
  double axial_field = kNaN;
  double axial_field_standard_error = kNaN;
  // atan(|a_j| / A_jj): the field's angle out of the plane across the
  // turntable axis, deg (0 in the paper's design).
  double field_angle_deg = kNaN;
  // The size of eq 8's error that the wobble and a_j imply:
  // sqrt(max(2 Q - d^2, 0)) / 2 with two sweeps, and its bound
  // kappa |a| / sqrt(2) (with one sweep both are the bound kappa |a|).
  double implied_offset_error = kNaN;
  double implied_offset_error_bound = kNaN;
};

struct ClosedFormResult {
  ClosedFormMethod method = ClosedFormMethod::kSineFit;
  std::vector<SweepConstants> sweeps;  // in x, y, z order, present ones only
  // eq 8 as the paper writes it: b_x0 = -1/2 (b_xy0 + b_xz0).
  Eigen::Vector3d additive = Eigen::Vector3d::Zero();
  // eq 9: A_xx = 1/2 (b_xyA + b_xzA), the channel's amplitude averaged over
  // the sweeps in which it turns.
  Eigen::Vector3d channel_amplitude = Eigen::Vector3d::Zero();
  // eqs 10-11: m_jj = A_min / A_jj.
  Eigen::Vector3d multiplicative = Eigen::Vector3d::Ones();
  // The consistent calibration B = M (b - o): M = s diag(m), o = -additive,
  // so that b0 = -M o (not the paper's b0 = -o); s maps the step means onto
  // the field (ClosedFormOptions::field_magnitude, 1 when not given) in the
  // RMS of |B|, as every other estimator's calibration does.
  Calibration calibration;
  double field_magnitude = 1.0;
  bool field_given = false;
  // Where the form's assumptions fail (not a whole number of turns, repeated
  // end point, sweeps not comparable, a channel that turns in one sweep).
  std::vector<Warning> warnings;
  // "ok" when the constants could be computed; otherwise why not: a sweep
  // with fewer than 3 steps or fewer than 3 distinct turntable positions
  // (angles modulo 360 deg: 0, 360 and 720 are one position), a channel that
  // turns in no sweep, a channel amplitude at the rounding level of its
  // offset (below 1e-10 of it: identical samples) or in the subnormal range
  // (below 1e-292), or a numerical overflow (the fits scale before they
  // square, so readings up to about 9e307 work; beyond, the sums of eqs
  // 8-9 overflow, and this says so instead of giving inf or NaN).
  // A channel whose amplitude is within ClosedFormOptions::
  // min_amplitude_sigma standard errors of zero does not turn either (the
  // field along the axis). kAssumptionsViolated: the constants are computed
  // but assumption_warnings is not empty.
  ClosedFormStatus status = ClosedFormStatus::kNotRun;
  std::string message = "ComputeClosedForm was not called.";
  // The assumption checks per channel x, y, z (computed once eqs 8-11 are).
  std::array<ChannelCheck, 3> checks;
  // Each failed check: the channel, the cause (the field along the
  // turntable axis with a misaligned or non-orthogonal sensor, sweeps not
  // comparable, drift) and the size of the error it implies. Not repeated
  // in `warnings`; the message begins with the first.
  std::vector<std::string> assumption_warnings;

  bool IsSolutionUsable() const { return status == ClosedFormStatus::kSuccess; }
  // The constants are computed, whether or not the assumptions hold: a
  // start for the fits, not a calibration.
  bool HasConstants() const {
    return status == ClosedFormStatus::kSuccess ||
           status == ClosedFormStatus::kAssumptionsViolated ||
           status == ClosedFormStatus::kWeak;
  }
  // One line: status and message.
  std::string BriefReport() const;
  const SweepConstants* Find(Sweep sweep) const;
};

// Requires turntable data with finite step means and angles; throws
// std::invalid_argument otherwise (naming the step's line when known).
ClosedFormResult ComputeClosedForm(const Dataset& data,
                                   ClosedFormMethod method,
                                   const ClosedFormOptions& options = {});

// The building blocks, for one sweep's step means.
SweepConstants LiteralSweepConstants(Sweep sweep,
                                     const std::vector<Step>& steps);
SweepConstants SineFitSweepConstants(Sweep sweep,
                                     const std::vector<Step>& steps);

// Warnings for the literal form's assumptions on one sweep (whole turns,
// repeated end point); empty when they hold.
std::vector<std::string> LiteralAssumptionWarnings(
    Sweep sweep, const std::vector<Step>& steps);

}  // namespace magcal

#endif  // MAGCAL_CLOSED_FORM_H_
