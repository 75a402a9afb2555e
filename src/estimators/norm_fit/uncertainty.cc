// What the data determine of the norm fit: the per-point sigmas of the
// norm, the noise level from a fit's residuals, the two tests of
// determinacy and the standard errors (estimators/norm_fit/parts.h).
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/SVD>

#include "estimators/common/gauge_free.h"
#include "estimators/common/information.h"
#include "estimators/norm_fit/cost.h"
#include "estimators/norm_fit/model.h"
#include "estimators/norm_fit/parts.h"
#include "magcal/fit.h"

namespace magcal::internal {
namespace {

// What data would determine the norm fit, the end of its messages.
constexpr const char* kRecordMoreDirections =
    "Record more directions of the field (all three sweeps, whole turns, or "
    "rotations about other axes)";

// Standard errors from the covariance of (entries of M, o), mapped by the
// delta method to the derived quantities: J C J^T with
// J = d(s, gamma) / d(entries of M).
void StandardErrors(const Eigen::MatrixXd& cov, const NormProblem& p, Gauge gauge,
                    FitResult* r) {
  const Eigen::Matrix<double, 6, 6> cmm = cov.topLeftCorner<6, 6>();
  for (int j = 0; j < 6; ++j)
    r->uncertainty.matrix_std(j) = std::sqrt(std::max(cmm(j, j), 0.0));
  for (int j = 0; j < 3; ++j) {
    r->uncertainty.offset_std(j) = std::sqrt(std::max(cov(6 + j, 6 + j), 0.0));
  }
  // d(s, gamma) / d(entries of M), W = M^-1.
  const Eigen::Matrix<double, 6, 1> chart = Eigen::Map<const Eigen::Matrix<double, 6, 1>>(p.m);
  const Eigen::Matrix<double, 6, 6> cd = internal::DeltaCovariance(
      [gauge](const internal::DeltaVector& x) -> internal::DeltaVector {
        return internal::ShapeOf(
            internal::GaugedMatrix<internal::DeltaScalar>(x.data(), gauge).inverse());
      },
      chart, cmm);
  for (int j = 0; j < 3; ++j) {
    r->uncertainty.sensitivity_std(j) = std::sqrt(std::max(cd(j, j), 0.0));
    r->uncertainty.nonorthogonality_std_rad(j) =
        std::sqrt(std::max(cd(3 + j, 3 + j), 0.0));
  }
  r->uncertainty.covariance_ok = true;
}

}  // namespace

std::vector<double> NormSigmas(const std::vector<Eigen::Vector3d>& points,
                               const std::vector<Eigen::Vector3d>& sigma,
                               const Calibration& c) {
  std::vector<double> out(points.size(), 0.0);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d y = c.Apply(points[i]);
    const double norm = y.norm();
    if (!(norm > 0.0)) return {};
    const Eigen::Vector3d t = c.matrix.transpose() * (y / norm);
    out[i] = std::sqrt(t.cwiseProduct(sigma[i]).squaredNorm());
    if (!(out[i] > 0.0) || !std::isfinite(out[i])) return {};
  }
  return out;
}


// The per-channel noise level of the raw points, common to all points,
// from the residuals of a fit: r_i = |M (b_i - o)| - F has, to first
// order, the variance sum_j a_ij sigma_j^2 with a_ij = (M^T g_i)_j^2,
// g_i = M (b_i - o) / |.|, so sigma^2 is the least-squares solution of
// sum_j a_ij sigma_j^2 = r_i^2, scaled by n / (n - k) for the k fitted
// parameters (9 in the full model). When the directions do not separate the channels (or a
// variance comes out negative) one level for all channels:
// sigma^2 = sum r_i^2 / sum |M^T g_i|^2, scaled the same way.
// Residuals also hold model error (nonlinearity, distortion), which is no
// noise and has no noise bias to remove. It is smooth along the recording,
// while noise is not, so the level is capped by the successive-difference
// (von Neumann) estimate sum (r_{i+1} - r_i)^2 / (2 (n - 1)), the points
// taken in their order (time, or table angle), where it is significantly
// smaller: for white noise the ratio of the two has mean 1 and standard
// deviation about 1 / sqrt(n), and the cap applies below 1 - 4 / sqrt(n)
// (a cap at every ratio below 1 would lower the level by about 0.4 / sqrt(n)
// on white noise, and under-correct).
Eigen::Vector3d NoiseFromResiduals(const std::vector<Eigen::Vector3d>& points,
                                   const Calibration& c, double field, int parameters) {
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atr = Eigen::Vector3d::Zero();
  double sum_r2 = 0.0, sum_a = 0.0, sum_d2 = 0.0, previous = 0.0;
  int differences = 0;
  bool have_previous = false;
  for (const Eigen::Vector3d& b : points) {
    const Eigen::Vector3d y = c.Apply(b);
    const double norm = y.norm();
    if (!(norm > 0.0)) {
      have_previous = false;
      continue;
    }
    const Eigen::Vector3d a = (c.matrix.transpose() * (y / norm)).cwiseAbs2();
    const double r = norm - field;
    ata += a * a.transpose();
    atr += a * (r * r);
    sum_r2 += r * r;
    sum_a += a.sum();
    if (have_previous) {
      sum_d2 += (r - previous) * (r - previous);
      ++differences;
    }
    previous = r;
    have_previous = true;
  }
  const double n = static_cast<double>(points.size());
  const double scale = n > parameters ? n / (n - parameters) : 1.0;
  Eigen::Vector3d level = Eigen::Vector3d::Constant(
      sum_a > 0.0 ? std::sqrt(scale * sum_r2 / sum_a) : 0.0);
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
  if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
    const Eigen::Vector3d v = ldlt.solve(atr);
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(ata);
    const Eigen::Vector3d sv = svd.singularValues();
    if (v.allFinite() && (v.array() > 0.0).all() && sv(2) > 1e-6 * sv(0)) {
      level = (scale * v).cwiseSqrt();
    }
  }
  // The cap: the variance of r from successive differences against the
  // variance of r itself.
  if (differences > 0 && sum_r2 > 0.0) {
    const double var_d = sum_d2 / (2.0 * differences);
    const double var_r = scale * sum_r2 / n;
    if (var_d < (1.0 - 4.0 / std::sqrt(n)) * var_r) level *= std::sqrt(var_d / var_r);
  }
  return level;
}

std::string UnobservableMessage(const internal::Information& info,
                                const FitOptions& options, FitModel model) {
  if (!info.evaluated) {
    return "the data do not determine the calibration: the Jacobian at the "
           "solution is not finite";
  }
  return internal::UndeterminedMessage(internal::ModelParameterNames(model, options.gauge),
                                       info, options.determinacy.min_information_ratio,
                                       kRecordMoreDirections);
}

Determinacy TestDeterminacy(const FitOptions& options, Solves* solves, const FitResult& r) {
  Determinacy d;
  d.info = solves->Information();
  if (!d.info.evaluated || d.info.ratio < options.determinacy.min_information_ratio) {
    d.why = UnobservableMessage(d.info, options, r.model);
    return d;
  }
  if (!d.info.Covariance(options.determinacy.min_information_ratio, &d.cov)) {
    d.cov.resize(0, 0);
    return d;
  }
  // Unit weights carry no noise level: scale by the residual variance.
  if (!r.points.weighted) d.cov *= r.summary.reduced_chi_square;
  double worst = 0.0;
  const std::vector<int> poor = internal::PoorlyDetermined(
      d.cov, internal::ModelParameterScales(r.model, r.calibration.matrix, r.field_magnitude),
      options.determinacy.max_relative_std, &worst);
  if (!poor.empty()) {
    d.why = internal::UndeterminedMessage(
        internal::ModelParameterNames(r.model, options.gauge), poor, worst,
        options.determinacy.max_relative_std, kRecordMoreDirections);
  }
  return d;
}

void MarkHeld(FitModel model, Eigen::Vector3d* sensitivity, Eigen::Vector3d* angles) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!EstimatesSensitivity(model)) sensitivity->setConstant(nan);
  if (!EstimatesNonorthogonality(model)) angles->setConstant(nan);
}

StepOutcome DetermineSolution(const FitOptions& options, Solves* solves,
                              FitResult* r) {
  const Determinacy d = TestDeterminacy(options, solves, *r);
  r->summary.information_ratio = d.info.ratio;
  if (!d.why.empty()) return Refuse(*r, FitStatus::kUnobservable, d.why);
  if (d.cov.size() == 0 || !options.determinacy.compute_covariance) return Proceed();
  if (r->model == FitModel::kFull) {
    StandardErrors(d.cov, solves->p, options.gauge, r);
  } else {
    const Eigen::MatrixXd basis = internal::ModelBasis(r->model);
    StandardErrors(basis * d.cov * basis.transpose(), solves->p, options.gauge, r);
    MarkHeld(r->model, &r->uncertainty.sensitivity_std,
             &r->uncertainty.nonorthogonality_std_rad);
    for (int j = 0; j < 6; ++j) {
      if (basis.row(j).isZero())
        r->uncertainty.matrix_std(j) = std::numeric_limits<double>::quiet_NaN();
    }
  }
  return Proceed();
}

}  // namespace magcal::internal
