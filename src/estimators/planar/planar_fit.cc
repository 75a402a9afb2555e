// The 2-D calibration of magcal/planar_fit.h: the plane from the scatter,
// one Levenberg-Marquardt problem of 5 parameters in it, the standard
// errors from the information J^T J (estimators/common/information.h).
#include "magcal/planar_fit.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimators/common/information.h"
#include "estimators/common/solver.h"
#include "internal/text_format.h"
#include "magcal/units.h"

namespace magcal {
namespace {

using internal::Format;

// r = |A (p - c)| - H, A = [m0 m1; 0 m2].
class EllipseResidual {
 public:
  EllipseResidual(const Eigen::Vector2d& p, double h) : p_(p), h_(h) {}
  template <typename T>
  bool operator()(const T* m, const T* c, T* residual) const {
    const T x = T(p_(0)) - c[0], y = T(p_(1)) - c[1];
    const T u = m[0] * x + m[1] * y, v = m[2] * y;
    residual[0] = ceres::sqrt(u * u + v * v) - T(h_);
    return true;
  }

 private:
  Eigen::Vector2d p_;
  double h_;
};

}  // namespace

const char* ToString(PlanarFitStatus status) {
  switch (status) {
    case PlanarFitStatus::kSuccess:
      return "success";
    case PlanarFitStatus::kTooFewPoints:
      return "too_few_points";
    case PlanarFitStatus::kNotPlanar:
      return "not_planar";
    case PlanarFitStatus::kNotDetermined:
      return "not_determined";
    case PlanarFitStatus::kNoConvergence:
      break;
  }
  return "no_convergence";
}

PlanarFitResult FitPlanar(const std::vector<Eigen::Vector3d>& readings,
                          const PlanarFitOptions& options) {
  if (!(options.field_magnitude >= 0.0)) {
    throw std::invalid_argument("FitPlanar: the field must not be negative");
  }
  for (const Eigen::Vector3d& b : readings) {
    if (!b.allFinite())
      throw std::invalid_argument("FitPlanar: a reading is not finite");
  }
  PlanarFitResult r;
  r.points = static_cast<int>(readings.size());
  if (readings.size() < 8) {
    r.message =
        Format("%d readings; the planar fit takes at least 8", r.points);
    return r;
  }
  const double n = static_cast<double>(readings.size());
  for (const Eigen::Vector3d& b : readings) r.mean += b / n;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& b : readings)
    scatter += (b - r.mean) * (b - r.mean).transpose() / n;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  const Eigen::Vector3d lambda = eig.eigenvalues().cwiseMax(0.0);
  r.flatness = lambda(2) > 0.0 ? std::sqrt(lambda(0) / lambda(2)) : 0.0;
  if (!(lambda(2) > 0.0) || std::sqrt(lambda(1) / lambda(2)) < 0.05) {
    r.status = PlanarFitStatus::kNotDetermined;
    r.message =
        "the readings lie along a line, not around an ellipse: turn the "
        "vehicle through a full circle";
    return r;
  }
  if (r.flatness > options.max_flatness) {
    r.status = PlanarFitStatus::kNotPlanar;
    r.message = Format(
        "the readings fill a volume (flatness %.3g, above %.3g): they "
        "determine the 3-D calibration; fit that instead",
        r.flatness, options.max_flatness);
    return r;
  }
  // The turning axis, its largest component positive; the basis from the
  // next sensor axis projected on the plane.
  r.normal = eig.eigenvectors().col(0).normalized();
  r.normal.cwiseAbs().maxCoeff(&r.nearest_axis);
  if (r.normal(r.nearest_axis) < 0.0) r.normal = -r.normal;
  r.axis_tilt_deg =
      std::acos(std::min(1.0, r.normal(r.nearest_axis))) * kRadToDeg;
  Eigen::Vector3d e1 = Eigen::Vector3d::Unit((r.nearest_axis + 1) % 3);
  e1 = (e1 - r.normal * r.normal.dot(e1)).normalized();
  const Eigen::Vector3d e2 = r.normal.cross(e1);
  r.basis.col(0) = e1;
  r.basis.col(1) = e2;

  const double f = options.field_magnitude;
  const double inc = options.inclination_deg / kRadToDeg;
  const bool known = f > 0.0 && std::isfinite(inc);
  r.horizontal_known = known;
  r.vertical_known = known;
  r.horizontal = known ? f * std::cos(inc) : 1.0;
  r.vertical = known ? f * std::sin(inc) : 0.0;

  std::vector<Eigen::Vector2d> p(readings.size());
  double rms = 0.0;
  for (std::size_t i = 0; i < readings.size(); ++i) {
    p[i] = r.basis.transpose() * (readings[i] - r.mean);
    rms += p[i].squaredNorm() / n;
  }
  rms = std::sqrt(rms);
  double m[3] = {r.horizontal / rms, 0.0, r.horizontal / rms};
  double c[2] = {0.0, 0.0};
  ceres::Problem problem;
  for (const Eigen::Vector2d& q : p) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<EllipseResidual, 1, 3, 2>(
            new EllipseResidual(q, r.horizontal)),
        nullptr, m, c);
  }
  ceres::Solver::Options solver = internal::SolverOptionsOf(options.solver);
  solver.linear_solver_type = ceres::DENSE_QR;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  // a, d > 0 (the signs of a row of A are a gauge: |A v| is unchanged).
  if (m[0] < 0.0) {
    m[0] = -m[0];
    m[1] = -m[1];
  }
  if (m[2] < 0.0) m[2] = -m[2];
  // The information first: an arc leaves a flat valley the solver wanders
  // along without converging.
  const internal::Information info =
      internal::EvaluateInformation(&problem, {m, c});
  Eigen::MatrixXd cov;
  const bool determined =
      info.evaluated && info.Covariance(options.min_information_ratio, &cov);
  if (determined && (!summary.IsSolutionUsable() ||
                     summary.termination_type == ceres::NO_CONVERGENCE)) {
    r.status = PlanarFitStatus::kNoConvergence;
    r.message = "the planar fit did not converge (" + summary.message + ")";
    return r;
  }
  if (!determined) {
    r.status = PlanarFitStatus::kNotDetermined;
    r.message = Format(
        "the readings do not determine the ellipse (information ratio %.3g "
        "below %.3g): too little of a turn; turn through a full circle",
        info.ratio, options.min_information_ratio);
    return r;
  }
  double rss = 0.0;
  for (const Eigen::Vector2d& q : p) {
    const Eigen::Vector2d d(q(0) - c[0], q(1) - c[1]);
    const double res =
        Eigen::Vector2d(m[0] * d(0) + m[1] * d(1), m[2] * d(1)).norm() -
        r.horizontal;
    rss += res * res;
  }
  r.residual_rms = std::sqrt(rss / n);
  r.covariance = (rss / (n - 5.0)) * cov;
  for (int j = 0; j < 3; ++j)
    r.matrix2_std(j) = std::sqrt(std::max(0.0, r.covariance(j, j)));
  for (int j = 0; j < 2; ++j)
    r.center_std(j) = std::sqrt(std::max(0.0, r.covariance(3 + j, 3 + j)));
  r.matrix2 << m[0], m[1], 0.0, m[2];
  r.center << c[0], c[1];

  // The held axis: the in-plane sensitivity, its offset from V.
  const double s = 1.0 / std::sqrt(m[0] * m[2]);
  const double q0 = r.vertical_known ? -s * r.vertical : 0.0;
  Eigen::Matrix3d rot;
  rot << e1, e2, r.normal;
  Eigen::Matrix3d inner = Eigen::Matrix3d::Zero();
  inner.topLeftCorner<2, 2>() = r.matrix2;
  inner(2, 2) = 1.0 / s;
  // Onto the sensor's axes: e1, e2, n to the axes after the nearest, and
  // the nearest itself (a cyclic permutation, det +1), so that the level
  // field lies in the plane of the other two axes whatever the readings'
  // plane's tilt.
  Eigen::Matrix3d onto = Eigen::Matrix3d::Zero();
  onto((r.nearest_axis + 1) % 3, 0) = 1.0;
  onto((r.nearest_axis + 2) % 3, 1) = 1.0;
  onto(r.nearest_axis, 2) = 1.0;
  r.output_axes = onto;
  r.calibration.matrix = onto * inner * rot.transpose();
  r.calibration.offset = r.mean + rot * Eigen::Vector3d(c[0], c[1], q0);

  // The level heading's 1-sigma error over headings, less its mean over
  // headings (a constant offset no norm determines): the gradient of
  // psi = atan2(h_y, h_x) at h = A u, u = A^-1 (H cos phi, H sin phi).
  const double h2 = r.horizontal * r.horizontal;
  std::vector<Eigen::Matrix<double, 5, 1>> grads(360);
  Eigen::Matrix<double, 5, 1> mean_grad = Eigen::Matrix<double, 5, 1>::Zero();
  for (int k = 0; k < 360; ++k) {
    const double phi = k / kRadToDeg;
    const Eigen::Vector2d h(r.horizontal * std::cos(phi),
                            r.horizontal * std::sin(phi));
    const Eigen::Vector2d u = r.matrix2.inverse() * h;
    Eigen::Matrix<double, 5, 1>& g = grads[k];
    g << -h(1) * u(0), -h(1) * u(1), h(0) * u(1), h(1) * m[0],
        -h(0) * m[2] + h(1) * m[1];
    g /= h2;
    mean_grad += g / 360.0;
  }
  for (const Eigen::Matrix<double, 5, 1>& g : grads) {
    const Eigen::Matrix<double, 5, 1> d = g - mean_grad;
    r.heading_error_deg =
        std::max(r.heading_error_deg,
                 std::sqrt(std::max(0.0, d.dot(r.covariance * d))) * kRadToDeg);
  }
  r.heading_noise_deg = std::atan2(r.residual_rms, r.horizontal) * kRadToDeg;
  r.status = PlanarFitStatus::kSuccess;
  return r;
}

}  // namespace magcal
