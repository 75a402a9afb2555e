// The offset's standard-error inflation by the coverage (coverage_inflation.h).
#include "internal/coverage_inflation.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include <Eigen/Cholesky>

#include "internal/fit_model.h"
#include "internal/norm_cost.h"

namespace magcal::internal {
namespace {

// d vec(M) / d p (row-major vec, 9 x 6): GaugedMatrix is linear in p.
Eigen::Matrix<double, 9, 6> MatrixJacobian(Gauge gauge) {
  Eigen::Matrix<double, 9, 6> d;
  for (int k = 0; k < 6; ++k) {
    double p[6] = {0, 0, 0, 0, 0, 0};
    p[k] = 1.0;
    const Eigen::Matrix3d m = GaugedMatrix(p, gauge);
    for (int r = 0; r < 3; ++r) {
      for (int col = 0; col < 3; ++col) d(3 * r + col, k) = m(r, col);
    }
  }
  return d;
}

}  // namespace

double OffsetErrorInflation(const std::vector<Eigen::Vector3d>& points,
                            const std::vector<Eigen::Vector3d>& sigma,
                            const Calibration& c, Gauge gauge, FitModel model) {
  const Eigen::MatrixXd basis = ModelBasis(model);  // 9 x k, o last
  const int k = static_cast<int>(basis.cols());
  const Eigen::Matrix<double, 9, 6> dm = MatrixJacobian(gauge);
  const Eigen::Matrix3d& m = c.matrix;
  const bool weighted = !sigma.empty();
  Eigen::MatrixXd info = Eigen::MatrixXd::Zero(k, k);
  double sum_w = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d d = points[i] - c.offset;
    const Eigen::Vector3d y = m * d;
    const double norm = y.norm();
    if (!(norm > 0.0)) continue;
    const Eigen::Vector3d u = y / norm;
    // dr / d vec(M) = vec(u d^T) (row-major); dr / do = -M^T u.
    Eigen::Matrix<double, 9, 1> dvec, g9;
    for (int r = 0; r < 3; ++r) {
      for (int col = 0; col < 3; ++col) dvec(3 * r + col) = u(r) * d(col);
    }
    g9.head<6>() = dm.transpose() * dvec;
    g9.tail<3>() = -(m.transpose() * u);
    const Eigen::VectorXd g = basis.transpose() * g9;
    double w = 1.0;
    if (weighted) {
      const Eigen::Vector3d mu = m.transpose() * u;
      const double s2 = mu.dot(sigma[i].cwiseAbs2().cwiseProduct(mu));
      w = s2 > 0.0 ? 1.0 / s2 : 0.0;
    }
    info += w * g * g.transpose();
    sum_w += w;
  }
  if (!(sum_w > 0.0)) return 0.0;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(info);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return 0.0;
  const Eigen::Vector3d own =
      ldlt.solve(Eigen::MatrixXd::Identity(k, k)).diagonal().tail<3>();
  const Eigen::Vector3d ideal =
      (3.0 / sum_w) * (m.transpose() * m).inverse().diagonal();
  double worst = 0.0;
  for (int j = 0; j < 3; ++j) {
    if (!(own(j) > 0.0) || !(ideal(j) > 0.0)) return 0.0;
    worst = std::max(worst, std::sqrt(own(j) / ideal(j)));
  }
  return std::isfinite(worst) ? worst : 0.0;
}

}  // namespace magcal::internal
