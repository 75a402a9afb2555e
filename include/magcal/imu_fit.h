// The magnetometer calibrated together with its accelerometer (docs/MATH.md
// section 10). In every static pose i with attitude R_i (world to body) the
// accelerometer reads a_i = W_a R_i (0, 0, g) + o_a and the magnetometer
// b_i = W_m R_i F (cos dip, 0, -sin dip) + o_m, each with white noise; the
// world frame has z up and x towards magnetic north. The accelerometer's axes
// define the body: W_a is upper triangular (its gauge), so W_m is general
// and carries the rotation between the two sensors, which no norm fit can
// see. Every parameter is fitted by maximum likelihood, the attitudes as
// nuisances, started from the two norm fits (magcal/fit.h) and the
// dot-product alignment (the angle between gravity and the field is the
// same in every pose). Contract: the data that do not determine the fit
// (too few poses, poses about one axis) get a named status, never a
// calibration: a result that is not IsSolutionUsable holds identity
// calibrations, no attitudes and NaN for every estimate. The magnetometer
// is taken to have the accelerometer's handedness: one with an axis reversed
// fits as well with -W_m and the dip negated, headings 180 deg off (a
// negative dip is a warning, negative_dip).
#ifndef MAGCAL_IMU_FIT_H_
#define MAGCAL_IMU_FIT_H_

#include <Eigen/Core>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/estimator_options.h"
#include "magcal/warning.h"

namespace magcal {

// One static pose: both sensors' readings (means of the samples at rest).
struct ImuPose {
  Eigen::Vector3d b = Eigen::Vector3d::Zero();  // magnetometer, its units
  // Accelerometer, its units: the specific force, +g on the axis pointing
  // up (negate the readings of one that reports the gravity vector).
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  std::size_t line = 0;  // 1-based line in its file, 0: none
  // The pose's weight w (finite, positive): its readings' noise is each
  // sensor's noise over sqrt(w), as a mean of w samples of white noise has
  // (a turntable step's or a still interval's sample count). The noises of
  // ImuFitOptions and ImuFitResult are those of a pose of weight 1.
  double weight = 1.0;
};

// Where a body axis points: its azimuth (deg east of magnetic north, in
// [0, 360)) and inclination (deg above the horizontal).
struct AxisDirection {
  double azimuth_deg = 0.0;
  double inclination_deg = 0.0;
};

struct ImuFitOptions {
  // F in the magnetometer's output units; 0: 1 (relative).
  double field_magnitude = 0.0;
  // |g| in the accelerometer's output units: 1 for readings in g, 9.80665
  // for m/s^2 (positive).
  double gravity = 1.0;
  // Each sensor's per-axis noise of a pose of weight 1, in its raw units; 0
  // (default): estimated from the joint fit's residuals (a second solve
  // with them).
  double mag_noise = 0.0;
  double accel_noise = 0.0;
  // Groups of poses (indices into the poses) that each point one device
  // axis at one fixed target while rolling about it: a survey instrument's
  // laser shots. The fit then holds that axis' world direction the same
  // within each group and fits the axis in the body (near
  // `pointing_axis`, not necessarily along it). Each group has at least two
  // poses; no pose is in two. Empty (default): no constraint.
  std::vector<std::vector<std::size_t>> pointing_groups;
  // The pointing axis' nominal direction in the body (e.g. +y), needed with
  // groups.
  Eigen::Vector3d pointing_axis = Eigen::Vector3d::Zero();
  // The body axis whose azimuth's predicted error at every pose the result
  // holds (ImuFitResult::azimuth_error_per_pose_deg) without pointing
  // groups; zero (default): the body's x.
  Eigen::Vector3d azimuth_axis = Eigen::Vector3d::Zero();
  SolverControl solver = {200, 1e-14, 1e-16, 1e-14};
  DeterminacyOptions determinacy;
  // Below this information ratio (ImuFitResult::information_ratio) the fit
  // warns weak_design: the poses nearly fail to determine the model (poses
  // spread over the sphere give 1e-4 and more; a turntable whose axis is
  // perpendicular to the field, 1e-6, its bound singular: docs/MATH.md
  // section 10.6), and the estimates and standard errors rest on the noise.
  double weak_information_ratio = 1e-5;

  bool IsValid(std::string* error) const;
};

enum class ImuFitStatus {
  kSuccess,
  kTooFewPoses,    // fewer than 10 poses (each norm fit of the start needs 10)
  kTooManyPoses,   // more than 500 (the fit is dense: average the samples of a
                   // pose)
  kStartFailed,    // a norm fit or the alignment of the start failed
  kNoConvergence,  // Ceres stopped without converging
  kUnobservable,   // the data do not determine every parameter (poses about one
                   // axis)
};
const char* ToString(ImuFitStatus status);  // "success", "too_few_poses", ...

struct ImuFitResult {
  ImuFitStatus status = ImuFitStatus::kStartFailed;
  std::string message;
  std::vector<Warning> warnings;

  // The magnetometer into the body (accelerometer) frame: B_body = M (b - o),
  // |B_body| = F. M = alignment U with U upper triangular (the magnetometer's
  // own triangular gauge, the norm fit's M) and `alignment` a rotation.
  Calibration magnetometer;
  // The accelerometer: g_body = M_a (a - o_a), M_a upper triangular, |g_body| =
  // g.
  Calibration accelerometer;
  Eigen::Matrix3d alignment = Eigen::Matrix3d::Identity();
  // Its rotation vector (angle times axis, deg) with the standard errors of
  // its components, and its angle (deg).
  Eigen::Vector3d alignment_deg = Eigen::Vector3d::Zero();
  Eigen::Vector3d alignment_std_deg = Eigen::Vector3d::Constant(kNaN);
  double alignment_angle_deg = kNaN;
  // Its standard error, the rotation vector's along its own direction (the
  // delta method: for an angle within a few standard errors of zero, a
  // folded distribution that this understates).
  double alignment_angle_std_deg = kNaN;
  // The dip: the angle of the field below the horizontal (deg), with its
  // standard error.
  double dip_deg = kNaN;
  double dip_std_deg = kNaN;
  // The heading error the calibration's uncertainty predicts (1 sigma, deg)
  // for a level vehicle whose forward axis is the body's x, over headings 0
  // to 359 deg: its RMS and its largest (docs/MATH.md section 10.4).
  double heading_error_rms_deg = kNaN;
  double heading_error_max_deg = kNaN;
  // The same at each whole degree of heading, 0 to 359 (360 values; empty
  // without standard errors).
  std::vector<double> heading_error_by_heading_deg;
  // At each pose, the error (1 sigma, deg) the calibration's uncertainty
  // predicts for the azimuth of `azimuth_axis` computed from the pose's
  // readings (at the model's readings of its fitted attitude): that axis is
  // the fitted pointing axis with pointing groups, else
  // ImuFitOptions::azimuth_axis, else the body's x (the heading). Empty
  // without standard errors; large where the axis is near the vertical.
  std::vector<double> azimuth_error_per_pose_deg;
  Eigen::Vector3d azimuth_axis = Eigen::Vector3d::Constant(kNaN);
  // With pointing groups: the pointing axis in the body (unit), its angle
  // from the nominal axis and its standard error (deg, the 1-sigma cone:
  // the two tilts' variances summed, square-rooted), and each group's target
  // (the axis' world direction, fitted), in the groups' order.
  Eigen::Vector3d pointing_axis = Eigen::Vector3d::Constant(kNaN);
  double pointing_axis_angle_deg = kNaN;
  double pointing_axis_std_deg = kNaN;
  std::vector<AxisDirection> targets;
  // Standard errors of the offsets (raw units).
  Eigen::Vector3d mag_offset_std = Eigen::Vector3d::Constant(kNaN);
  Eigen::Vector3d accel_offset_std = Eigen::Vector3d::Constant(kNaN);
  // Per pose, the attitude R_i (world to body).
  std::vector<Eigen::Matrix3d> attitudes;
  // The per-axis noise the fit weighted each sensor by (given, or from the
  // residuals), and each sensor's residual RMS per axis, both of a pose of
  // weight 1 (ImuPose::weight).
  double mag_noise = kNaN;
  double accel_noise = kNaN;
  double mag_residual_rms = kNaN;
  double accel_residual_rms = kNaN;
  // The unit-free information's smallest over largest eigenvalue.
  double information_ratio = 0.0;
  int iterations = 0;
  std::size_t poses = 0;

  bool IsSolutionUsable() const { return status == ImuFitStatus::kSuccess; }

 private:
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
};

// The heading (deg, east of magnetic north, in [0, 360)) of the body's x
// axis from an accelerometer reading `a` and a magnetometer reading `b`
// under the two calibrations: the field's horizontal part against the
// calibrated gravity (tilt-compensated). NaN where the calibrated gravity or
// the field's horizontal part is zero (no heading).
double HeadingDeg(const Calibration& accelerometer,
                  const Calibration& magnetometer, const Eigen::Vector3d& a,
                  const Eigen::Vector3d& b);

// Where a body axis points at each pose, from the fitted attitudes. Throws
// std::invalid_argument for a result that is not usable or a zero axis.
std::vector<AxisDirection> AxisDirections(const ImuFitResult& result,
                                          const Eigen::Vector3d& axis);

// Where a body axis points, from one pose's own readings under the two
// calibrations (what the device itself computes for a shot): the field's
// horizontal part gives north, the calibrated gravity up. NaN where there is
// no heading (see HeadingDeg). Throws std::invalid_argument for a zero axis.
AxisDirection AxisDirectionOf(const Calibration& accelerometer,
                              const Calibration& magnetometer,
                              const Eigen::Vector3d& a,
                              const Eigen::Vector3d& b,
                              const Eigen::Vector3d& axis);

// A pointing axis (a survey instrument's laser) in the body frame, from
// groups of poses that each point it at one target while rolling about it:
// the unit vector whose world direction varies least within the groups (the
// smallest eigenvector of sum_g sum_i (R_i - mean_g R)(R_i - mean_g R)^T),
// its sign that of `nominal`. Throws std::invalid_argument for a result that
// is not usable, a pose index out of range, no group of two poses, or groups
// whose attitudes do not vary (they do not determine the axis). (The fit
// itself does better with ImuFitOptions::pointing_groups: this only reads
// the free fit's attitudes.)
Eigen::Vector3d FitPointingAxis(const ImuFitResult& result,
                                const std::vector<std::vector<std::size_t>>& groups,
                                const Eigen::Vector3d& nominal);

// Throws std::invalid_argument for options that are not IsValid.
ImuFitResult FitImu(const std::vector<ImuPose>& poses,
                    const ImuFitOptions& options = {});

}  // namespace magcal

#endif  // MAGCAL_IMU_FIT_H_
