// The unit-free Fisher information of a Ceres problem (information.h).
#include "estimators/common/information.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Eigenvalues>
#include <ceres/ceres.h>

namespace magcal::internal {

bool Information::Covariance(double min_ratio, Eigen::MatrixXd* covariance) const {
  if (!evaluated || !(ratio >= min_ratio) || !(ratio > 0.0)) return false;
  const Eigen::VectorXd inverse = eigenvalues.cwiseInverse();
  *covariance = scale.asDiagonal() *
                (eigenvectors * inverse.asDiagonal() * eigenvectors.transpose()) *
                scale.asDiagonal();
  return covariance->allFinite();
}

std::vector<int> PoorlyDetermined(const Eigen::MatrixXd& covariance,
                                  const Eigen::VectorXd& scale, double max_fraction,
                                  double* worst) {
  std::vector<int> out;
  *worst = 0.0;
  for (int j = 0; j < scale.size() && j < covariance.rows(); ++j) {
    const double ratio = std::sqrt(std::max(covariance(j, j), 0.0)) / scale(j);
    if (!(ratio <= max_fraction)) out.push_back(j);
    if (!(ratio <= *worst)) *worst = ratio;
  }
  return out;
}

namespace {

// "a, b, c": the names of `indices`.
std::string NameList(const std::vector<std::string>& names,
                     const std::vector<int>& indices) {
  std::string out;
  for (int j : indices) {
    out += (out.empty() ? "" : ", ") + names[static_cast<std::size_t>(j)];
  }
  return out;
}

}  // namespace

std::string UndeterminedMessage(const std::vector<std::string>& names,
                                const std::vector<int>& poor, double worst,
                                double max_fraction, const std::string& advice) {
  char buf[160];
  std::snprintf(buf, sizeof buf, " is up to %.3g times its scale (at most %.3g). ", worst,
                max_fraction);
  return "the data do not determine every parameter: the standard error of " +
         NameList(names, poor) + buf + advice;
}

std::string UndeterminedMessage(const std::vector<std::string>& names,
                                const Information& info, double min_ratio,
                                const std::string& advice) {
  std::vector<int> direction;
  const Eigen::VectorXd v = info.eigenvectors.col(0);
  for (int j = 0; j < v.size() && j < static_cast<int>(names.size()); ++j) {
    if (!(std::abs(v(j)) < 0.3)) direction.push_back(j);
  }
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "the data do not determine every parameter: the unit-free "
                "information's smallest eigenvalue is %.2g of its largest (at least "
                "%.2g is needed); the undetermined direction is mostly ",
                info.ratio, min_ratio);
  return buf + NameList(names, direction) + ". " + advice;
}

Information EvaluateInformation(ceres::Problem* problem,
                                const std::vector<double*>& blocks) {
  Information info;
  ceres::Problem::EvaluateOptions options;
  options.parameter_blocks = blocks;
  options.apply_loss_function = true;
  ceres::CRSMatrix jacobian;
  double cost = 0.0;
  if (!problem->Evaluate(options, &cost, nullptr, nullptr, &jacobian)) return info;
  const int n = jacobian.num_cols;
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd row(n);
  for (int r = 0; r < jacobian.num_rows; ++r) {
    row.setZero();
    for (int k = jacobian.rows[r]; k < jacobian.rows[r + 1]; ++k) {
      row(jacobian.cols[k]) = jacobian.values[k];
    }
    h.selfadjointView<Eigen::Lower>().rankUpdate(row);
  }
  h = h.selfadjointView<Eigen::Lower>();
  if (!h.allFinite()) return info;
  info.h = h;
  info.scale.resize(n);
  for (int j = 0; j < n; ++j) {
    info.scale(j) = h(j, j) > 0.0 ? 1.0 / std::sqrt(h(j, j)) : 0.0;
  }
  const Eigen::MatrixXd scaled =
      info.scale.asDiagonal() * h * info.scale.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(scaled);
  if (eig.info() != Eigen::Success) return info;
  info.eigenvalues = eig.eigenvalues();
  info.eigenvectors = eig.eigenvectors();
  const double largest = info.eigenvalues(n - 1);
  info.ratio = largest > 0.0 ? std::max(info.eigenvalues(0), 0.0) / largest : 0.0;
  for (int j = 0; j < n; ++j) {
    if (!(info.scale(j) > 0.0)) info.ratio = 0.0;  // a parameter nothing sees
  }
  info.evaluated = true;
  return info;
}

}  // namespace magcal::internal
