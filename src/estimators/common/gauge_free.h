// The gauge-free quantities of docs/MATH.md section 1 (offset,
// sensitivities, non-orthogonality, relative sensitivities, misalignment)
// from the sensor matrix W = M^-1 and the offset o, written once and
// templated on the scalar so that the double results and the delta method's
// Jacobians (DeltaJacobian) come from the same code. Vector layout:
// kGaugeFreeSize and the k...Index constants of magcal/calibration.h.
#ifndef MAGCAL_ESTIMATORS_COMMON_GAUGE_FREE_H_
#define MAGCAL_ESTIMATORS_COMMON_GAUGE_FREE_H_

#include <cmath>

#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>

#include "magcal/calibration.h"

namespace magcal::internal {

// Inverse of an upper-triangular 3x3 matrix [a b c; 0 d e; 0 0 f].
template <typename T>
Eigen::Matrix<T, 3, 3> UpperTriangularInverse(const Eigen::Matrix<T, 3, 3>& u) {
  const T a = u(0, 0), b = u(0, 1), c = u(0, 2), d = u(1, 1), e = u(1, 2),
          f = u(2, 2);
  Eigen::Matrix<T, 3, 3> r;
  r(0, 0) = T(1.0) / a;
  r(0, 1) = -b / (a * d);
  r(0, 2) = (b * e - c * d) / (a * d * f);
  r(1, 0) = T(0.0);
  r(1, 1) = T(1.0) / d;
  r(1, 2) = -e / (d * f);
  r(2, 0) = T(0.0);
  r(2, 1) = T(0.0);
  r(2, 2) = T(1.0) / f;
  return r;
}

// M = W^-1 = R U with U upper triangular (positive diagonal) and R a
// rotation: G = W W^T = T T^T with T = U^-1 upper triangular (a Cholesky
// factorization from the last row up), W = T R^T. Returns R; sets *u to U
// when given. Needs det W > 0.
template <typename T>
Eigen::Matrix<T, 3, 3> MisalignmentOf(const Eigen::Matrix<T, 3, 3>& w,
                                      Eigen::Matrix<T, 3, 3>* u = nullptr) {
  using std::sqrt;
  const Eigen::Matrix<T, 3, 3> g = w * w.transpose();
  Eigen::Matrix<T, 3, 3> t;
  t(1, 0) = t(2, 0) = t(2, 1) = T(0.0);
  t(2, 2) = sqrt(g(2, 2));
  t(1, 2) = g(1, 2) / t(2, 2);
  t(0, 2) = g(0, 2) / t(2, 2);
  t(1, 1) = sqrt(g(1, 1) - t(1, 2) * t(1, 2));
  t(0, 1) = (g(0, 1) - t(0, 2) * t(1, 2)) / t(1, 1);
  t(0, 0) = sqrt(g(0, 0) - t(0, 1) * t(0, 1) - t(0, 2) * t(0, 2));
  const Eigen::Matrix<T, 3, 3> t_inverse = UpperTriangularInverse<T>(t);
  if (u != nullptr) *u = t_inverse;
  return (t_inverse * w).transpose();  // R^T = T^-1 W
}

// vee((R - R^T) / 2) = sin(angle) axis: the rotation vector of R to first
// order.
template <typename T>
Eigen::Matrix<T, 3, 1> SkewPart(const Eigen::Matrix<T, 3, 3>& r) {
  return Eigen::Matrix<T, 3, 1>(T(0.5) * (r(2, 1) - r(1, 2)),
                                T(0.5) * (r(0, 2) - r(2, 0)),
                                T(0.5) * (r(1, 0) - r(0, 1)));
}

// The rotation vector angle * axis (radians) of a rotation R by less than
// 180 deg: SkewPart(R) * angle / sin(angle), angle = atan2(sin, cos).
template <typename T>
Eigen::Matrix<T, 3, 1> RotationVectorOf(const Eigen::Matrix<T, 3, 3>& r) {
  using std::atan2;
  using std::sqrt;
  const Eigen::Matrix<T, 3, 1> v = SkewPart<T>(r);
  const T s2 = v.squaredNorm();
  if (s2 < T(1e-24)) return v;  // angle / sin(angle) = 1 to rounding
  const T s = sqrt(s2);
  const T c = T(0.5) * (r(0, 0) + r(1, 1) + r(2, 2) - T(1.0));
  return v * (atan2(s, c) / s);
}

// The gauge-free vector (calibration.h) of W and o. `with_misalignment`
// false leaves its entries at zero (the norm-only model does not see it).
// c = G_ij / (s_i s_j) is clamped to [-1, 1] before asin (rounding).
template <typename T>
Eigen::Matrix<T, kGaugeFreeSize, 1> GaugeFreeOf(const Eigen::Matrix<T, 3, 3>& w,
                                                const Eigen::Matrix<T, 3, 1>& o,
                                                bool with_misalignment) {
  using std::asin;
  using std::sqrt;
  Eigen::Matrix<T, kGaugeFreeSize, 1> out;
  for (int i = 0; i < kGaugeFreeSize; ++i) out(i) = T(0.0);
  const Eigen::Matrix<T, 3, 3> g = w * w.transpose();  // G = W W^T
  Eigen::Matrix<T, 3, 1> s;
  for (int j = 0; j < 3; ++j) {
    out(kOffsetIndex + j) = o(j);
    s(j) = sqrt(g(j, j));  // s_j = sqrt(G_jj)
    out(kSensitivityIndex + j) = s(j);
  }
  const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
  for (int k = 0; k < 3; ++k) {
    const int i = pairs[k][0], j = pairs[k][1];
    T c = g(i, j) / (s(i) * s(j));
    if (c > T(1.0)) c = T(1.0);
    if (c < T(-1.0)) c = T(-1.0);
    // gamma_ij = 90 deg - acos(c) = asin(c)
    out(kNonorthogonalityIndex + k) = asin(c);
  }
  const T mean = (s(0) + s(1) + s(2)) / T(3.0);
  for (int j = 0; j < 3; ++j) out(kRelativeSensitivityIndex + j) = s(j) / mean;
  if (with_misalignment) {
    out.template segment<3>(kMisalignmentIndex) =
        SkewPart<T>(MisalignmentOf<T>(w));
  }
  return out;
}

// The delta method's Jacobian: d f / d x at x by forward-mode automatic
// differentiation, f a map written on DeltaScalar vectors.
using DeltaScalar = Eigen::AutoDiffScalar<Eigen::VectorXd>;
using DeltaVector = Eigen::Matrix<DeltaScalar, Eigen::Dynamic, 1>;

template <typename F>
Eigen::MatrixXd DeltaJacobian(const F& f, const Eigen::VectorXd& x) {
  const Eigen::Index n = x.size();
  DeltaVector xa(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    xa(i) = DeltaScalar(x(i), static_cast<int>(n), static_cast<int>(i));
  }
  const DeltaVector y = f(xa);
  Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(y.size(), n);
  for (Eigen::Index r = 0; r < y.size(); ++r) {
    if (y(r).derivatives().size() == n) jac.row(r) = y(r).derivatives().transpose();
  }
  return jac;
}

// The delta method: the covariance J C J^T of f(x), J = d f / d x at x, for
// x with covariance c.
template <typename F, typename Covariance>
Eigen::MatrixXd DeltaCovariance(const F& f, const Eigen::VectorXd& x, const Covariance& c) {
  const Eigen::MatrixXd jac = DeltaJacobian(f, x);
  return jac * c * jac.transpose();
}

// The sensitivities and non-orthogonalities (GaugeFreeOf's 6 entries from
// kSensitivityIndex) of the sensor matrix w, on DeltaScalar: what both fits'
// standard errors of the shape come from.
inline Eigen::Matrix<DeltaScalar, 6, 1> ShapeOf(const Eigen::Matrix<DeltaScalar, 3, 3>& w) {
  const Eigen::Index n = w(0, 0).derivatives().size();
  Eigen::Matrix<DeltaScalar, 3, 1> o;
  for (int j = 0; j < 3; ++j) o(j) = DeltaScalar(0.0, Eigen::VectorXd::Zero(n));
  return GaugeFreeOf<DeltaScalar>(w, o, false).segment<6>(kSensitivityIndex);
}

// W (row-major) from the first 9 entries of a DeltaVector.
inline Eigen::Matrix<DeltaScalar, 3, 3> RowMajorMatrix(const DeltaVector& x,
                                                       int first = 0) {
  Eigen::Matrix<DeltaScalar, 3, 3> m;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) = x(first + 3 * r + c);
  }
  return m;
}

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_COMMON_GAUGE_FREE_H_
