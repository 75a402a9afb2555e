// The known-angle turntable fit: all 12 parameters of b = W B + o from the
// multi-position static test, misalignment included (docs/MATH.md sections
// 2, 4.4). Model (turntable_model.h): b_i = W R_k(-(theta_i + zero_k)) C_k f
// + o + d_k tau_i + n_i, the field f = F (sin e, cos e cos phi, cos e sin phi)
// in table axes. Gauge: phi = 0 (it trades with the angle zeros), the branch
// with trace(W) > 0, F = 1 where the magnitude is not given; nothing else is
// degenerate with sweeps about two or more axes. Misalignment: M = W^-1 =
// R_mis U_M with U_M upper triangular (the norm fit's gauge);
// misalignment_deg is R_mis's rotation vector. Contract: a sweep whose
// residual exceeds max_residual_ratio times its step noise is named (reversed
// angles, a wrong mount); an undetermined parameter or a weak design
// (section 5.5) is a status, with the reason in words.
#ifndef MAGCAL_TURNTABLE_FIT_H_
#define MAGCAL_TURNTABLE_FIT_H_

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/closed_form.h"
#include "magcal/estimator_options.h"
#include "magcal/step_noise.h"
#include "magcal/sweep_data.h"
#include "magcal/turntable_model.h"
#include "magcal/warning.h"

namespace magcal {

// Why the fit stopped, or failed.
enum class TurntableFitStatus {
  kNotRun,          // FitTurntable was not called
  kSuccess,         // Ceres converged, residuals consistent with the noise
  kNoConvergence,   // Ceres stopped on the iteration limit or failed
  kTooFewSweeps,    // fewer than two distinct sweeps, or < 3 steps
  kStartFailed,     // the closed-form start was degenerate
  kLargeResiduals,  // a sweep does not fit: wrong mount or reversed angles
  kAnglesReversed,  // theta -> -theta fits much better
  kUnobservable,    // the data do not determine every parameter
  // Determined, but W's standard errors exceed max_design_std_ratio
  // (TurntableFitOptions::determinacy) times what the same steps would give
  // with the field across the turntable axis: not a calibration to use.
  kWeak,
};
const char* ToString(TurntableFitStatus status);  // "success", ...
bool TurntableFitStatusFromString(const std::string& text,
                                  TurntableFitStatus* status);

// --- The closed-form start -------------------------------------------------

// The full-matrix start from the per-sweep sine fits (SineFitSweepConstants).
//
// In sweep k the three channels' coefficients (u, v) of cos(theta), sin(theta)
// are W times the rotating field: with psi_k = zero_k (phi = 0),
//   f_p [W_p  W_q] = [u_k  v_k] S(psi_k),  S = [cos -sin; -sin -cos]
// so the two turning columns of W, times f_p, are linear in
// (cos psi_k, sin psi_k). Each column of W appears in two sweeps (x in
// sweeps y and z, y in x and z, z in x and y); equating the two copies gives
// 9 homogeneous linear equations in the 6 unknowns (cos psi_k, sin psi_k)
// (3 in 4 with two sweeps), solved by the smallest right singular vector; the
// scale is fixed by |(cos psi_k, sin psi_k)| = 1 and the sign by
// trace(W) > 0. This fixes f_p W exactly on noise-free data.
//
// The split of the field into axial and perpendicular parts: the sweep
// offsets are c_k = o + f_a W_k = o + t (f_p W)_k with t = f_a / f_p =
// tan(e), linear in (o, t): 3 equations a sweep, 4 unknowns, solved by
// linear least squares; then f_p = F cos(e) and W = (f_p W) / f_p. Because
// the unknown is the ratio t and not f_a itself, the split needs no
// iteration (zero iterations, no stopping rule): one linear solve, exact on
// noise-free data for any axis direction, north-south included (tested).
struct TurntableStart {
  Eigen::Matrix3d w = Eigen::Matrix3d::Identity();   // sensor matrix W
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // o
  double elevation_rad = 0.0;                        // e
  double field_magnitude = 1.0;                      // F used
  // Per sweep (x, y, z): the angle zero, radians; NaN when the sweep is absent.
  Eigen::Vector3d zero_rad = Eigen::Vector3d::Constant(std::nan(""));
  // Smallest / largest singular value of the phase system: near 0 when the
  // sweeps agree; large when the mounts or angle directions do not fit.
  double phase_residual = 0.0;
  // kSuccess, kTooFewSweeps or kStartFailed, and why.
  TurntableFitStatus status = TurntableFitStatus::kNotRun;
  std::string message = "ComputeTurntableStart was not called.";
  bool IsSolutionUsable() const { return status == TurntableFitStatus::kSuccess; }
};

// `sweeps`: sine-fit constants of two or three distinct sweeps;
// `field_magnitude` <= 0 means unknown (F = 1).
TurntableStart ComputeTurntableStart(const std::vector<SweepConstants>& sweeps,
                                     double field_magnitude);

// --- The fit ----------------------------------------------------------------

struct TurntableFitOptions {
  // The field magnitude F in the field units of the calibration. <= 0:
  // unknown, fixed to 1 (see the gauge above).
  double field_magnitude = 0.0;
  // Fit a linear drift d_k per sweep (3 parameters per sweep).
  bool fit_drift = false;
  // Reduce each sweep's step residuals to 13 residuals per sweep before the
  // solver sees them (an exact reduction by QR of the sweep's sinusoid
  // design: the cost, gradient and information are those of the per-step
  // residuals; docs/MATH.md section 4.4). false: one residual block per step,
  // the reference the reduction is tested and benchmarked against. The
  // answers agree either way.
  bool reduce_steps = true;
  // Use -theta for every recorded angle: for a table that turns the other
  // way round than docs/MATH.md section 2.
  bool reverse_angles = false;
  // Also fit with the angles reversed and report when that fits much better
  // (needs three sweeps; doubles the run time).
  bool check_reversed = true;
  // Failure when a sweep's residual RMS exceeds this multiple of its step
  // noise. The step noise of a sweep is the RMS residual of the per-channel
  // sine fits (closed_form.h), which fit any sinusoid and so measure the
  // noise whatever the mount and direction; a correct model fits within
  // about 1x of it.
  double max_residual_ratio = 5.0;
  // The reversed angles "fit much better" when their cost is below this
  // fraction of the cost with the angles as recorded.
  double reversed_cost_fraction = 0.1;
  // The weights of the step means (magcal/step_noise.h, docs/MATH.md
  // section 2.5; as FitOptions::step_weighting): kAuto the pooled
  // within-step noise over sqrt(count) per channel unless Bartlett's test
  // rejects equal variances, kPooled always that, kPerStep each step's own
  // standard error. Without within-step noise (every step one sample), and
  // for a channel whose standard error is not above the noise floor (1e-9
  // of the largest sine-fit amplitude or offset), the sweep's sine-fit
  // residual RMS in that channel.
  StepWeighting step_weighting = StepWeighting::kAuto;
  // A robust loss on each step's three residuals (in their standard
  // errors): the least-squares fit first, then the loss with the scale
  // loss_scale (0: the loss's tuning constant, 1.345 Huber or 2.385 Cauchy,
  // times sqrt(3) times 1.4826 MAD of the whitened residuals), one residual
  // block per step.
  RobustLoss loss = RobustLoss::kNone;
  double loss_scale = 0.0;
  // Ceres' stopping rules (magcal/estimator_options.h), tighter than the
  // norm fit's: the reduced residuals of a sweep (reduce_steps) converge
  // to them.
  SolverControl solver = {100, 1e-14, 1e-16, 1e-14};
  // Determinacy (magcal/estimator_options.h), over all free parameters:
  // the information ratio (TurntableFitSummary::information_ratio; e.g. the
  // field along a turntable axis, where that sweep shows no rotating field,
  // is below it) and the relative standard errors (W's entries against the
  // RMS row norm of W; offsets and drifts against the field in raw units, F
  // times that; angles against 1 rad) give kUnobservable. The design test:
  // W's largest standard error over sigma sqrt(3) / (F sqrt(N)), what N
  // steps of noise sigma (the RMS step noise) give on every entry of W with
  // the field across the turntable axis (the paper's design; docs/MATH.md
  // section 5.5), above max_design_std_ratio is kWeak (bench/README.md has
  // the ratio measured against the field's angle to the axis).
  DeterminacyOptions determinacy;

  // False, with the reason in *error, when an option is out of range.
  bool IsValid(std::string* error) const;
};

struct TurntableFitSummary {
  TurntableFitStatus status = TurntableFitStatus::kNotRun;
  // "ok" when usable; otherwise why not, in words (e.g. "sweep y residual
  // RMS 40x the step noise: wrong mount or reversed angles?").
  std::string message = "FitTurntable was not called.";
  std::string ceres_report;  // ceres::Solver::Summary::BriefReport()
  double information_ratio = 0.0;  // see TurntableFitOptions::determinacy
  // W's largest standard error against the design's (max_design_std_ratio,
  // TurntableFitOptions::determinacy); NaN when not computed (no covariance, or noise
  // at the rounding level).
  double design_std_ratio = std::nan("");
  // The threshold the design test held it to (TurntableFitOptions::
  // determinacy).
  double max_design_std_ratio = 0.0;
  int iterations = 0;
  double initial_cost = 0.0;  // 1/2 sum of squared weighted residuals
  double final_cost = 0.0;
  int residual_count = 0;
  int parameter_count = 0;
  // 2 final_cost / (residuals - parameters): about 1 when the step standard
  // errors describe the noise.
  double reduced_chi_square = 0.0;
  // The reversed-angle check (NaN when not run).
  double reversed_cost = std::nan("");
  std::vector<Warning> warnings;

  bool IsSolutionUsable() const {
    return status == TurntableFitStatus::kSuccess;
  }
  std::string BriefReport() const;
};

// Standard errors (the inverse information, delta method for the derived
// quantities); zero when the covariance was not computed (covariance_ok
// false).
struct TurntableUncertainty {
  Eigen::Vector3d offset_std = Eigen::Vector3d::Zero();
  Eigen::Vector3d sensitivity_std = Eigen::Vector3d::Zero();
  Eigen::Vector3d misalignment_std_deg = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sensor_matrix_std = Eigen::Matrix3d::Zero();
  double field_elevation_std_deg = 0.0;
  bool covariance_ok = false;
};

// The steps fitted and how the model fits them. Per sweep x, y, z (NaN for
// absent sweeps): the RMS of the unweighted residual over the sweep's steps
// and channels (raw units), the step noise (RMS of the per-channel sine-fit
// residual) and their ratio.
struct TurntablePoints {
  Eigen::Vector3d residual_rms = Eigen::Vector3d::Constant(std::nan(""));
  Eigen::Vector3d step_noise = Eigen::Vector3d::Constant(std::nan(""));
  Eigen::Vector3d residual_ratio = Eigen::Vector3d::Constant(std::nan(""));
  // Per sweep (index 0, 1, 2: x, y, z), each step's residual in raw units,
  // the step mean minus the fitted model's reading, the steps in
  // Dataset::StepsOf order; empty for a sweep not fitted.
  std::array<std::vector<Eigen::Vector3d>, 3> step_residuals;
  // The step means' weights (TurntableFitOptions::step_weighting):
  // "pooled", "per_step", per channel ("pooled x y, per_step z") where
  // kAuto's test split them, or "residual_rms" (no within-step noise: each
  // sweep's sine-fit residual RMS).
  std::string step_weighting = "residual_rms";
  // With a robust loss: its scale (in the steps' standard errors) and the
  // steps it gives less than half a least-squares step's weight.
  RobustLoss loss = RobustLoss::kNone;
  double loss_scale = 0.0;
  int discounted = 0;
};

struct TurntableFitResult {
  Calibration calibration;                                      // M = W^-1, o
  Eigen::Matrix3d sensor_matrix = Eigen::Matrix3d::Identity();  // W
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();             // o
  // M = R_mis U_M (see the header comment); rotation vector of R_mis, deg.
  Eigen::Vector3d misalignment_deg = Eigen::Vector3d::Zero();
  Eigen::Matrix3d misalignment_rotation = Eigen::Matrix3d::Identity();
  // U_M, the upper-triangular part of M.
  Eigen::Matrix3d upper_triangular = Eigen::Matrix3d::Identity();
  GaugeFreeParameters gauge_free;  // offset, sensitivities, non-orthogonality
  double field_elevation_deg = 0.0;
  double field_magnitude = 1.0;  // F used (1 when unknown)
  // The fit ran on the angles negated (TurntableFitOptions::reverse_angles).
  bool angles_reversed = false;
  // Per sweep x, y, z (NaN for absent sweeps): angle zero (deg) and drift
  // (raw units per turn, zero unless fitted).
  Eigen::Vector3d angle_zero_deg = Eigen::Vector3d::Constant(std::nan(""));
  Eigen::Matrix3d drift_per_turn = Eigen::Matrix3d::Zero();  // column k = d_k
  TurntableUncertainty uncertainty;
  TurntablePoints points;
  TurntableStart start;  // the closed-form start
  TurntableFitSummary summary;

  bool IsSolutionUsable() const { return summary.IsSolutionUsable(); }
  std::string BriefReport() const { return summary.BriefReport(); }
};

// The fit of model (1) to the step means of turntable data, residuals
// weighted by each step's standard error (Step::StandardError(); where a
// step has a single sample or zero spread, the sweep's sine-fit residual
// RMS per channel). Throws std::invalid_argument for free-rotation data or
// invalid options; every numerical outcome is a status in the summary.
TurntableFitResult FitTurntable(const Dataset& data,
                                const TurntableFitOptions& options = {});

}  // namespace magcal

#endif  // MAGCAL_TURNTABLE_FIT_H_
