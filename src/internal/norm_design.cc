#include "internal/norm_design.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstddef>

#include "internal/fit_model.h"
#include "magcal/units.h"

namespace magcal::internal {
namespace {

// The points moved along M (b - o) onto the fitted surface |M (b - o)| = F:
// the noise's radial part removed, the design left.
std::vector<Eigen::Vector3d> OnFittedSurface(
    const std::vector<Eigen::Vector3d>& points, const Eigen::Matrix3d& u,
    const Eigen::Vector3d& o, double field) {
  const Eigen::Matrix3d w = u.inverse();
  std::vector<Eigen::Vector3d> out;
  out.reserve(points.size());
  for (const Eigen::Vector3d& b : points) {
    const Eigen::Vector3d y = u * (b - o);
    const double n = y.norm();
    out.push_back(n > 0.0 ? Eigen::Vector3d(o + w * (y * (field / n))) : b);
  }
  return out;
}

// The held directions of `model` in the chart, each at its stated size.
Eigen::MatrixXd HeldDirections(FitModel model, const Eigen::Matrix3d& u) {
  std::vector<Eigen::VectorXd> held;
  const double mean_diagonal = u.diagonal().mean();
  const double angle = std::tan(kHeldAngleDeg * kDegToRad) * mean_diagonal;
  if (model != FitModel::kFull) {
    for (int k : {1, 2, 4}) {
      held.push_back(Eigen::VectorXd::Unit(9, k) * angle);
    }
  }
  if (model == FitModel::kSphere || model == FitModel::kOffsetOnly) {
    for (int k : {0, 3, 5}) {
      held.push_back(Eigen::VectorXd::Unit(9, k) *
                     (kHeldScaleFraction * u(kUpperEntries[k][0], kUpperEntries[k][1])));
    }
  }
  Eigen::MatrixXd g(9, static_cast<Eigen::Index>(held.size()));
  for (std::size_t j = 0; j < held.size(); ++j)
    g.col(static_cast<Eigen::Index>(j)) = held[j];
  return g;
}

// sqrt(3 / sum_i 1 / sigma_i^2), sigma_i the noise along point i's normal.
double IdealOffsetStd(const std::vector<Eigen::Vector3d>& points,
                      const std::vector<Eigen::Vector3d>& sigmas,
                      const Eigen::Matrix3d& u, const Eigen::Vector3d& o) {
  double sum = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d normal =
        (u.transpose() * (u * (points[i] - o))).normalized();
    const double s2 = normal.cwiseProduct(sigmas[i]).squaredNorm();
    if (s2 > 0.0) sum += 1.0 / s2;
  }
  return std::sqrt(3.0 / sum);
}

// Each column of `error` (a change of the chart) as the change of the
// sensitivities s_j = sqrt((W W^T)_jj), W = M^-1, to first order:
// dW = -W dM W, d(W W^T) = dW W^T + W dW^T, ds_j = d(W W^T)_jj / (2 s_j).
Eigen::MatrixXd SensitivityShifts(const Eigen::Matrix3d& u,
                                  const Eigen::MatrixXd& error) {
  const Eigen::Matrix3d w = u.inverse();
  const Eigen::Vector3d s = (w * w.transpose()).diagonal().cwiseSqrt();
  Eigen::MatrixXd out(3, error.cols());
  for (Eigen::Index c = 0; c < error.cols(); ++c) {
    Eigen::Matrix3d dm = Eigen::Matrix3d::Zero();
    for (int k = 0; k < 6; ++k) dm(kUpperEntries[k][0], kUpperEntries[k][1]) = error(k, c);
    const Eigen::Matrix3d dw = -w * dm * w;
    const Eigen::Matrix3d dg = dw * w.transpose() + w * dw.transpose();
    out.col(c) = dg.diagonal().cwiseQuotient(2.0 * s);
  }
  return out;
}

}  // namespace

Eigen::MatrixXd NormOnlyInformation(
    const Eigen::Matrix3d& u, const Eigen::Vector3d& o,
    const std::vector<Eigen::Vector3d>& points,
    const std::vector<Eigen::Vector3d>& sigmas) {
  Eigen::Matrix<double, 9, 9> info = Eigen::Matrix<double, 9, 9>::Zero();
  for (std::size_t i = 0; i < points.size(); ++i) {
    // g = |M (b - o)|^2 - F^2 (docs/MATH.md section 5):
    //   grad_b g = 2 M^T M (b - o), dg/do = -grad_b g,
    //   dg/dM = 2 (M (b - o)) (b - o)^T.
    const Eigen::Vector3d d = points[i] - o;
    const Eigen::Vector3d y = u * d;
    const Eigen::Vector3d grad_b = 2.0 * u.transpose() * y;
    Eigen::Matrix<double, 9, 1> grad;
    for (int k = 0; k < 6; ++k)
      grad(k) = 2.0 * y(kUpperEntries[k][0]) * d(kUpperEntries[k][1]);
    grad.tail<3>() = -grad_b;
    // Var(g) to first order: grad_b g^T Sigma grad_b g, Sigma diagonal.
    const double var = grad_b.cwiseProduct(sigmas[i]).squaredNorm();
    info.noalias() += grad * grad.transpose() / var;
  }
  return info;
}

NormDesign AssessNormDesign(const std::vector<Eigen::Vector3d>& points,
                            const std::vector<Eigen::Vector3d>& sigmas,
                            const Calibration& c, double field,
                            FitModel model) {
  NormDesign out;
  const Eigen::Matrix3d u = ToGauge(c.matrix, Gauge::kUpperTriangular);
  if (points.empty() || !u.allFinite() || !c.offset.allFinite() ||
      !(field > 0.0))
    return out;
  const std::vector<Eigen::Vector3d> unit(points.size(),
                                          Eigen::Vector3d::Ones());
  const std::vector<Eigen::Vector3d>& s = sigmas.empty() ? unit : sigmas;
  const std::vector<Eigen::Vector3d> on =
      OnFittedSurface(points, u, c.offset, field);
  const Eigen::MatrixXd h = NormOnlyInformation(u, c.offset, on, s);
  const Eigen::MatrixXd basis = ModelBasis(model);
  const Eigen::MatrixXd a = basis.transpose() * h * basis;
  // Singular in the unit-free (Jacobi-scaled) form: nothing to judge; the
  // fit's own determinacy tests speak for it.
  const Eigen::VectorXd d = a.diagonal().cwiseSqrt().cwiseInverse();
  if (!d.allFinite()) return out;
  const Eigen::VectorXd eig = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(
                                  d.asDiagonal() * a * d.asDiagonal())
                                  .eigenvalues();
  if (!(eig(0) > 1e-14 * eig(eig.size() - 1))) return out;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(a);
  const Eigen::MatrixXd cov =
      ldlt.solve(Eigen::MatrixXd::Identity(a.rows(), a.cols()));
  out.offset_std = cov.bottomRightCorner<3, 3>().diagonal().cwiseSqrt();
  out.ideal_offset_std = IdealOffsetStd(on, s, u, c.offset);
  out.std_ratio = out.offset_std.maxCoeff() / out.ideal_offset_std;
  const Eigen::MatrixXd g = HeldDirections(model, u);
  out.held_offset_shift.setZero();
  out.held_sensitivity_shift.setZero();
  if (g.cols() > 0) {
    // A sensor off the model by g: the fit's free parameters take up
    // -A^-1 F^T H g (the omitted-variable shift of a linearized fit), and
    // the estimate misses the truth by that less g.
    const Eigen::MatrixXd error =
        basis * (-ldlt.solve(basis.transpose() * h * g)) - g;
    out.held_offset_shift = error.bottomRows<3>().rowwise().norm();
    out.held_sensitivity_shift = SensitivityShifts(u, error).rowwise().norm();
  }
  out.evaluated = true;
  return out;
}

}  // namespace magcal::internal
