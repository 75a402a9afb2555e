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
  // Per pose: a free pose's attitude (angle-axis, world to body); with the
  // pointing constraint, for the first pose of a group the group's rotation
  // D (angle-axis, the pointing frame to the world) and for its other poses
  // their roll theta (rad) in the first element.
  std::vector<std::array<double, 3>> attitude;

  // The pointing constraint (ImuFitOptions::pointing_groups), off where
  // `anchor` is empty: the pointing axis in the body is u = A n, A =
  // Exp(tilt_1 e1 + tilt_2 e2), with n the nominal axis and e1, e2, n a
  // right-handed basis; a pose of a group has the attitude A Rot_n(-theta)
  // D^T (so R^T u = D n, the same in the whole group).
  std::array<double, 2> tilt{};
  Eigen::Vector3d n = Eigen::Vector3d::Zero(), e1 = Eigen::Vector3d::Zero(),
                  e2 = Eigen::Vector3d::Zero();
  // Per pose: -1 free, else the index of its group's first pose.
  std::vector<long> anchor;

  bool Pointed() const { return !anchor.empty(); }
  Eigen::Matrix3d Wa() const;
  Eigen::Matrix3d Wm() const;
  // Sets W_a (its upper triangle) and W_m.
  void SetMatrices(const Eigen::Matrix3d& w_a, const Eigen::Matrix3d& w_m);
  // Appends a free attitude (world to body); the attitude of pose i.
  void AddAttitude(const Eigen::Matrix3d& rotation);
  Eigen::Matrix3d Attitude(std::size_t i) const;
  // The pointing axis u in the body (unit), and D n, group g's target (the
  // world direction of u), g its first pose.
  Eigen::Vector3d PointingAxis() const;
  Eigen::Vector3d Target(std::size_t first) const;
  // Re-expresses free attitudes in the pointed layout: u the axis (near the
  // nominal n), each group's attitudes to one rotation D (from its first
  // pose) and a roll per other pose.
  void Point(const Eigen::Vector3d& nominal, const Eigen::Vector3d& u,
             const std::vector<std::vector<std::size_t>>& groups);
  // Every block, in the information's column order (W_a, o_a, W_m, o_m,
  // the dip, the tilt when pointed, then each pose's block), and the number
  // of columns.
  std::vector<double*> Blocks();
  int Columns() const;
  // The size of pose i's block: 3, or 1 for a pose rolled after its group's
  // first.
  int PoseBlockSize(std::size_t i) const;
};

// The pointing axis (unit) from free attitudes of groups rolled about it:
// the unit vector whose world direction varies least within the groups,
// its sign that of `nominal`; `nominal` itself where the attitudes do not
// vary (the fit's information then says that they do not determine it).
// *varies: whether they did.
Eigen::Vector3d PointingAxisOf(
    const std::vector<Eigen::Matrix3d>& attitudes,
    const std::vector<std::vector<std::size_t>>& groups,
    const Eigen::Vector3d& nominal, bool* varies);

// The residual blocks (ImuPoseCost) of every pose under p in `problem`.
void AddPoseResiduals(const std::vector<ImuPose>& poses, double gravity,
                      double field, double sigma_a, double sigma_m,
                      ImuParameters* p, ceres::Problem* problem);

// The whitened residuals of a pose from the body-frame up (g) and field
// (F) vectors: (a_model - a) / sigma_a, then (b_model - b) / sigma_m.
struct PoseResiduals {
  PoseResiduals(const ImuPose& pose, double gravity, double field,
                double sigma_a, double sigma_m)
      : a_(pose.a),
        b_(pose.b),
        g_(gravity),
        f_(field),
        sa_(sigma_a / std::sqrt(pose.weight)),
        sm_(sigma_m / std::sqrt(pose.weight)) {}

  // The world's up and field vectors under the dip.
  template <typename T>
  void World(const T* dip, T* up_w, T* m_w) const {
    up_w[0] = T(0);
    up_w[1] = T(0);
    up_w[2] = T(g_);
    m_w[0] = T(f_) * cos(dip[0]);
    m_w[1] = T(0);
    m_w[2] = -T(f_) * sin(dip[0]);
  }

  template <typename T>
  void Residuals(const T* wa, const T* oa, const T* wm, const T* om,
                 const T* up, const T* m, T* r) const {
    const T a[3] = {wa[0] * up[0] + wa[1] * up[1] + wa[2] * up[2],
                    wa[3] * up[1] + wa[4] * up[2], wa[5] * up[2]};
    for (int j = 0; j < 3; ++j) {
      r[j] = (a[j] + oa[j] - T(a_(j))) / T(sa_);
      const T b =
          wm[3 * j] * m[0] + wm[3 * j + 1] * m[1] + wm[3 * j + 2] * m[2];
      r[3 + j] = (b + om[j] - T(b_(j))) / T(sm_);
    }
  }

 private:
  Eigen::Vector3d a_, b_;
  double g_, f_, sa_, sm_;
};

// A free pose: its attitude an angle-axis rotation (world to body).
struct ImuPoseCost : PoseResiduals {
  using PoseResiduals::PoseResiduals;
  template <typename T>
  bool operator()(const T* wa, const T* oa, const T* wm, const T* om,
                  const T* dip, const T* rot, T* r) const {
    T up_w[3], m_w[3], up[3], m[3];
    World(dip, up_w, m_w);
    ceres::AngleAxisRotatePoint(rot, up_w, up);
    ceres::AngleAxisRotatePoint(rot, m_w, m);
    Residuals(wa, oa, wm, om, up, m, r);
    return true;
  }
};

// A pose of a pointing group: the attitude A Rot_n(-theta) D^T (see
// ImuParameters), theta 0 for the group's first pose (no theta block).
struct PointedPoseCost : PoseResiduals {
  PointedPoseCost(const ImuPose& pose, double gravity, double field,
                  double sigma_a, double sigma_m, const ImuParameters& p)
      : PoseResiduals(pose, gravity, field, sigma_a, sigma_m) {
    for (int j = 0; j < 3; ++j) {
      n_[j] = p.n(j);
      e1_[j] = p.e1(j);
      e2_[j] = p.e2(j);
    }
  }

  template <typename T>
  void Body(const T* d, const T& theta, const T* tilt, const T* w,
            T* out) const {
    const T back[3] = {-d[0], -d[1], -d[2]};
    T x[3], y[3];
    ceres::AngleAxisRotatePoint(back, w, x);
    const T roll[3] = {-theta * n_[0], -theta * n_[1], -theta * n_[2]};
    ceres::AngleAxisRotatePoint(roll, x, y);
    const T alpha[3] = {tilt[0] * e1_[0] + tilt[1] * e2_[0],
                        tilt[0] * e1_[1] + tilt[1] * e2_[1],
                        tilt[0] * e1_[2] + tilt[1] * e2_[2]};
    ceres::AngleAxisRotatePoint(alpha, y, out);
  }

  template <typename T>
  bool Evaluate(const T* wa, const T* oa, const T* wm, const T* om,
                const T* dip, const T* tilt, const T* d, const T& theta,
                T* r) const {
    T up_w[3], m_w[3], up[3], m[3];
    World(dip, up_w, m_w);
    Body(d, theta, tilt, up_w, up);
    Body(d, theta, tilt, m_w, m);
    Residuals(wa, oa, wm, om, up, m, r);
    return true;
  }
  // The group's first pose, and a pose rolled after it.
  template <typename T>
  bool operator()(const T* wa, const T* oa, const T* wm, const T* om,
                  const T* dip, const T* tilt, const T* d, T* r) const {
    return Evaluate(wa, oa, wm, om, dip, tilt, d, T(0), r);
  }
  template <typename T>
  bool operator()(const T* wa, const T* oa, const T* wm, const T* om,
                  const T* dip, const T* tilt, const T* d, const T* theta,
                  T* r) const {
    return Evaluate(wa, oa, wm, om, dip, tilt, d, theta[0], r);
  }

 private:
  double n_[3], e1_[3], e2_[3];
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

// The covariance (deg^2) of the alignment's rotation vector from the
// covariance c of the parameters (W_m at columns 9-17), by the delta method.
Eigen::Matrix3d AlignmentCovariance(const ImuParameters& p,
                                    const Eigen::MatrixXd& c);

// The heading error (1 sigma, deg) the covariance c of the calibration's
// parameters (its first 21 columns: W_a, o_a, W_m, o_m) predicts for a level
// vehicle at every whole degree of heading, from the gradient of the
// computed heading at the model's readings: *rms_deg over the headings and
// *max_deg the largest.
// With by_heading, the error at each whole degree 0-359 into it.
void PredictHeadingError(const ImuParameters& p, const Eigen::MatrixXd& c,
                         double gravity, double field, double* rms_deg,
                         double* max_deg,
                         std::vector<double>* by_heading = nullptr);

// At each pose of p, the error (1 sigma, deg) the covariance c predicts for
// the azimuth of the body axis `axis` (unit) computed from the model's
// readings at the pose's attitude. With `fitted_axis` (p pointed, `axis`
// its PointingAxis), the axis' own uncertainty too: its two tilts and their
// covariance with the calibration.
std::vector<double> PredictAzimuthErrors(const ImuParameters& p,
                                         const Eigen::MatrixXd& c,
                                         double gravity, double field,
                                         const Eigen::Vector3d& axis,
                                         bool fitted_axis);

// The azimuth and inclination of a world direction w (x north, y west, z
// up).
AxisDirection DirectionOfWorld(const Eigen::Vector3d& w);

// The model's readings of pose i under p.
void ImuModel(const ImuParameters& p, std::size_t i, double gravity,
              double field, Eigen::Vector3d* a, Eigen::Vector3d* b);

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_IMU_PARTS_H_
