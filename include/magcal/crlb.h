// The Cramer-Rao bound: how good an estimator of the calibration can be
// (docs/MATH.md section 5), for the two models the estimators use:
//   norm-only    eq 2, |M (b_i - o)| = F (section 5.1): all that free-rotation
//                data (or turntable data with the angles ignored) constrain;
//                chart M upper triangular (6) and o (3), F known.
//   known-angle  the turntable model with the angles and the mounts (section
//                5.2; turntable_model.h); chart W (9), o (3), the field's
//                elevation and the sweeps' angle zeros, the field's direction
//                across the axis held at its true value (the gauge).
// Both evaluate the information at the truth on a noise-free design and map
// it to the gauge-free quantities (section 1.5) by the delta method; the
// nonlinearity terms k2, k3 are ignored. Not knowing F changes none of the
// bounds but those on the absolute sensitivities.
#ifndef MAGCAL_CRLB_H_
#define MAGCAL_CRLB_H_

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/simulator.h"
#include "magcal/sweep_data.h"

namespace magcal {

struct CramerRaoOptions {
  // Standard deviation of the noise of one observation, per channel, raw
  // units: of a step mean for turntable data, of a sample for free rotation.
  // When any entry is <= 0 (the default), each observation's noise is taken
  // from the sensor: SensorModel::noise / sqrt(Step::count) for a step,
  // SensorModel::noise for a sample.
  Eigen::Vector3d observation_noise = Eigen::Vector3d::Zero();

  // Known-angle model only.
  // The true angle zero of each sweep (x, y, z), degrees, as in
  // SimulatorOptions::angle_zero_deg.
  std::array<double, 3> angle_zero_deg = {0.0, 0.0, 0.0};
  // Estimate the angle zeros (true: an encoder whose zero is not known; the
  // field's direction across the axis is then the fixed gauge). false: the
  // angle zeros are known and that field direction is estimated instead,
  // unless estimate_field is false too.
  bool estimate_angle_zeros = true;
  // Estimate the field direction (elevation out of the plane across the
  // axis, and the direction in that plane when the angle zeros are known).
  // false: the field in table axes is known exactly.
  bool estimate_field = true;
};

enum class CramerRaoStatus {
  kNotRun,    // no bound computed
  kSuccess,
  kSingular,  // the Fisher information is singular
};
const char* ToString(CramerRaoStatus status);  // "not_run", "success", "singular"
bool CramerRaoStatusFromString(const std::string& text, CramerRaoStatus* status);

struct CramerRaoBound {
  // One standard deviation of the bound per quantity (square roots of the
  // covariance's diagonal), in the units of GaugeFreeParameters.
  GaugeFreeParameters stddev;
  Eigen::Vector3d relative_sensitivity_stddev = Eigen::Vector3d::Zero();
  // Known-angle model only; NaN for the norm-only model, whose gauge fixes
  // the rotation (the data do not determine it).
  Eigen::Vector3d misalignment_stddev_rad = Eigen::Vector3d::Zero();
  // The bound on the covariance of the gauge-free vector (GaugeFreeVector
  // order, kGaugeFreeSize square; the misalignment rows and columns are NaN
  // for the norm-only model).
  Eigen::MatrixXd covariance;
  // The Fisher information in the chart, and the chart's parameter names
  // (e.g. "m01", "oy", "w21", "field_elevation", "zero_x").
  Eigen::MatrixXd information;
  std::vector<std::string> chart;
  // Observations used (steps or samples).
  int observations = 0;
  // kSingular with the reason when the information is singular (the design
  // does not determine the parameters).
  CramerRaoStatus status = CramerRaoStatus::kNotRun;
  std::string message = "The bound was not computed.";

  bool IsSolutionUsable() const { return status == CramerRaoStatus::kSuccess; }
  // One line: status and message.
  std::string BriefReport() const;
};

// The norm-only bound on any data: `design` holds noise-free readings from
// `sensor` (turntable steps, or free-rotation samples when it has no steps),
// for example SimulateTurntable or SimulateFreeRotation with zero noise.
// The readings are used as they are. Throws std::invalid_argument for an
// empty design, a singular sensor matrix, or no noise.
CramerRaoBound NormOnlyBound(const SensorModel& sensor, const Dataset& design,
                             const CramerRaoOptions& options = {});

// The known-angle bound for turntable data: `design` gives the steps' sweeps,
// angles and counts (the readings are recomputed from sensor and field).
// Throws std::invalid_argument for data that are not turntable data, steps
// without a sweep, or no noise.
CramerRaoBound KnownAngleBound(const SensorModel& sensor,
                               const FieldModel& field, const Dataset& design,
                               const CramerRaoOptions& options = {});

// The joint magnetometer-accelerometer model (magcal/imu_fit.h, docs/MATH.md
// section 10): its truth and the bound on what FitImu estimates, the poses'
// attitudes as nuisance parameters, from the information at the truth on
// noise-free readings with per-axis noises accel_noise and mag_noise.
struct ImuTruth {
  Eigen::Matrix3d accel_w =
      Eigen::Matrix3d::Identity();  // W_a, upper triangular
  Eigen::Vector3d accel_offset = Eigen::Vector3d::Zero();
  Eigen::Matrix3d mag_w = Eigen::Matrix3d::Identity();  // W_m
  Eigen::Vector3d mag_offset = Eigen::Vector3d::Zero();
  double gravity = 1.0;
  double field = 1.0;
  double dip_deg = 60.0;
  std::vector<Eigen::Matrix3d> attitudes;  // per pose, world to body
  // Groups of poses that point `pointing_axis` (body, unit) at one target
  // each, as ImuFitOptions::pointing_groups: the bound of the fit that
  // holds each target. Empty: the free fit's bound.
  std::vector<std::vector<std::size_t>> pointing_groups;
  Eigen::Vector3d pointing_axis = Eigen::Vector3d::Zero();
  // Per pose, its weight (ImuPose::weight: a mean of w samples, its noise
  // the given noises over sqrt(w)); empty: every pose 1.
  std::vector<double> weights;
};

struct ImuBound {
  CramerRaoStatus status =
      CramerRaoStatus::kNotRun;  // kSingular: not determined
  // NaN where the bound is not computed (kSingular).
  Eigen::Vector3d alignment_std_deg =
      Eigen::Vector3d::Constant(std::nan(""));  // rotation vector
  double dip_std_deg = std::nan("");
  Eigen::Vector3d accel_offset_std = Eigen::Vector3d::Constant(std::nan(""));
  Eigen::Vector3d mag_offset_std = Eigen::Vector3d::Constant(std::nan(""));
  // A level vehicle's heading error over headings 0-359 deg: RMS and largest.
  double heading_error_rms_deg = std::nan("");
  double heading_error_max_deg = std::nan("");
  // With pointing groups: the pointing axis' 1-sigma cone (deg), as
  // ImuFitResult::pointing_axis_std_deg.
  double pointing_axis_std_deg = std::nan("");
};

// Throws std::invalid_argument for fewer than 8 attitudes, noises, gravity
// or field that are not positive and finite, an accel_w that is not upper
// triangular with a positive diagonal, or pointing groups that are not
// valid ImuFitOptions groups of these attitudes, lack a unit pointing_axis,
// or whose attitudes do not hold that axis at one world direction (1e-9),
// and for weights that are not one finite positive number a pose.
ImuBound ImuCramerRaoBound(const ImuTruth& truth, double accel_noise,
                           double mag_noise);

}  // namespace magcal

#endif  // MAGCAL_CRLB_H_
