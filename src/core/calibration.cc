// The calibration model: applying M (b - o), gauges and the gauge-free quantities.
#include "magcal/calibration.h"

#include <cmath>
#include <cstring>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/SVD>

#include "estimators/common/gauge_free.h"
#include "magcal/units.h"

namespace magcal {

GaugeFreeParameters GaugeFreeFromSensor(const Eigen::Matrix3d& w,
                                        const Eigen::Vector3d& o) {
  const Eigen::Matrix<double, kGaugeFreeSize, 1> q =
      internal::GaugeFreeOf<double>(w, o, false);
  GaugeFreeParameters g;
  g.offset = q.segment<3>(kOffsetIndex);
  g.sensitivity = q.segment<3>(kSensitivityIndex);
  g.nonorthogonality_rad = q.segment<3>(kNonorthogonalityIndex);
  return g;
}

Eigen::Matrix<double, kGaugeFreeSize, 1> GaugeFreeVector(
    const Eigen::Matrix3d& w, const Eigen::Vector3d& o) {
  return internal::GaugeFreeOf<double>(w, o, true);
}

Eigen::Matrix3d MisalignmentRotation(const Eigen::Matrix3d& m,
                                     Eigen::Matrix3d* upper) {
  return internal::MisalignmentOf<double>(m.inverse(), upper);
}

Eigen::Vector3d RotationVectorDeg(const Eigen::Matrix3d& rotation) {
  return internal::RotationVectorOf<double>(rotation) * kRadToDeg;
}

GaugeFreeParameters GaugeFree(const Calibration& calibration) {
  // W = M^-1 through M scaled by a power of two near its largest entry
  // (exact), so that the determinant of a 3 x 3 inverse neither overflows
  // nor underflows for M in any units.
  const double largest = calibration.matrix.cwiseAbs().maxCoeff();
  const int k = largest > 0.0 && std::isfinite(largest) ? std::ilogb(largest) : 0;
  Eigen::Matrix3d scaled = calibration.matrix;
  for (int i = 0; i < 9; ++i) scaled.data()[i] = std::ldexp(scaled.data()[i], -k);
  // W 2^k: its sensitivities scaled back after (they square W's entries).
  GaugeFreeParameters g = GaugeFreeFromSensor(scaled.inverse(), calibration.offset);
  for (int j = 0; j < 3; ++j) g.sensitivity(j) = std::ldexp(g.sensitivity(j), -k);
  return g;
}

const char* ToString(Gauge gauge) {
  return gauge == Gauge::kSymmetric ? "symmetric" : "triangular";
}

bool GaugeFromString(const std::string& text, Gauge* gauge) {
  if (text == "triangular" ||
      text == "upper_triangular") {
    *gauge = Gauge::kUpperTriangular;
    return true;
  }
  if (text == "symmetric") {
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
