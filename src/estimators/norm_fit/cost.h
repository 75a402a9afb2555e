// Cost functors of the norm fit (magcal/fit.h): the residual
//   r_i = w_i (|M (b_i - o)| - F),  w_i = 1 / sigma_i,
// of eq 2 in the gauged chart of docs/MATH.md section 4. Parameter blocks: the 6
// free entries of M (GaugedMatrix) and the offset o (3).
#ifndef MAGCAL_ESTIMATORS_NORM_FIT_COST_H_
#define MAGCAL_ESTIMATORS_NORM_FIT_COST_H_

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <ceres/autodiff_cost_function.h>
#include <ceres/cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/sized_cost_function.h>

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

// All points in one cost function with 10 residuals: an exact Gauss-Newton
// reduction of the n-residual problem. At each evaluation point, with J
// (n x 9) and r (n) the Jacobian and residuals of NormResidualBlock,
//   H = J^T J,  g = J^T r,  H = K^T K  (K = Lambda^1/2 V^T D^-1 from the
//   eigen-decomposition of the Jacobi-scaled H~ = D H D = V Lambda V^T),
//   residuals rho = (z, t),  z = Lambda^-1/2 V^T D g,  t = sqrt(r^T r - |z|^2),
//   Jacobian [K; 0].
// Then |rho|^2 = r^T r, [K; 0]^T rho = g and [K; 0]^T [K; 0] = H: the cost,
// gradient and Gauss-Newton (Levenberg-Marquardt) model are those of the
// full problem, so Ceres takes exactly the same steps, while each iteration
// touches a 10 x 9 Jacobian instead of an n x 9 one. The reported Jacobian
// is not the derivative of rho (rho is defined only through the model), so
// it is checked against autodiff through H and g, not by numeric
// differentiation. The inverse of its information gives H^-1, the covariance of the
// full problem.
//
// A robust loss rho(s), s = r_i^2, enters point by point, as Ceres applies
// a loss to each residual block of the per-point problem (Ceres'
// internal/ceres/corrector.cc): the cost is sum rho(s_i), and each point's
// residual and Jacobian row are scaled by sqrt(rho'_i), r~_i = sqrt(rho'_i)
// r_i and J~_i = sqrt(rho'_i) J_i. The reduction is then that of the
// corrected residuals,
//   H = sum rho'_i J_i^T J_i,  g = sum rho'_i J_i^T r_i,
// the gradient of the robust cost and the model Ceres' solver builds for the
// per-point problem, so the steps are again the same: each evaluation
// re-weights the points by rho'(r_i^2) at the current residuals and solves
// the weighted problem's model, iteratively re-weighted least squares with
// Ceres' step control around it. Its fixed point, sum rho'_i r_i
// dr_i/dtheta = 0, is the robust cost's stationary point: the per-point
// formulation's minimum. The cost stays exact through t: |z|^2 = |P r~|^2 <=
// sum rho'_i s_i (P a projection), and a loss concave in s with rho(0) = 0
// has rho'(s) s <= rho(s), so |z|^2 <= sum rho_i and t = sqrt(sum rho_i -
// |z|^2) is real. That holds for the losses the fit uses (Huber, Cauchy:
// rho'' <= 0 everywhere). A loss with rho'' > 0 somewhere (Ceres'
// TolerantLoss) would need Ceres' second-order correction, whose corrected
// residuals can have |r~|^2 > sum rho, beyond what 10 residuals can carry:
// Evaluate returns false there (the solve fails instead of minimising
// another cost).
class NormResidualNormalEquations : public ceres::SizedCostFunction<10, 6, 3> {
 public:
  // Copies the points into a 3 x n matrix (one column a point), so that
  // each evaluation runs over columns with vectorized array operations.
  // `loss` (or null: plain least squares) is owned by the cost function.
  NormResidualNormalEquations(const Eigen::Vector3d* points,
                              const double* weights, int count, double field,
                              Gauge gauge,
                              std::unique_ptr<ceres::LossFunction> loss = nullptr)
      : points_(3, count),
        weights_(count),
        field_(field),
        gauge_(gauge),
        loss_(std::move(loss)) {
    for (int i = 0; i < count; ++i) {
      points_.col(i) = points[i];
      weights_(i) = weights[i];
    }
  }

  // The full problem's H = J^T J, g = J^T r and r^T r at the parameters
  // (h == nullptr: r^T r only).
  bool NormalEquations(double const* const* parameters,
                       Eigen::Matrix<double, 9, 9>* h,
                       Eigen::Matrix<double, 9, 1>* g, double* rr) const {
    const Eigen::Matrix3d m = GaugedMatrix(parameters[0], gauge_);
    const Eigen::Map<const Eigen::Vector3d> o(parameters[1]);
    const bool symmetric = gauge_ == Gauge::kSymmetric;
    // Chunks of columns that stay in cache; J^T J and J^T r accumulate as
    // matrix products of a chunk's 9 x c Jacobian rows.
    constexpr Eigen::Index kChunk = 1024;
    const Eigen::Index n = points_.cols();
    Eigen::Matrix<double, 9, 9> hh = Eigen::Matrix<double, 9, 9>::Zero();
    Eigen::Matrix<double, 9, 1> gg = Eigen::Matrix<double, 9, 1>::Zero();
    Eigen::Matrix<double, 3, Eigen::Dynamic> e, y, u;
    Eigen::Array<double, 1, Eigen::Dynamic> norm, r, jacobian_scale;
    Eigen::Matrix<double, 9, Eigen::Dynamic> rows;
    double sum = 0.0;
    for (Eigen::Index begin = 0; begin < n; begin += kChunk) {
      const Eigen::Index c = std::min(kChunk, n - begin);
      e = points_.middleCols(begin, c).colwise() - o;
      y.noalias() = m * e;  // ApplyCalibration(m, o, b), column by column
      norm = y.colwise().norm().array();
      const auto w = weights_.segment(begin, c);
      r = w * (norm - field_);
      if (loss_ != nullptr) {
        sum += Robustify(h != nullptr, &r, &jacobian_scale);
      } else {
        sum += r.square().sum();
      }
      if (h == nullptr) continue;
      if (!(norm.minCoeff() > 0.0)) return false;  // a point at the offset
      if (loss_ != nullptr) {
        u = (y.array().rowwise() * (w * jacobian_scale / norm)).matrix();
      } else {
        u = (y.array().rowwise() * (w / norm)).matrix();  // w g
      }
      rows.resize(9, c);
      rows.row(0) = u.row(0).cwiseProduct(e.row(0));
      rows.row(1) = u.row(0).cwiseProduct(e.row(1));
      rows.row(2) = u.row(0).cwiseProduct(e.row(2));
      rows.row(3) = u.row(1).cwiseProduct(e.row(1));
      rows.row(4) = u.row(1).cwiseProduct(e.row(2));
      rows.row(5) = u.row(2).cwiseProduct(e.row(2));
      if (symmetric) {
        rows.row(1) += u.row(1).cwiseProduct(e.row(0));
        rows.row(2) += u.row(2).cwiseProduct(e.row(0));
        rows.row(4) += u.row(2).cwiseProduct(e.row(1));
      }
      rows.bottomRows<3>().noalias() = -(m.transpose() * u);
      hh.selfadjointView<Eigen::Lower>().rankUpdate(rows);  // += rows rows^T
      gg.noalias() += rows * r.matrix().transpose();
    }
    if (h != nullptr) {
      *h = hh.selfadjointView<Eigen::Lower>();
      *g = gg;
    }
    *rr = sum;
    return std::isfinite(sum);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    Eigen::Map<Eigen::Matrix<double, 10, 1>> rho(residuals);
    Eigen::Matrix<double, 9, 9> h;
    Eigen::Matrix<double, 9, 1> g;
    double rr = 0.0;
    if (jacobians == nullptr) {
      // Only the cost is asked for: any vector of norm |r|.
      if (!NormalEquations(parameters, nullptr, nullptr, &rr)) return false;
      rho.setZero();
      rho(9) = std::sqrt(rr);
      return true;
    }
    if (!NormalEquations(parameters, &h, &g, &rr)) return false;
    Eigen::Matrix<double, 9, 1> d;  // D = diag(1 / sqrt(H_jj))
    for (int j = 0; j < 9; ++j) d(j) = h(j, j) > 0.0 ? 1.0 / std::sqrt(h(j, j)) : 1.0;
    const Eigen::Matrix<double, 9, 9> scaled = d.asDiagonal() * h * d.asDiagonal();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> eig(scaled);
    if (eig.info() != Eigen::Success) return false;
    const Eigen::Matrix<double, 9, 1> lambda = eig.eigenvalues().cwiseMax(0.0);
    const double floor = 1e-15 * lambda.maxCoeff();
    const Eigen::Matrix<double, 9, 1> vdg =
        eig.eigenvectors().transpose() * d.cwiseProduct(g);
    Eigen::Matrix<double, 9, 1> z;
    for (int k = 0; k < 9; ++k) {
      z(k) = lambda(k) > floor ? vdg(k) / std::sqrt(lambda(k)) : 0.0;
    }
    rho.head<9>() = z;
    rho(9) = std::sqrt(std::max(rr - z.squaredNorm(), 0.0));
    // K = Lambda^1/2 V^T D^-1, rows k, columns j (row-major jacobians).
    Eigen::Matrix<double, 9, 9> k =
        lambda.cwiseSqrt().asDiagonal() * eig.eigenvectors().transpose() *
        d.cwiseInverse().asDiagonal();
    if (jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 10, 6, Eigen::RowMajor>> jm(jacobians[0]);
      jm.topRows<9>() = k.leftCols<6>();
      jm.row(9).setZero();
    }
    if (jacobians[1] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 10, 3, Eigen::RowMajor>> jo(jacobians[1]);
      jo.topRows<9>() = k.rightCols<3>();
      jo.row(9).setZero();
    }
    return true;
  }

 private:
  // The loss at each residual of `r`: returns sum rho(r_i^2); with
  // `corrected`, `r` becomes the corrected residuals sqrt(rho'_i) r_i and
  // `scale` the factors sqrt(rho'_i) of the Jacobian rows (Ceres' Corrector
  // for one residual where rho'' <= 0). NaN where rho'' > 0 at a point
  // (outside the reduction, see above) or rho' < 0.
  double Robustify(bool corrected, Eigen::Array<double, 1, Eigen::Dynamic>* r,
                   Eigen::Array<double, 1, Eigen::Dynamic>* scale) const {
    double sum = 0.0;
    if (corrected) scale->resize(r->size());
    for (Eigen::Index i = 0; i < r->size(); ++i) {
      const double s = (*r)(i) * (*r)(i);
      double rho[3];
      loss_->Evaluate(s, rho);
      if (rho[2] > 0.0 || !(rho[1] >= 0.0)) {
        return std::numeric_limits<double>::quiet_NaN();
      }
      sum += rho[0];
      if (!corrected) continue;
      const double sqrt_rho1 = std::sqrt(rho[1]);
      (*scale)(i) = sqrt_rho1;
      (*r)(i) *= sqrt_rho1;
    }
    return sum;
  }

  Eigen::Matrix<double, 3, Eigen::Dynamic> points_;
  Eigen::Array<double, 1, Eigen::Dynamic> weights_;
  double field_;
  Gauge gauge_;
  std::unique_ptr<ceres::LossFunction> loss_;
};

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_NORM_FIT_COST_H_
