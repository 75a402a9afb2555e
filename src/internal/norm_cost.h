// Cost functors of the norm fit (magcal/fit.h): the residual
//   r_i = w_i (|M (b_i - o)| - F),  w_i = 1 / sigma_i,
// of eq 2 in the gauged chart of MATH.md section 4. Parameter blocks: the 6
// free entries of M (GaugedMatrix) and the offset o (3).
#ifndef MAGCAL_INTERNAL_NORM_COST_H_
#define MAGCAL_INTERNAL_NORM_COST_H_

#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <ceres/autodiff_cost_function.h>
#include <ceres/cost_function.h>

#include "magcal/calibration.h"

namespace magcal::internal {

// M from its 6 free entries p:
//   kUpperTriangular  [p0 p1 p2; 0 p3 p4; 0 0 p5]
//   kSymmetric        [p0 p1 p2; p1 p3 p4; p2 p4 p5]
template <typename T>
Eigen::Matrix<T, 3, 3> GaugedMatrix(const T* p, Gauge gauge) {
  Eigen::Matrix<T, 3, 3> m;
  const T lower10 = gauge == Gauge::kSymmetric ? p[1] : T(0.0);
  const T lower20 = gauge == Gauge::kSymmetric ? p[2] : T(0.0);
  const T lower21 = gauge == Gauge::kSymmetric ? p[4] : T(0.0);
  m << p[0], p[1], p[2],
       lower10, p[3], p[4],
       lower20, lower21, p[5];
  return m;
}

// The inverse of GaugedMatrix for a matrix already in the gauge.
inline void GaugedParameters(const Eigen::Matrix3d& m, double* p) {
  p[0] = m(0, 0);
  p[1] = m(0, 1);
  p[2] = m(0, 2);
  p[3] = m(1, 1);
  p[4] = m(1, 2);
  p[5] = m(2, 2);
}

// One point, automatic derivatives: the plain formulation (one residual
// block per point), kept as the reference for the analytic Jacobian and
// for the benchmark.
class NormResidual {
 public:
  NormResidual(const Eigen::Vector3d& b, double field, double weight,
               Gauge gauge)
      : b_(b), field_(field), weight_(weight), gauge_(gauge) {}

  template <typename T>
  bool operator()(const T* m, const T* o, T* residual) const {
    const Eigen::Matrix<T, 3, 3> mm = GaugedMatrix(m, gauge_);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> offset(o);
    const Eigen::Matrix<T, 3, 1> field =
        ApplyCalibration<T>(mm, offset, b_.cast<T>());
    residual[0] = T(weight_) * (field.norm() - T(field_));
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& b, double field,
                                     double weight, Gauge gauge) {
    return new ceres::AutoDiffCostFunction<NormResidual, 1, 6, 3>(
        new NormResidual(b, field, weight, gauge));
  }

 private:
  Eigen::Vector3d b_;
  double field_;
  double weight_;
  Gauge gauge_;
};

// `count` points in one cost function with `count` residuals and the
// analytic Jacobian. With e = b - o, y = M e, g = y / |y|:
//   dr/dM_ab = w g_a e_b,   dr/do = -w M^T g,
// and for the symmetric gauge an off-diagonal parameter collects both
// entries it stands for. The points and weights are not copied: they must
// outlive the cost function (the fit owns them for the solve).
class NormResidualBlock : public ceres::CostFunction {
 public:
  NormResidualBlock(const Eigen::Vector3d* points, const double* weights,
                    int count, double field, Gauge gauge)
      : points_(points),
        weights_(weights),
        count_(count),
        field_(field),
        gauge_(gauge) {
    set_num_residuals(count);
    mutable_parameter_block_sizes()->push_back(6);
    mutable_parameter_block_sizes()->push_back(3);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Matrix3d m = GaugedMatrix(parameters[0], gauge_);
    const Eigen::Map<const Eigen::Vector3d> o(parameters[1]);
    const bool symmetric = gauge_ == Gauge::kSymmetric;
    double* jm = jacobians != nullptr ? jacobians[0] : nullptr;
    double* jo = jacobians != nullptr ? jacobians[1] : nullptr;
    for (int i = 0; i < count_; ++i) {
      const Eigen::Vector3d e = points_[i] - o;
      const Eigen::Vector3d y = m * e;  // ApplyCalibration(m, o, b)
      const double norm = y.norm();
      const double w = weights_[i];
      residuals[i] = w * (norm - field_);
      if (jm == nullptr && jo == nullptr) continue;
      if (!(norm > 0.0)) return false;  // a point at the offset
      const Eigen::Vector3d g = (w / norm) * y;
      if (jm != nullptr) {
        double* row = jm + 6 * i;
        row[0] = g(0) * e(0);
        row[1] = g(0) * e(1);
        row[2] = g(0) * e(2);
        row[3] = g(1) * e(1);
        row[4] = g(1) * e(2);
        row[5] = g(2) * e(2);
        if (symmetric) {
          row[1] += g(1) * e(0);
          row[2] += g(2) * e(0);
          row[4] += g(2) * e(1);
        }
      }
      if (jo != nullptr) {
        const Eigen::Vector3d d = -(m.transpose() * g);
        jo[3 * i + 0] = d(0);
        jo[3 * i + 1] = d(1);
        jo[3 * i + 2] = d(2);
      }
    }
    return true;
  }

 private:
  const Eigen::Vector3d* points_;
  const double* weights_;
  int count_;
  double field_;
  Gauge gauge_;
};

}  // namespace magcal::internal

#endif  // MAGCAL_INTERNAL_NORM_COST_H_
