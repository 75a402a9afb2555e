// The paper's closed-form constants (eqs 6-11), in two forms.
//
//   kLiteral  eqs 6-11 as written: per sweep and channel the mean (eq 6) and
//             the RMS about the mean (eq 7) of the step means. Right only over
//             whole turns with no repeated end point, with the turntable axis
//             in the same direction for all sweeps (docs/MATH.md section 2).
//   kSineFit  per sweep and channel the least-squares fit of
//             c + u cos(theta) + v sin(theta) against the known angle (the
//             three-parameter fit of IEEE Std 1057): offset c, amplitude
//             sqrt(u^2 + v^2) and phase, unbiased for any sweep length.
// Both combine the sweeps by eqs 8-11.
#ifndef MAGCAL_CLOSED_FORM_H_
#define MAGCAL_CLOSED_FORM_H_

#include <string>
#include <vector>

#include <Eigen/Core>

#include "magcal/calibration.h"
#include "magcal/sweep_data.h"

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
};
const char* ToString(ClosedFormStatus status);  // "success", ...
bool ClosedFormStatusFromString(const std::string& text,
                                ClosedFormStatus* status);

// The per-sweep constants of one sweep, per channel j = x, y, z.
struct SweepConstants {
  Sweep sweep = Sweep::kNone;
  int steps = 0;
  double span_deg = 0.0;  // last angle - first angle + step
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
  // The consistent calibration B = M (b - o): M = diag(m), o = -additive,
  // so that b0 = -M o (not the paper's b0 = -o).
  Calibration calibration;
  // Where the form's assumptions fail (not a whole number of turns, repeated
  // end point, sweeps not comparable, a channel that turns in one sweep).
  std::vector<std::string> warnings;
  // "ok" when the constants could be computed; otherwise why not: a sweep
  // with fewer than 3 steps or fewer than 3 distinct turntable positions
  // (angles modulo 360 deg: 0, 360 and 720 are one position), a channel that
  // turns in no sweep, a channel amplitude at the rounding level of its
  // offset (below 1e-10 of it: identical samples) or in the subnormal range
  // (below 1e-292), or a numerical overflow (the fits scale before they
  // square, so readings up to about 9e307 work; beyond, the sums of eqs
  // 8-9 overflow, and this says so instead of giving inf or NaN).
  ClosedFormStatus status = ClosedFormStatus::kNotRun;
  std::string message = "ComputeClosedForm was not called.";

  bool IsSolutionUsable() const { return status == ClosedFormStatus::kSuccess; }
  // One line: status and message.
  std::string BriefReport() const;
  const SweepConstants* Find(Sweep sweep) const;
};

// Requires turntable data with finite step means and angles; throws
// std::invalid_argument otherwise (naming the step's line when known).
ClosedFormResult ComputeClosedForm(const Dataset& data,
                                   ClosedFormMethod method);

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
