// The joint magnetometer-accelerometer fit's parts (magcal/imu_fit.h): its
// parameters in Ceres' layout, the cost of one pose, and the start.
#ifndef MAGCAL_ESTIMATORS_IMU_PARTS_H_
#define MAGCAL_ESTIMATORS_IMU_PARTS_H_

#include <ceres/problem.h>
#include <ceres/rotation.h>

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "magcal/imu_fit.h"

namespace magcal::internal {

// The columns of the parameters in the information: W_a 0-5, o_a 6-8, W_m
// 9-17, o_m 18-20, the dip 21, then each pose's attitude.
inline constexpr int kOaIndex = 6, kWmIndex = 9, kOmIndex = 18, kDipIndex = 21;
inline constexpr int kCalibrationParameters = 22;

// The parameters of the model in Ceres' layout.
struct ImuParameters {
  // W_a upper triangular, row by row: (0,0) (0,1) (0,2) (1,1) (1,2) (2,2).
  std::array<double, 6> wa{};
  std::array<double, 3> oa{};
  std::array<double, 9> wm{};  // W_m row-major
  std::array<double, 3> om{};
  double dip = 0.0;  // rad
  std::vector<std::array<double, 3>>
      attitude;  // per pose, angle-axis, world to body

  Eigen::Matrix3d Wa() const;
  Eigen::Matrix3d Wm() const;
  // Sets W_a (its upper triangle) and W_m.
  void SetMatrices(const Eigen::Matrix3d& w_a, const Eigen::Matrix3d& w_m);
  // Appends an attitude (world to body); the attitude of pose i.
  void AddAttitude(const Eigen::Matrix3d& rotation);
  Eigen::Matrix3d Attitude(std::size_t i) const;
  // Every block, in the information's column order.
  std::vector<double*> Blocks();
};

// The residual blocks (ImuPoseCost) of every pose under p in `problem`.
void AddPoseResiduals(const std::vector<ImuPose>& poses, double gravity,
                      double field, double sigma_a, double sigma_m,
                      ImuParameters* p, ceres::Problem* problem);

// The whitened residuals of pose i: (a_model - a) / sigma_a, then
// (b_model - b) / sigma_m.
struct ImuPoseCost {
  ImuPoseCost(const ImuPose& pose, double gravity, double field, double sigma_a,
              double sigma_m)
      : a_(pose.a),
        b_(pose.b),
        g_(gravity),
        f_(field),
        sa_(sigma_a),
        sm_(sigma_m) {}

  template <typename T>
  bool operator()(const T* wa, const T* oa, const T* wm, const T* om,
                  const T* dip, const T* rot, T* r) const {
    const T up_w[3] = {T(0), T(0), T(g_)};
    const T m_w[3] = {T(f_) * cos(dip[0]), T(0), -T(f_) * sin(dip[0])};
    T up[3], m[3];
    ceres::AngleAxisRotatePoint(rot, up_w, up);
    ceres::AngleAxisRotatePoint(rot, m_w, m);
    const T a[3] = {wa[0] * up[0] + wa[1] * up[1] + wa[2] * up[2],
                    wa[3] * up[1] + wa[4] * up[2], wa[5] * up[2]};
    for (int j = 0; j < 3; ++j) {
      r[j] = (a[j] + oa[j] - T(a_(j))) / T(sa_);
      const T b =
          wm[3 * j] * m[0] + wm[3 * j + 1] * m[1] + wm[3 * j + 2] * m[2];
      r[3 + j] = (b + om[j] - T(b_(j))) / T(sm_);
    }
    return true;
  }

 private:
  Eigen::Vector3d a_, b_;
  double g_, f_, sa_, sm_;
};

// The start: the two norm fits, the rotation between their frames and the
// dip from the dot products, and each pose's attitude from its two
// directions (TRIAD). False, with the reason, where a norm fit or the
// alignment fails.
bool ImuStart(const std::vector<ImuPose>& poses, const ImuFitOptions& options,
              ImuParameters* p, std::string* why);

// The rotation vector (deg) of a rotation, right up to and at 180 deg
// (Eigen's angle-axis; RotationVectorDeg's small-angle form is not).
Eigen::Vector3d RotationVectorOfAlignment(const Eigen::Matrix3d& rotation);

// The standard errors (deg) of the alignment's rotation vector from the
// covariance c of the parameters (W_m at columns 9-17), by the delta method.
Eigen::Vector3d AlignmentStd(const ImuParameters& p, const Eigen::MatrixXd& c);

// The heading error (1 sigma, deg) the covariance c of the calibration's
// parameters (its first 21 columns: W_a, o_a, W_m, o_m) predicts for a level
// vehicle at every whole degree of heading, from the gradient of the
// computed heading at the model's readings: *rms_deg over the headings and
// *max_deg the largest.
void PredictHeadingError(const ImuParameters& p, const Eigen::MatrixXd& c,
                         double gravity, double field, double* rms_deg,
                         double* max_deg);

// The model's readings of pose i under p.
void ImuModel(const ImuParameters& p, std::size_t i, double gravity,
              double field, Eigen::Vector3d* a, Eigen::Vector3d* b);

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_IMU_PARTS_H_
