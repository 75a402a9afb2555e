#include "magcal/calibration.h"

#include <cmath>
#include <cstring>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/SVD>

namespace magcal {

GaugeFreeParameters GaugeFreeFromSensor(const Eigen::Matrix3d& w,
                                        const Eigen::Vector3d& o) {
  GaugeFreeParameters g;
  g.offset = o;
  const Eigen::Matrix3d gram = w * w.transpose();  // G = W W^T
  for (int j = 0; j < 3; ++j) g.sensitivity(j) = std::sqrt(gram(j, j));
  const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
  for (int k = 0; k < 3; ++k) {
    const int i = pairs[k][0], j = pairs[k][1];
    double c = gram(i, j) / (g.sensitivity(i) * g.sensitivity(j));
    c = std::max(-1.0, std::min(1.0, c));
    // gamma_ij = 90 deg - acos(c) = asin(c)
    g.nonorthogonality_rad(k) = std::asin(c);
  }
  return g;
}

GaugeFreeParameters GaugeFree(const Calibration& calibration) {
  return GaugeFreeFromSensor(calibration.matrix.inverse(), calibration.offset);
}

const char* ToString(Gauge gauge) {
  return gauge == Gauge::kSymmetric ? "symmetric" : "triangular";
}

bool GaugeFromString(const char* text, Gauge* gauge) {
  if (std::strcmp(text, "triangular") == 0 ||
      std::strcmp(text, "upper_triangular") == 0) {
    *gauge = Gauge::kUpperTriangular;
    return true;
  }
  if (std::strcmp(text, "symmetric") == 0) {
    *gauge = Gauge::kSymmetric;
    return true;
  }
  return false;
}

Eigen::Matrix3d ToGauge(const Eigen::Matrix3d& m, Gauge gauge) {
  if (gauge == Gauge::kUpperTriangular) {
    // M^T M = R^T R with R = L^T upper triangular, positive diagonal.
    Eigen::LLT<Eigen::Matrix3d> llt(m.transpose() * m);
    if (llt.info() != Eigen::Success) {
      throw std::invalid_argument("ToGauge: matrix is singular");
    }
    return llt.matrixU();
  }
  // Polar decomposition M = Q P, P = V S V^T from M = U S V^T.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU |
                                               Eigen::ComputeFullV);
  if (svd.singularValues()(2) <= 0.0) {
    throw std::invalid_argument("ToGauge: matrix is singular");
  }
  const Eigen::Matrix3d v = svd.matrixV();
  Eigen::Matrix3d p = v * svd.singularValues().asDiagonal() * v.transpose();
  return 0.5 * (p + p.transpose());
}

}  // namespace magcal
