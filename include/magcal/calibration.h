// The calibration model of eq 1 in the consistent form of docs/MATH.md section 1.
#ifndef MAGCAL_CALIBRATION_H_
#define MAGCAL_CALIBRATION_H_

#include <string>

#include <Eigen/Core>
#include <Eigen/LU>

namespace magcal {

// Forward (sensor) model:   b = W B + o + n
// Inverse (calibration):    B = M (b - o),  M = W^-1
// The paper's eq 1:         B = M b + b0,   b0 = -M o
// (the paper's eq 8 writes b0 = -o, right only when M = I).
//
// The measurement model, written once and templated on the scalar so that
// Apply() and every cost functor share it.
template <typename T>
Eigen::Matrix<T, 3, 1> ApplyCalibration(const Eigen::Matrix<T, 3, 3>& m,
                                        const Eigen::Matrix<T, 3, 1>& o,
                                        const Eigen::Matrix<T, 3, 1>& b) {
  return m * (b - o);
}

struct Calibration {
  Eigen::Matrix3d matrix = Eigen::Matrix3d::Identity();  // M
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();      // o, raw units

  // Calibrated field M (b - o).
  Eigen::Vector3d Apply(const Eigen::Vector3d& b) const {
    return ApplyCalibration<double>(matrix, offset, b);
  }
  // The additive constant of eq 1, b0 = -M o.
  Eigen::Vector3d Bias() const { return -matrix * offset; }
  // The sensor matrix W = M^-1.
  Eigen::Matrix3d SensorMatrix() const { return matrix.inverse(); }
};

// Quantities that do not depend on the gauge (docs/MATH.md section 1), used
// to compare estimators with each other and with the truth.
struct GaugeFreeParameters {
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // o, raw units
  // s_j = sqrt(G_jj), G = W W^T = (M^T M)^-1: raw units per field unit.
  Eigen::Vector3d sensitivity = Eigen::Vector3d::Zero();
  // gamma_ij = 90 deg - acos(G_ij / (s_i s_j)), radians, order xy, xz, yz.
  Eigen::Vector3d nonorthogonality_rad = Eigen::Vector3d::Zero();
};

GaugeFreeParameters GaugeFree(const Calibration& calibration);
// The same from a sensor matrix W and offset o.
GaugeFreeParameters GaugeFreeFromSensor(const Eigen::Matrix3d& w,
                                        const Eigen::Vector3d& o);

// The gauge-free quantities as one vector (the order of
// CramerRaoBound::covariance):
//   0-2   offset o (raw units)
//   3-5   sensitivities s_j = sqrt(G_jj) (raw units per field unit)
//   6-8   non-orthogonality gamma_xy, gamma_xz, gamma_yz (rad)
//   9-11  relative sensitivities s_j / mean(s) (dimensionless)
//   12-14 misalignment (rad): M = W^-1 = R U with U upper triangular
//         (positive diagonal) and R a rotation (MisalignmentRotation; the
//         rotation the norm-only gauge of docs/MATH.md section 4 removes);
//         the entries are vee((R - R^T) / 2) = sin(angle) axis, the
//         rotation vector of R to first order.
inline constexpr int kGaugeFreeSize = 15;
// Indices of the blocks above.
inline constexpr int kOffsetIndex = 0;
inline constexpr int kSensitivityIndex = 3;
inline constexpr int kNonorthogonalityIndex = 6;
inline constexpr int kRelativeSensitivityIndex = 9;
inline constexpr int kMisalignmentIndex = 12;

// The vector above for a sensor matrix W and offset o.
Eigen::Matrix<double, kGaugeFreeSize, 1> GaugeFreeVector(
    const Eigen::Matrix3d& w, const Eigen::Vector3d& o);

// M = R_mis U_M, U_M upper triangular with a positive diagonal (=
// ToGauge(M, kUpperTriangular)) and R_mis a rotation, the misalignment a
// norm-only fit cannot see: returns R_mis and sets *upper (if given) to
// U_M. Needs det M > 0.
Eigen::Matrix3d MisalignmentRotation(const Eigen::Matrix3d& m,
                                     Eigen::Matrix3d* upper = nullptr);
// The rotation vector (angle times axis) of a rotation by less than 180 deg,
// degrees.
Eigen::Vector3d RotationVectorDeg(const Eigen::Matrix3d& rotation);

// Gauges of eq 2 (docs/MATH.md section 4): |M (b - o)| is unchanged by M -> Q M.
enum class Gauge {
  kUpperTriangular,  // M upper triangular with a positive diagonal
  kSymmetric,        // M symmetric positive definite (MATLAB, PX4, Magneto)
};
const char* ToString(Gauge gauge);
bool GaugeFromString(const std::string& text, Gauge* gauge);

// The same M^T M in the other gauge: upper triangular by Cholesky of M^T M,
// symmetric by the polar decomposition M = Q P (returns P). Both require M
// non-singular; the result has a positive diagonal / is positive definite.
Eigen::Matrix3d ToGauge(const Eigen::Matrix3d& m, Gauge gauge);

}  // namespace magcal

#endif  // MAGCAL_CALIBRATION_H_
