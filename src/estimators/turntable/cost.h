// Cost functor of the known-angle turntable fit
// (magcal/turntable_fit.h, model (1); magcal/turntable_model.h): the weighted residual of one
// step.
#ifndef MAGCAL_ESTIMATORS_TURNTABLE_COST_H_
#define MAGCAL_ESTIMATORS_TURNTABLE_COST_H_

#include <algorithm>
#include <cmath>
#include <vector>

#include <ceres/autodiff_cost_function.h>
#include <ceres/sized_cost_function.h>

#include <Eigen/Core>
#include <Eigen/QR>

#include "magcal/turntable_model.h"

namespace magcal::internal {

// r = (TurntableReading(W, o, F, e, theta + zero_k, d_k, tau) - mean) / sigma
// per channel, for one step of sweep k at recorded angle theta (radians,
// after any reversal) and tau turns from the sweep's middle. The field
// magnitude F is a constant of the problem (the scale gauge).
//
// Parameter blocks: W (9, row-major), o (3), e (1), zero_k (1), d_k (3).
class TurntableStepCost {
 public:
  TurntableStepCost(int sweep_index, double theta_rad, double turns,
                    const Eigen::Vector3d& mean, const Eigen::Vector3d& sigma,
                    double magnitude)
      : k_(sweep_index),
        theta_rad_(theta_rad),
        turns_(turns),
        mean_(mean),
        inverse_sigma_(sigma.cwiseInverse()),
        magnitude_(magnitude) {}

  template <typename T>
  bool operator()(const T* w, const T* o, const T* elevation, const T* zero,
                  const T* drift, T* residual) const {
    const Eigen::Matrix<T, 3, 1> predicted =
        TurntableReading<T>(k_, w, o, T(magnitude_), elevation[0],
                            T(theta_rad_) + zero[0], drift, T(turns_));
    for (int j = 0; j < 3; ++j) {
      residual[j] = (predicted(j) - mean_(j)) * inverse_sigma_(j);
    }
    return true;
  }

  static ceres::CostFunction* Create(int sweep_index, double theta_rad,
                                     double turns, const Eigen::Vector3d& mean,
                                     const Eigen::Vector3d& sigma,
                                     double magnitude) {
    return new ceres::AutoDiffCostFunction<TurntableStepCost, 3, 9, 3, 1, 1, 3>(
        new TurntableStepCost(sweep_index, theta_rad, turns, mean, sigma,
                              magnitude));
  }

 private:
  int k_;
  double theta_rad_;
  double turns_;
  Eigen::Vector3d mean_;
  Eigen::Vector3d inverse_sigma_;
  double magnitude_;
};

// One sweep's steps in one cost function of 13 residuals: the exact
// reduction of its 3 n step residuals. The prediction of step i is linear in
// four coefficients per channel j, with fixed functions of the step,
//   b_ij = c0_j + c1_j cos theta_i + c2_j sin theta_i + c3_j tau_i,
//   c0 = o + F sin(e) W u,  c1 = F cos(e) W P,  c2 = F cos(e) W Q,  c3 = d,
// where u is sweep k's turntable axis in sensor axes and P = cos(z) p +
// sin(z) q, Q = cos(z) q - sin(z) p, with p and q the horizontal field's
// direction at table angles 0 and 90 deg (turntable_model.h): B_i =
// F sin(e) u + F cos(e) (cos(theta_i + z) p + sin(theta_i + z) q). With
// X_j the n x 4 design of channel j (rows phi_i / sigma_ij, phi_i = (1,
// cos theta_i, sin theta_i, tau_i)) and y_j its weighted means, the
// channel's cost is
//   |X_j c_j - y_j|^2 = |K_j (c_j - c*_j)|^2 + |y_j - X_j c*_j|^2
// (Pythagoras at the linear least-squares solution c*_j), where X_j P = Q R
// is its column-pivoted Householder QR and K_j = R P^T, so K_j^T K_j =
// X_j^T X_j. Residuals 4 j .. 4 j + 3 are K_j (c_j - c*_j); residual 12 is
// the constant sqrt(sum_j |y_j - X_j c*_j|^2), with a zero Jacobian. The
// cost, gradient and Gauss-Newton matrix are those of the per-step problem
// (TurntableStepCost), so Ceres takes the same steps, and J^T J is the same
// information. c* and the constant come from the QR solve and the explicit
// residuals, not from the normal equations, so that neither the partial
// sweeps' ill-conditioned designs nor a noise-free cost lose digits.
//
// The Jacobian is analytic: with s = sin e, co = cos e,
//   dc0_j/dW_jb = F s u_b,  dc1_j/dW_jb = F co P_b,  dc2_j/dW_jb = F co Q_b,
//   dc0_j/do_j = 1,  dc3_j/dd_j = 1,
//   dc/de = (F co (W u)_j, -F s (W P)_j, -F s (W Q)_j, 0),
//   dc/dz = (0, c2_j, -c1_j, 0)     (dP/dz = Q, dQ/dz = -P).
// Parameter blocks as TurntableStepCost: W (9, row-major), o (3), e (1),
// zero_k (1), d_k (3).
class TurntableSweepCost : public ceres::SizedCostFunction<13, 9, 3, 1, 1, 3> {
 public:
  // Steps i of sweep k: recorded angle theta_rad[i], turns[i] from the
  // sweep's middle, mean[i] and standard error sigma[i].
  TurntableSweepCost(int sweep_index, const std::vector<double>& theta_rad,
                     const std::vector<double>& turns,
                     const std::vector<Eigen::Vector3d>& mean,
                     const std::vector<Eigen::Vector3d>& sigma,
                     double magnitude)
      : magnitude_(magnitude) {
    const Eigen::Vector3d horizontal(0.0, 1.0, 0.0), axial(1.0, 0.0, 0.0);
    u_ = TurntableFieldInSensor<double>(sweep_index, axial, 0.0);
    p_ = TurntableFieldInSensor<double>(sweep_index, horizontal, 0.0);
    q_ = TurntableFieldInSensor<double>(sweep_index, horizontal,
                                        std::acos(0.0));
    const Eigen::Index n = static_cast<Eigen::Index>(theta_rad.size());
    const Eigen::Index rows = std::min<Eigen::Index>(n, 4);
    double constant = 0.0;
    for (int j = 0; j < 3; ++j) {
      Eigen::MatrixXd x(n, 4);
      Eigen::VectorXd y(n);
      for (Eigen::Index i = 0; i < n; ++i) {
        const double w = 1.0 / sigma[i](j);
        x.row(i) << w, w * std::cos(theta_rad[i]), w * std::sin(theta_rad[i]),
            w * turns[i];
        y(i) = w * mean[i](j);
      }
      const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(x);
      best_[j] = qr.solve(y);
      constant += (y - x * best_[j]).squaredNorm();
      Eigen::Matrix4d r = Eigen::Matrix4d::Zero();
      r.topRows(rows) =
          qr.matrixR().topRows(rows).template triangularView<Eigen::Upper>();
      k_[j] = r * qr.colsPermutation().transpose();
    }
    constant_ = std::sqrt(constant);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> w(
        parameters[0]);
    const Eigen::Map<const Eigen::Vector3d> o(parameters[1]);
    const double e = parameters[2][0], z = parameters[3][0];
    const Eigen::Map<const Eigen::Vector3d> d(parameters[4]);
    const double f = magnitude_, s = std::sin(e), co = std::cos(e);
    const Eigen::Vector3d big_p = std::cos(z) * p_ + std::sin(z) * q_;
    const Eigen::Vector3d big_q = std::cos(z) * q_ - std::sin(z) * p_;
    const Eigen::Vector3d wu = w * u_, wp = w * big_p, wq = w * big_q;
    const Eigen::Vector3d c0 = o + f * s * wu, c1 = f * co * wp,
                          c2 = f * co * wq;
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector4d c(c0(j), c1(j), c2(j), d(j));
      Eigen::Map<Eigen::Vector4d>(residuals + 4 * j) = k_[j] * (c - best_[j]);
    }
    residuals[12] = constant_;
    if (jacobians == nullptr) return true;
    if (jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 13, 9, Eigen::RowMajor>> jw(jacobians[0]);
      jw.setZero();
      Eigen::Matrix<double, 4, 3> dc;
      dc.row(0) = f * s * u_.transpose();
      dc.row(1) = f * co * big_p.transpose();
      dc.row(2) = f * co * big_q.transpose();
      dc.row(3).setZero();
      for (int j = 0; j < 3; ++j) {
        jw.block<4, 3>(4 * j, 3 * j) = k_[j] * dc;
      }
    }
    if (jacobians[1] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 13, 3, Eigen::RowMajor>> jo(jacobians[1]);
      jo.setZero();
      for (int j = 0; j < 3; ++j) jo.block<4, 1>(4 * j, j) = k_[j].col(0);
    }
    if (jacobians[2] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 13, 1>> je(jacobians[2]);
      for (int j = 0; j < 3; ++j) {
        je.segment<4>(4 * j) =
            k_[j] * Eigen::Vector4d(f * co * wu(j), -f * s * wp(j),
                                    -f * s * wq(j), 0.0);
      }
      je(12) = 0.0;
    }
    if (jacobians[3] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 13, 1>> jz(jacobians[3]);
      for (int j = 0; j < 3; ++j) {
        jz.segment<4>(4 * j) = k_[j] * Eigen::Vector4d(0.0, c2(j), -c1(j), 0.0);
      }
      jz(12) = 0.0;
    }
    if (jacobians[4] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 13, 3, Eigen::RowMajor>> jd(jacobians[4]);
      jd.setZero();
      for (int j = 0; j < 3; ++j) jd.block<4, 1>(4 * j, j) = k_[j].col(3);
    }
    return true;
  }

 private:
  double magnitude_;
  Eigen::Vector3d u_, p_, q_;
  Eigen::Matrix4d k_[3];
  Eigen::Vector4d best_[3];
  double constant_ = 0.0;
};

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_TURNTABLE_COST_H_
