// The norm fit's models (fit_model.h): their bases, Ceres manifolds, names and scales.
#include "estimators/norm_fit/model.h"

#include <cmath>

#include <Eigen/Cholesky>
#include <ceres/manifold.h>
#include <ceres/problem.h>

namespace magcal::internal {
namespace {

// The entries of M's 6 that are its diagonal (GaugedMatrix, either gauge).
constexpr int kDiagonalEntries[3] = {0, 3, 5};

// M's block moving in a linear subspace of its 6 entries: m = m0 + B delta,
// B 6 x k. Linear, so Plus and Minus are exact; Minus is the least-squares
// inverse (B^T B)^-1 B^T (y - x).
class SubspaceManifold : public ceres::Manifold {
 public:
  explicit SubspaceManifold(const Eigen::MatrixXd& basis)
      : basis_(basis),
        inverse_((basis.transpose() * basis).ldlt().solve(basis.transpose())) {}

  int AmbientSize() const override { return 6; }
  int TangentSize() const override { return static_cast<int>(basis_.cols()); }

  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    Eigen::Map<Eigen::Matrix<double, 6, 1>> out(x_plus_delta);
    out = Eigen::Map<const Eigen::Matrix<double, 6, 1>>(x) +
          basis_ * Eigen::Map<const Eigen::VectorXd>(delta, basis_.cols());
    return true;
  }
  bool PlusJacobian(const double*, double* jacobian) const override {
    Eigen::Map<RowMajor> out(jacobian, 6, basis_.cols());
    out = basis_;
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    Eigen::Map<Eigen::VectorXd> out(y_minus_x, basis_.cols());
    out = inverse_ * (Eigen::Map<const Eigen::Matrix<double, 6, 1>>(y) -
                      Eigen::Map<const Eigen::Matrix<double, 6, 1>>(x));
    return true;
  }
  bool MinusJacobian(const double*, double* jacobian) const override {
    Eigen::Map<RowMajor> out(jacobian, basis_.cols(), 6);
    out = inverse_;
    return true;
  }

 private:
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::MatrixXd basis_;    // 6 x k
  Eigen::MatrixXd inverse_;  // k x 6
};

// "the z offset", "M(1,2)": the parameter j of the full model's chart.
std::string ParameterName(int j, Gauge gauge) {
  static const char* const kOffsets[3] = {"x offset", "y offset", "z offset"};
  static const char* const kTriangular[6] = {"M(0,0)", "M(0,1)", "M(0,2)",
                                             "M(1,1)", "M(1,2)", "M(2,2)"};
  static const char* const kSymmetric[6] = {"M(0,0)", "M(0,1) = M(1,0)",
                                            "M(0,2) = M(2,0)", "M(1,1)",
                                            "M(1,2) = M(2,1)", "M(2,2)"};
  if (j >= 6) return kOffsets[j - 6];
  return gauge == Gauge::kSymmetric ? kSymmetric[j] : kTriangular[j];
}

// The offset-only start (see ModelStart).
Eigen::Vector3d OffsetAtRadius(const std::vector<Eigen::Vector3d>& points,
                               const Eigen::Vector3d& offset, double field) {
  if (points.empty()) return offset;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& b : points) centroid += b;
  centroid /= static_cast<double>(points.size());
  double v = 0.0;
  for (const Eigen::Vector3d& b : points) v += (b - centroid).squaredNorm();
  v /= static_cast<double>(points.size());
  const Eigen::Vector3d away = offset - centroid;
  if (!(away.norm() > 0.0)) return offset;
  const double t = field * field > v ? std::sqrt(field * field - v) : 0.0;
  return centroid + t * away.normalized();
}

// What each model is, in FitModel's order.
struct ModelFacts {
  int matrix_parameters;  // free entries of M
  const char* description;
};
const ModelFacts& Facts(FitModel model) {
  static const ModelFacts kFacts[4] = {
      {6, "full model (M with its cross-axis terms, and the offset)"},
      {3, "diagonal model (a scale per axis and the offset, no cross-axis terms)"},
      {1, "sphere model (one scale and the offset)"},
      {0, "offset-only model (the offset; M = I, the readings taken to be in field "
          "units)"}};
  return kFacts[static_cast<int>(model)];
}

}  // namespace

int MatrixParameters(FitModel model) { return Facts(model).matrix_parameters; }

Eigen::MatrixXd ModelBasis(FitModel model) {
  const int km = MatrixParameters(model);
  Eigen::MatrixXd basis = Eigen::MatrixXd::Zero(9, km + 3);
  basis.bottomRightCorner<3, 3>().setIdentity();
  if (model == FitModel::kFull) basis.topLeftCorner<6, 6>().setIdentity();
  for (int d = 0; d < 3; ++d) {
    if (model == FitModel::kDiagonal) basis(kDiagonalEntries[d], d) = 1.0;
    if (model == FitModel::kSphere) basis(kDiagonalEntries[d], 0) = 1.0;
  }
  return basis;
}

void RestrictToModel(FitModel model, double* m, ceres::Problem* problem) {
  if (model == FitModel::kFull) return;
  if (model == FitModel::kOffsetOnly) {
    problem->SetParameterBlockConstant(m);
    return;
  }
  const int km = MatrixParameters(model);
  problem->SetManifold(m, new SubspaceManifold(ModelBasis(model).topLeftCorner(6, km)));
}

void ProjectOnModel(FitModel model, double* m) {
  if (model == FitModel::kFull) return;
  for (int j : {1, 2, 4}) m[j] = 0.0;
  if (model == FitModel::kSphere) {
    const double s = (m[0] + m[3] + m[5]) / 3.0;
    for (int j : kDiagonalEntries) m[j] = s;
  } else if (model == FitModel::kOffsetOnly) {
    for (int j : kDiagonalEntries) m[j] = 1.0;
  }
}

Calibration ModelStart(const Calibration& start, FitModel model,
                       const std::vector<Eigen::Vector3d>& points, double field) {
  Calibration c = start;
  const Eigen::Vector3d columns = start.matrix.colwise().norm().transpose();
  switch (model) {
    case FitModel::kFull:
      break;
    case FitModel::kDiagonal:
      c.matrix = columns.asDiagonal();
      break;
    case FitModel::kSphere:
      c.matrix = Eigen::Matrix3d::Identity() * std::sqrt(columns.squaredNorm() / 3.0);
      break;
    case FitModel::kOffsetOnly:
      c.matrix = Eigen::Matrix3d::Identity();
      c.offset = OffsetAtRadius(points, start.offset, field);
      break;
  }
  return c;
}

std::vector<std::string> ModelParameterNames(FitModel model, Gauge gauge) {
  std::vector<std::string> names;
  switch (model) {
    case FitModel::kFull:
      for (int j = 0; j < 6; ++j) names.push_back(ParameterName(j, gauge));
      break;
    case FitModel::kDiagonal:
      for (int j : kDiagonalEntries) names.push_back(ParameterName(j, gauge));
      break;
    case FitModel::kSphere:
      names.push_back("s (M = s I)");
      break;
    case FitModel::kOffsetOnly:
      break;
  }
  for (int j = 6; j < 9; ++j) names.push_back(ParameterName(j, gauge));
  return names;
}

Eigen::VectorXd ModelParameterScales(FitModel model, const Eigen::Matrix3d& m,
                                     double field) {
  const int km = MatrixParameters(model);
  const double m_scale = m.norm() / std::sqrt(3.0);
  Eigen::VectorXd scale(km + 3);
  scale.head(km).setConstant(m_scale);
  scale.tail<3>().setConstant(field / m_scale);
  return scale;
}

std::string ModelDescription(FitModel model) { return Facts(model).description; }

}  // namespace magcal::internal
