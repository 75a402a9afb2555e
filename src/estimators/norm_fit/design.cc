#include "estimators/norm_fit/design.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <cmath>
#include <cstddef>

#include "estimators/norm_fit/model.h"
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

// The quadratics u_x^2, u_y^2, u_z^2, u_x u_y, u_x u_z, u_y u_z (0 to 5):
// those of the scales a model fits, then those it holds.
struct Quadratics {
  std::vector<int> fitted, held;
  bool constant = false;  // one scale: the constant u^T u = 1
};

// The quadratics of `model` (none for the full model, which holds nothing).
Quadratics QuadraticsOf(FitModel model) {
  Quadratics q;
  switch (model) {
    case FitModel::kFull:
      break;
    case FitModel::kDiagonal:
      q.fitted = {0, 1, 2};
      q.held = {3, 4, 5};
      break;
    case FitModel::kSphere:
      q.constant = true;
      q.held = {0, 1, 2, 3, 4, 5};
      break;
    case FitModel::kOffsetOnly:
      q.held = {0, 1, 2, 3, 4, 5};
      break;
  }
  return q;
}

// The weighted regression of the held misfit, one row a point: in *x the
// columns u (the offset's), the constant (one scale), the fitted quadratics
// and the held ones, in *y the residual over F, each times the point's weight
// 1 / (the residual's noise along u), which goes in *weight. False where a
// point's direction or noise is not finite.
bool MisfitRegression(const std::vector<Eigen::Vector3d>& points,
                      const std::vector<Eigen::Vector3d>& sigmas, const Calibration& c,
                      double field, const Quadratics& quadratics, Eigen::MatrixXd* x,
                      Eigen::VectorXd* y, Eigen::VectorXd* weight) {
  const Eigen::Index n = x->rows();
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d v =
        c.matrix * (points[static_cast<std::size_t>(i)] - c.offset);
    const double norm = v.norm();
    if (!(norm > 0.0) || !std::isfinite(norm)) return false;
    const Eigen::Vector3d u = v / norm;
    // The residual's noise along u: the gradient u^T M times the channels'.
    double w = 1.0;
    if (!sigmas.empty()) {
      const double sd = (c.matrix.transpose() * u)
                            .cwiseProduct(sigmas[static_cast<std::size_t>(i)])
                            .norm();
      if (!(sd > 0.0) || !std::isfinite(sd)) return false;
      w = 1.0 / sd;
    }
    const double q[6] = {u.x() * u.x(), u.y() * u.y(), u.z() * u.z(),
                         u.x() * u.y(), u.x() * u.z(), u.y() * u.z()};
    Eigen::Index k = 0;
    for (int j = 0; j < 3; ++j) (*x)(i, k++) = w * u(j);
    if (quadratics.constant) (*x)(i, k++) = w;
    for (int j : quadratics.fitted) (*x)(i, k++) = w * q[j];
    for (int j : quadratics.held) (*x)(i, k++) = w * q[j];
    (*y)(i) = w * (norm - field) / field;
    (*weight)(i) = w;
  }
  return true;
}

// The most that what the model holds, within its stated sizes, could
// show: each held quadratic at its size (1 % of sensitivity for a square,
// tan 1 deg for a product, the coefficient of a triangular M's
// off-diagonal entry) less what the fitted columns absorb of it, the RMS
// of those summed (the triangle inequality: a bound on any combination).
double StatedFraction(const Eigen::MatrixXd& x, Eigen::Index p0,
                      const Eigen::ColPivHouseholderQR<Eigen::MatrixXd>& reduced,
                      const std::vector<int>& held, const Eigen::VectorXd& weight) {
  double stated = 0.0;
  for (std::size_t k = 0; k < held.size(); ++k) {
    const Eigen::VectorXd column = x.col(p0 + static_cast<Eigen::Index>(k));
    const Eigen::VectorXd visible =
        column - x.leftCols(p0) * reduced.solve(column);
    const double size =
        held[k] < 3 ? kHeldScaleFraction : std::tan(kHeldAngleDeg * kDegToRad);
    stated +=
        size * std::sqrt((visible.array() / weight.array()).square().mean());
  }
  return stated;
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

double ChiSquare999(int dof) {
  static constexpr double kQuantile[6] = {10.828, 13.816, 16.266,
                                          18.467, 20.515, 22.458};
  return dof >= 1 && dof <= 6 ? kQuantile[dof - 1]
                              : std::numeric_limits<double>::quiet_NaN();
}

HeldMisfit AssessHeldMisfit(const std::vector<Eigen::Vector3d>& points,
                            const std::vector<Eigen::Vector3d>& sigmas,
                            const Calibration& c, double field,
                            FitModel model) {
  HeldMisfit out;
  if (model == FitModel::kFull) return out;
  const Quadratics q = QuadraticsOf(model);
  const auto n = static_cast<Eigen::Index>(points.size());
  const Eigen::Index p0 =
      3 + (q.constant ? 1 : 0) + static_cast<Eigen::Index>(q.fitted.size());
  const Eigen::Index p1 = p0 + static_cast<Eigen::Index>(q.held.size());
  if (n <= p1 || !(field > 0.0)) return out;
  Eigen::MatrixXd x(n, p1);
  Eigen::VectorXd y(n), weight(n);
  if (!MisfitRegression(points, sigmas, c, field, q, &x, &y, &weight)) return out;
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> reduced(x.leftCols(p0));
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> augmented(x);
  reduced.setThreshold(1e-10);
  augmented.setThreshold(1e-10);
  const Eigen::VectorXd fit0 = x.leftCols(p0) * reduced.solve(y);
  const Eigen::VectorXd fit1 = x * augmented.solve(y);
  const double rss1 = (y - fit1).squaredNorm();
  const double drop = std::max(0.0, (y - fit0).squaredNorm() - rss1);
  out.dof = static_cast<int>(augmented.rank() - reduced.rank());
  const double variance = rss1 / static_cast<double>(n - augmented.rank());
  if (out.dof < 1 || !(variance > 0.0)) return out;
  out.evaluated = true;
  out.chi2 = drop / variance;
  // The part the held quadratics explain, RMS over the points, unweighted,
  // less what they explain of the noise alone (dof of the noise variance,
  // in expectation): about 0 where the model is right.
  const double explained =
      ((fit1 - fit0).array() / weight.array()).square().mean();
  out.structure_fraction = std::sqrt(
      explained * std::max(0.0, 1.0 - static_cast<double>(out.dof) / out.chi2));
  out.stated_fraction = StatedFraction(x, p0, reduced, q.held, weight);
  return out;
}

}  // namespace magcal::internal
