// The Cramer-Rao bound of the joint magnetometer-accelerometer model
// (magcal/crlb.h): the information of FitImu's own residuals at the truth.
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimators/common/information.h"
#include "estimators/imu/parts.h"
#include "magcal/crlb.h"
#include "magcal/units.h"

namespace magcal {

namespace {

bool PositiveFinite(double v) { return v > 0.0 && std::isfinite(v); }

void CheckTruth(const ImuTruth& t, double accel_noise, double mag_noise) {
  auto fail = [](const std::string& why) {
    throw std::invalid_argument("ImuCramerRaoBound: " + why);
  };
  if (t.attitudes.size() < 8) {
    fail(std::to_string(t.attitudes.size()) +
         " attitudes; at least 8 are needed");
  }
  if (!PositiveFinite(accel_noise) || !PositiveFinite(mag_noise)) {
    fail("accel_noise and mag_noise must be positive");
  }
  if (!PositiveFinite(t.gravity) || !PositiveFinite(t.field)) {
    fail("gravity and field must be positive");
  }
  const Eigen::Matrix3d& w = t.accel_w;
  if (w(1, 0) != 0.0 || w(2, 0) != 0.0 || w(2, 1) != 0.0 ||
      !(w.diagonal().minCoeff() > 0.0)) {
    fail(
        "accel_w must be upper triangular with a positive diagonal (the body's "
        "gauge)");
  }
  if (!t.pointing_groups.empty()) {
    if (!(std::abs(t.pointing_axis.norm() - 1.0) < 1e-9)) {
      fail("pointing_axis must be a unit vector");
    }
    std::vector<bool> seen(t.attitudes.size(), false);
    for (const std::vector<std::size_t>& g : t.pointing_groups) {
      if (g.size() < 2) fail("a pointing group needs at least two poses");
      for (std::size_t i : g) {
        if (i >= t.attitudes.size() || seen[i]) {
          fail("pointing group pose " + std::to_string(i) +
               " is out of range or in two groups");
        }
        seen[i] = true;
        const Eigen::Vector3d w = t.attitudes[i].transpose() * t.pointing_axis;
        const Eigen::Vector3d w0 =
            t.attitudes[g.front()].transpose() * t.pointing_axis;
        if (!((w - w0).norm() < 1e-9)) {
          fail("pose " + std::to_string(i) +
               " does not point pointing_axis at its group's target");
        }
      }
    }
  }
  if (!t.weights.empty()) {
    if (t.weights.size() != t.attitudes.size()) {
      fail("weights: one a pose, or none");
    }
    for (double w : t.weights) {
      if (!(w > 0.0) || !std::isfinite(w)) fail("a weight is not positive");
    }
  }
  if (!t.mag_w.allFinite() || !t.accel_w.allFinite() ||
      !t.accel_offset.allFinite() || !t.mag_offset.allFinite() ||
      !std::isfinite(t.dip_deg)) {
    fail("the truth is not finite");
  }
}

}  // namespace

ImuBound ImuCramerRaoBound(const ImuTruth& truth, double accel_noise,
                           double mag_noise) {
  CheckTruth(truth, accel_noise, mag_noise);
  internal::ImuParameters p;
  p.SetMatrices(truth.accel_w, truth.mag_w);
  for (int j = 0; j < 3; ++j) {
    p.oa[j] = truth.accel_offset(j);
    p.om[j] = truth.mag_offset(j);
  }
  p.dip = truth.dip_deg * kDegToRad;
  for (const Eigen::Matrix3d& r : truth.attitudes) p.AddAttitude(r);
  // The truth's own axis as the nominal one: the tilts at zero.
  if (!truth.pointing_groups.empty()) {
    p.Point(truth.pointing_axis, truth.pointing_axis, truth.pointing_groups);
  }
  // Noise-free readings: the model's at the truth.
  std::vector<ImuPose> poses(p.attitude.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    internal::ImuModel(p, i, truth.gravity, truth.field, &poses[i].a,
                       &poses[i].b);
    if (!truth.weights.empty()) poses[i].weight = truth.weights[i];
  }
  ceres::Problem problem;
  internal::AddPoseResiduals(poses, truth.gravity, truth.field, accel_noise,
                             mag_noise, &p, &problem);
  ImuBound b;
  const internal::Information info =
      internal::EvaluateInformation(&problem, p.Blocks());
  Eigen::MatrixXd c;
  if (!info.evaluated || !info.Covariance(1e-12, &c)) {
    b.status = CramerRaoStatus::kSingular;
    return b;
  }
  b.status = CramerRaoStatus::kSuccess;
  b.alignment_std_deg =
      internal::AlignmentCovariance(p, c).diagonal().cwiseSqrt();
  b.dip_std_deg =
      std::sqrt(c(internal::kDipIndex, internal::kDipIndex)) * kRadToDeg;
  for (int j = 0; j < 3; ++j) {
    b.accel_offset_std(j) =
        std::sqrt(c(internal::kOaIndex + j, internal::kOaIndex + j));
    b.mag_offset_std(j) =
        std::sqrt(c(internal::kOmIndex + j, internal::kOmIndex + j));
  }
  internal::PredictHeadingError(p, c, truth.gravity, truth.field,
                                &b.heading_error_rms_deg,
                                &b.heading_error_max_deg);
  if (p.Pointed()) {
    const int t = internal::kCalibrationParameters;
    b.pointing_axis_std_deg = std::sqrt(c(t, t) + c(t + 1, t + 1)) * kRadToDeg;
  }
  return b;
}

}  // namespace magcal
