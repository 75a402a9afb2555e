// The algebraic ellipsoid-specific fit of Li and Griffiths (2004)
// (docs/MATH.md section 3).
#include "magcal/ellipsoid_fit.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "diagnostics/coverage.h"
#include "internal/enum_table.h"
#include "estimators/common/reading_scale.h"

namespace magcal {
namespace {

constexpr internal::EnumName<EllipsoidFitStatus> kStatusNames[] = {
    {EllipsoidFitStatus::kNotRun, "not_run"},
    {EllipsoidFitStatus::kSuccess, "success"},
    {EllipsoidFitStatus::kTooFewPoints, "too_few_points"},
    {EllipsoidFitStatus::kCoplanar, "coplanar"},
    {EllipsoidFitStatus::kNotPositiveDefinite, "not_positive_definite"},
};

EllipsoidFitResult Fail(EllipsoidFitResult r, EllipsoidFitStatus status,
                        std::string message) {
  r.status = status;
  r.message = std::move(message);
  return r;
}

// The matrix square root of a symmetric positive definite matrix.
Eigen::Matrix3d SymmetricSqrt(const Eigen::Matrix3d& q) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(q);
  const Eigen::Vector3d root = eig.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return eig.eigenvectors() * root.asDiagonal() *
         eig.eigenvectors().transpose();
}

// No non-finite point (std::invalid_argument otherwise), enough points and
// not (nearly) coplanar; sets r's coverage ratio, and its failure status.
bool CheckPoints(const std::vector<Eigen::Vector3d>& points,
                 const EllipsoidFitOptions& options, EllipsoidFitResult* r) {
  for (const Eigen::Vector3d& p : points) {
    if (!p.allFinite()) {
      throw std::invalid_argument("FitEllipsoid: non-finite point");
    }
  }
  std::string why;
  switch (internal::CheckCoverage(points, options.min_points,
                                  options.min_coverage_ratio,
                                  &r->coverage_ratio, &why)) {
    case internal::CoverageCheck::kTooFewPoints:
      *r = Fail(*r, EllipsoidFitStatus::kTooFewPoints, why);
      return false;
    case internal::CoverageCheck::kCoplanar:
      *r = Fail(*r, EllipsoidFitStatus::kCoplanar, why);
      return false;
    case internal::CoverageCheck::kOk:
      break;
  }
  return true;
}

// x' = (x - mu) / s, s the RMS distance from the mean, so that the design
// matrix is well conditioned whatever the offset.
struct Normalization {
  Eigen::Vector3d mu = Eigen::Vector3d::Zero();
  double s = 1.0;
};

Normalization Normalize(const std::vector<Eigen::Vector3d>& points) {
  Normalization n;
  for (const Eigen::Vector3d& p : points) n.mu += p;
  n.mu /= static_cast<double>(points.size());
  double s2 = 0.0;
  for (const Eigen::Vector3d& p : points) s2 += (p - n.mu).squaredNorm();
  n.s = std::sqrt(s2 / static_cast<double>(points.size()));
  return n;
}

// The blocks of S = D^T D: quadratic (6) and linear (4) coefficients.
struct Scatter {
  Eigen::Matrix<double, 6, 6> s11;
  Eigen::Matrix<double, 6, 4> s12;
  Eigen::Matrix<double, 4, 4> s22;
};

// S = D^T D, D's row (x^2, y^2, z^2, 2yz, 2xz, 2xy, 2x, 2y, 2z, 1) of the
// normalized points, accumulated kChunk points at a time as a symmetric
// rank-k update.
Scatter DesignScatter(const std::vector<Eigen::Vector3d>& points,
                      const Normalization& norm) {
  constexpr int kChunk = 256;
  Eigen::Matrix<double, 10, 10> scatter = Eigen::Matrix<double, 10, 10>::Zero();
  Eigen::Matrix<double, 10, kChunk> rows;
  int filled = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d x = (points[i] - norm.mu) / norm.s;
    rows.col(filled) << x(0) * x(0), x(1) * x(1), x(2) * x(2), 2 * x(1) * x(2),
        2 * x(0) * x(2), 2 * x(0) * x(1), 2 * x(0), 2 * x(1), 2 * x(2), 1.0;
    if (++filled == kChunk || i + 1 == points.size()) {
      scatter.selfadjointView<Eigen::Lower>().rankUpdate(rows.leftCols(filled));
      filled = 0;
    }
  }
  scatter = scatter.selfadjointView<Eigen::Lower>();
  return {scatter.topLeftCorner<6, 6>(), scatter.topRightCorner<6, 4>(),
          scatter.bottomRightCorner<4, 4>()};
}

// Li and Griffiths' constraint matrix for k = 4: v1^T C v1 = k J - I^2.
Eigen::Matrix<double, 6, 6> ConstraintMatrix() {
  constexpr double kK = 4.0;
  Eigen::Matrix<double, 6, 6> c = Eigen::Matrix<double, 6, 6>::Zero();
  c.topLeftCorner<3, 3>().setConstant(kK / 2.0 - 1.0);
  for (int i = 0; i < 3; ++i) {
    c(i, i) = -1.0;
    c(3 + i, 3 + i) = -kK;
  }
  return c;
}

// reduced v = lambda C v  <=>  C^-1 reduced v = lambda v. Among the real
// eigenvectors that satisfy the constraint (v^T C v > 0) takes the one of
// least algebraic cost v^T reduced v / v^T C v (= lambda), scaled to
// v^T C v = 1. Selecting by the constraint rather than by the sign of lambda
// keeps noise-free data (lambda = 0) working (as Halir and Flusser do for
// conics). False when no eigenvector satisfies it.
bool ConstrainedEigenvector(const Eigen::Matrix<double, 6, 6>& reduced,
                            Eigen::Matrix<double, 6, 1>* v1) {
  const Eigen::Matrix<double, 6, 6> c = ConstraintMatrix();
  const Eigen::Matrix<double, 6, 6> c_inv = c.inverse();
  Eigen::EigenSolver<Eigen::Matrix<double, 6, 6>> eig(c_inv * reduced);
  int best = -1;
  double best_cost = std::numeric_limits<double>::infinity();
  v1->setZero();
  for (int i = 0; i < 6; ++i) {
    const std::complex<double> lambda = eig.eigenvalues()(i);
    if (std::abs(lambda.imag()) > 1e-9 * (1.0 + std::abs(lambda.real()))) continue;
    const Eigen::Matrix<double, 6, 1> v = eig.eigenvectors().col(i).real();
    const double constraint = v.dot(c * v);
    if (!(constraint > 0.0)) continue;
    const double cost = v.dot(reduced * v) / constraint;
    if (cost < best_cost) {
      best_cost = cost;
      best = i;
      *v1 = v / std::sqrt(constraint);
    }
  }
  return best >= 0;
}

// From the quadric x'^T A x' + 2 p^T x' + d = 0 of the normalized points to
// the calibration in input units, M^T M = F^2 A / (rho s^2) put in the
// gauge; false (with r's failure status) when it is not an ellipsoid.
bool QuadricToCalibration(const Eigen::Matrix<double, 6, 1>& v1,
                          const Eigen::Vector4d& v2, const Normalization& norm,
                          Gauge gauge, EllipsoidFitResult* r) {
  Eigen::Matrix3d a;
  a << v1(0), v1(5), v1(4),
       v1(5), v1(1), v1(3),
       v1(4), v1(3), v1(2);
  const Eigen::Vector3d p = v2.head<3>();
  const double d = v2(3);
  const Eigen::FullPivLU<Eigen::Matrix3d> a_lu(a);
  if (!a_lu.isInvertible()) {
    *r = Fail(*r, EllipsoidFitStatus::kNotPositiveDefinite,
              "the quadric's matrix is singular");
    return false;
  }
  const Eigen::Vector3d centre = -a_lu.solve(p);
  const double rho = centre.dot(a * centre) - d;
  // Back to input units: x' - c' = (x - o) / s with o = mu + s c'.
  const double s = norm.s;
  const Eigen::Matrix3d q = a / (rho * s * s);
  Eigen::LLT<Eigen::Matrix3d> llt(q);
  if (!(std::abs(rho) > 0.0) || llt.info() != Eigen::Success ||
      !(llt.matrixLLT().diagonal().minCoeff() > 0.0)) {
    *r = Fail(*r, EllipsoidFitStatus::kNotPositiveDefinite,
              "the fitted quadric is not an ellipsoid (its matrix is not "
              "positive definite)");
    return false;
  }
  r->calibration.offset = norm.mu + s * centre;
  // M^T M = F^2 Q.
  const Eigen::Matrix3d mtm = r->field_magnitude * r->field_magnitude * q;
  if (gauge == Gauge::kUpperTriangular) {
    r->calibration.matrix = Eigen::LLT<Eigen::Matrix3d>(mtm).matrixU();
  } else {
    r->calibration.matrix = SymmetricSqrt(mtm);
  }
  return true;
}

// The norm residual |M (b_i - o)| - F: its RMS and maximum over the points.
void NormResiduals(const std::vector<Eigen::Vector3d>& points,
                   EllipsoidFitResult* r) {
  double sum2 = 0.0, worst = 0.0;
  for (const Eigen::Vector3d& b : points) {
    const double e = r->calibration.Apply(b).norm() - r->field_magnitude;
    sum2 += e * e;
    worst = std::max(worst, std::abs(e));
  }
  r->residual_rms = std::sqrt(sum2 / static_cast<double>(points.size()));
  r->residual_max = worst;
}

}  // namespace

const char* ToString(EllipsoidFitStatus status) {
  return internal::NameOf(status, kStatusNames);
}

bool EllipsoidFitStatusFromString(const std::string& text,
                                  EllipsoidFitStatus* status) {
  return internal::ValueOf(text, kStatusNames, status);
}

std::string EllipsoidFitResult::BriefReport() const {
  char buf[256];
  if (!IsSolutionUsable()) {
    std::snprintf(buf, sizeof buf, "Ellipsoid fit failed (%s): %s",
                  ToString(status), message.c_str());
    return buf;
  }
  std::snprintf(buf, sizeof buf,
                "Ellipsoid fit (Li-Griffiths), %d points, coverage %.3g, "
                "norm residual RMS %.4g max %.4g (F = %.6g%s)",
                points, coverage_ratio, residual_rms, residual_max, field_magnitude,
                field_given ? "" : ", relative");
  return buf;
}

EllipsoidFitResult FitEllipsoid(const std::vector<Eigen::Vector3d>& points,
                                const EllipsoidFitOptions& options) {
  EllipsoidFitResult r;
  r.gauge = options.gauge;
  r.field_given = options.field_magnitude > 0.0;
  r.field_magnitude = r.field_given ? options.field_magnitude : 1.0;
  r.points = static_cast<int>(points.size());
  if (!CheckPoints(points, options, &r)) return r;
  const Normalization norm = Normalize(points);
  const Scatter scatter = DesignScatter(points, norm);
  const Eigen::FullPivLU<Eigen::Matrix<double, 4, 4>> s22_lu(scatter.s22);
  if (!s22_lu.isInvertible()) {
    return Fail(r, EllipsoidFitStatus::kCoplanar,
                "the points determine no centre (the linear part of the "
                "design matrix is singular)");
  }
  // The reduced scatter: the linear coefficients eliminated,
  // v2 = -S22^-1 S12^T v1.
  const Eigen::Matrix<double, 6, 6> reduced =
      scatter.s11 - scatter.s12 * s22_lu.solve(scatter.s12.transpose());
  Eigen::Matrix<double, 6, 1> v1;
  if (!ConstrainedEigenvector(reduced, &v1)) {
    return Fail(r, EllipsoidFitStatus::kNotPositiveDefinite,
                "no eigenvector satisfies the ellipsoid constraint "
                "4 J - I^2 > 0");
  }
  const Eigen::Vector4d v2 = -s22_lu.solve(scatter.s12.transpose() * v1);
  r.coefficients << v1, v2;
  if (!QuadricToCalibration(v1, v2, norm, options.gauge, &r)) return r;
  NormResiduals(points, &r);
  r.status = EllipsoidFitStatus::kSuccess;
  r.message = "ok";
  return r;
}

EllipsoidFitResult FitEllipsoid(const Dataset& data,
                                const EllipsoidFitOptions& options) {
  std::vector<Eigen::Vector3d> points;
  if (data.kind == DataKind::kTurntable && options.use_steps) {
    points.reserve(data.steps.size());
    for (const Step& s : data.steps) points.push_back(s.mean);
  } else {
    if (data.samples.empty() && data.kind == DataKind::kTurntable) {
      throw std::invalid_argument(
          "FitEllipsoid: raw samples asked for but the dataset keeps none "
          "(ReadOptions::keep_samples)");
    }
    points.reserve(data.samples.size());
    for (const Sample& s : data.samples) points.push_back(s.b);
  }
  // The points divided by a power of two near the largest |reading| (exact),
  // so that the algebraic fit's fourth powers neither overflow nor
  // underflow; the calibration mapped back: B = M' (b / s - o') = (M' / s)
  // (b - s o'), the residuals in field units unchanged.
  const double s = internal::ReadingScale(data);
  if (s == 1.0) return FitEllipsoid(points, options);
  EllipsoidFitOptions scaled = options;
  for (Eigen::Vector3d& p : points) p /= s;
  EllipsoidFitResult r = FitEllipsoid(points, scaled);
  r.calibration.matrix /= s;
  r.calibration.offset *= s;
  return r;
}

}  // namespace magcal
