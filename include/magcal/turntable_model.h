// The turntable measurement model of docs/MATH.md section 2, written once:
//   b = W R_k(-(theta + zero_k)) C_k f_table + o + d_k tau
// for a step of sweep k at table angle theta. Templated on the scalar so
// that the simulator, the known-angle fit's cost functor and the Cramer-Rao
// bound share it. Gauge: none here (the fit's phi = 0 gauge is
// TurntableFieldInTable); contract: angles in radians, k in 0..2.
#ifndef MAGCAL_TURNTABLE_MODEL_H_
#define MAGCAL_TURNTABLE_MODEL_H_

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace magcal {

// C_k, the mount of sweep k (docs/MATH.md section 2): sensor axis (k + i) % 3
// lies along table axis t_{i+1}.
inline Eigen::Matrix3d MountMatrixOf(int k) {
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 3; ++i) c((k + i) % 3, i) = 1.0;
  return c;
}

// R_k(a), the rotation about sensor axis k by `a` radians (eq 3).
template <typename T>
Eigen::Matrix<T, 3, 3> AxisRotation(int k, const T& angle_rad) {
  return Eigen::AngleAxis<T>(angle_rad,
                             Eigen::Matrix<T, 3, 1>::Unit(k))
      .toRotationMatrix();
}

// The field in sensor axes at true rotation angle `angle_rad` of sweep k,
// B = R_k(-angle) C_k f_table. Linear in f_table.
template <typename T>
Eigen::Matrix<T, 3, 1> TurntableFieldInSensor(
    int k, const Eigen::Matrix<T, 3, 1>& f_table, const T& angle_rad) {
  const Eigen::Matrix<T, 3, 3> rc =
      AxisRotation<T>(k, -angle_rad) * MountMatrixOf(k).template cast<T>();
  return rc * f_table;
}

// The field in table axes in the fit's gauge (phi = 0): F (sin e, cos e, 0).
template <typename T>
Eigen::Matrix<T, 3, 1> TurntableFieldInTable(const T& magnitude,
                                             const T& elevation_rad) {
  using std::cos;
  using std::sin;
  return Eigen::Matrix<T, 3, 1>(magnitude * sin(elevation_rad),
                                magnitude * cos(elevation_rad), T(0));
}

// The predicted raw reading of one step in the fit's gauge. `w_row_major`
// holds W row-major, `drift` d_k, `turns` tau.
template <typename T>
Eigen::Matrix<T, 3, 1> TurntableReading(int k, const T* w_row_major,
                                        const T* offset, const T& magnitude,
                                        const T& elevation_rad,
                                        const T& angle_rad, const T* drift,
                                        const T& turns) {
  const Eigen::Map<const Eigen::Matrix<T, 3, 3, Eigen::RowMajor>> w(
      w_row_major);
  const Eigen::Map<const Eigen::Matrix<T, 3, 1>> o(offset);
  const Eigen::Map<const Eigen::Matrix<T, 3, 1>> d(drift);
  const Eigen::Matrix<T, 3, 1> b = TurntableFieldInSensor<T>(
      k, TurntableFieldInTable<T>(magnitude, elevation_rad), angle_rad);
  return w * b + o + d * turns;
}

}  // namespace magcal

#endif  // MAGCAL_TURNTABLE_MODEL_H_
