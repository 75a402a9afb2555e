// The analytic second-order bias of the norm fit (norm_bias.h).
#include "estimators/norm_fit/bias.h"

#include <Eigen/Cholesky>

#include "estimators/norm_fit/model.h"

namespace magcal::internal {

// With d = b - o, y = M d, n = |y|, v = y / n and P = (I - v v^T) / n:
//   dr/db = M^T v,   d2r/db2 = M^T P M,
//   dr/dM_jk = v_j d_k,   dr/do = -M^T v,
//   d(dr/dM_jk)/db = d_k (P M)_j. + v_j e_k^T,   d(dr/do)/db = -M^T P M.
// With t = S dr/db and q = P M t, the second term of E[psi] is
//   d_k q_j + v_j t_k (entry jk of M),  -M^T q (o);
// in the symmetric gauge an off-diagonal parameter moves M_jk and M_kj and
// takes the sum of both.
bool ExpectedScore(const Eigen::Vector3d& b, const Eigen::Vector3d& s, const Calibration& c,
                   Gauge gauge, Eigen::Matrix<double, 9, 1>* score,
                   Eigen::Matrix<double, 9, 1>* gradient) {
  const Eigen::Matrix3d& m = c.matrix;
  const Eigen::Vector3d d = b - c.offset;
  const Eigen::Vector3d y = m * d;
  const double n = y.norm();
  if (!(n > 0.0)) return false;
  const Eigen::Vector3d v = y / n;
  const Eigen::Matrix3d pm = (m - v * (v.transpose() * m)) / n;  // P M
  const Eigen::Vector3d rb = m.transpose() * v;
  const Eigen::Vector3d var = s.cwiseAbs2();
  const Eigen::Vector3d t = var.cwiseProduct(rb);
  const Eigen::Vector3d q = pm * t;
  // tr(S M^T P M) = sum_l var_l (M^T P M)_ll, (M^T P M)_ll = column l of
  // M dotted with column l of P M.
  const double trace = var.dot((m.cwiseProduct(pm)).colwise().sum().transpose());
  // The entries of M in the chart's order (j, k): 00 01 02 11 12 22.
  static constexpr int kRow[6] = {0, 0, 0, 1, 1, 2};
  static constexpr int kCol[6] = {0, 1, 2, 1, 2, 2};
  const bool symmetric = gauge == Gauge::kSymmetric;
  for (int a = 0; a < 6; ++a) {
    const int j = kRow[a], k = kCol[a];
    double g = v(j) * d(k);
    double h = d(k) * q(j) + v(j) * t(k);
    if (symmetric && j != k) {
      g += v(k) * d(j);
      h += d(j) * q(k) + v(k) * t(j);
    }
    (*gradient)(a) = g;
    (*score)(a) = 0.5 * trace * g + h;
  }
  gradient->tail<3>() = -rb;
  score->tail<3>() = -0.5 * trace * rb - m.transpose() * q;
  return true;
}

bool NormFitBias(const std::vector<Eigen::Vector3d>& on_surface,
                 const std::vector<Eigen::Vector3d>& s, const std::vector<double>& c,
                 const Calibration& calibration, Gauge gauge, FitModel model,
                 Eigen::Matrix<double, 9, 1>* bias, Eigen::MatrixXd* information,
                 const std::vector<Eigen::Vector3d>& information_noise) {
  Eigen::Matrix<double, 9, 9> a = Eigen::Matrix<double, 9, 9>::Zero();
  Eigen::Matrix<double, 9, 9> fisher = Eigen::Matrix<double, 9, 9>::Zero();
  Eigen::Matrix<double, 9, 1> sum = Eigen::Matrix<double, 9, 1>::Zero();
  Eigen::Matrix<double, 9, 1> score, gradient;
  for (std::size_t i = 0; i < on_surface.size(); ++i) {
    const Eigen::Vector3d& si = s.size() == 1 ? s[0] : s[i];
    if (!ExpectedScore(on_surface[i], si, calibration, gauge, &score, &gradient)) {
      return false;
    }
    const double ci = c.empty() ? 1.0 : c[i];
    a.selfadjointView<Eigen::Lower>().rankUpdate(gradient, ci);
    sum += ci * score;
    if (information != nullptr) {
      // r_b S r_b^T: the last three entries of the gradient are -r_b.
      const Eigen::Vector3d& ni = information_noise.empty() ? si : information_noise[i];
      const double variance = gradient.tail<3>().cwiseAbs2().dot(ni.cwiseAbs2());
      if (!(variance > 0.0)) return false;
      fisher.selfadjointView<Eigen::Lower>().rankUpdate(gradient, 1.0 / variance);
    }
  }
  const Eigen::MatrixXd basis = ModelBasis(model);
  if (information != nullptr) {
    *information = basis.transpose() * fisher.selfadjointView<Eigen::Lower>() * basis;
  }
  const Eigen::MatrixXd reduced =
      basis.transpose() * a.selfadjointView<Eigen::Lower>() * basis;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(reduced);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return false;
  const Eigen::VectorXd step = ldlt.solve(basis.transpose() * sum);
  if (!step.allFinite()) return false;
  *bias = -(basis * step);
  return true;
}

}  // namespace magcal::internal
