#include "magcal/crlb.h"

#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "internal/enum_string.h"
#include "internal/gauge_free.h"
#include "magcal/turntable_model.h"
#include "magcal/units.h"

namespace magcal {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The information is declared singular below this ratio of the smallest to
// the largest eigenvalue of its Jacobi-scaled form.
constexpr double kSingularRatio = 1e-13;

using internal::DeltaJacobian;
using internal::DeltaVector;
using internal::GaugeFreeOf;

// Inverts the information (Jacobi-scaled for conditioning). Returns false
// when it is singular.
bool InvertInformation(const Eigen::MatrixXd& info, Eigen::MatrixXd* inverse,
                       std::string* why) {
  const Eigen::Index n = info.rows();
  Eigen::VectorXd d(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!(info(i, i) > 0.0)) {
      *why = "the Fisher information is singular: parameter " +
             std::to_string(i) + " is not constrained by the design";
      return false;
    }
    d(i) = 1.0 / std::sqrt(info(i, i));
  }
  const Eigen::MatrixXd scaled = d.asDiagonal() * info * d.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(scaled);
  const Eigen::VectorXd ev = eig.eigenvalues();
  if (eig.info() != Eigen::Success || !(ev(0) > kSingularRatio * ev(n - 1))) {
    int rank = 0;
    for (Eigen::Index i = 0; i < n; ++i) rank += ev(i) > kSingularRatio * ev(n - 1);
    *why = "the Fisher information is singular (rank " + std::to_string(rank) +
           " of " + std::to_string(n) +
           "): the design does not determine the parameters";
    return false;
  }
  const Eigen::MatrixXd v = eig.eigenvectors();
  *inverse = d.asDiagonal() * v * ev.cwiseInverse().asDiagonal() *
             v.transpose() * d.asDiagonal();
  return true;
}

Eigen::Vector3d ObservationSigma(const SensorModel& sensor,
                                 const CramerRaoOptions& options, int count) {
  if ((options.observation_noise.array() > 0.0).all()) {
    return options.observation_noise;
  }
  return sensor.noise / std::sqrt(static_cast<double>(std::max(count, 1)));
}

void CheckNoise(const SensorModel& sensor, const CramerRaoOptions& options,
                const char* who) {
  if (!(options.observation_noise.array() > 0.0).all() &&
      !(sensor.noise.array() > 0.0).all()) {
    throw std::invalid_argument(std::string(who) +
                                ": the noise must be positive on every channel "
                                "(options.observation_noise or sensor.noise)");
  }
}

// Fills covariance and standard deviations from the chart's inverse
// information and the delta-method Jacobian (rows of the gauge-free vector).
void FinishBound(const Eigen::MatrixXd& inverse, const Eigen::MatrixXd& jac,
                 bool with_misalignment, CramerRaoBound* bound) {
  bound->covariance = jac * inverse * jac.transpose();
  if (!with_misalignment) {
    bound->covariance.middleRows(kMisalignmentIndex, 3).setConstant(kNaN);
    bound->covariance.middleCols(kMisalignmentIndex, 3).setConstant(kNaN);
  }
  const Eigen::VectorXd sd = bound->covariance.diagonal().cwiseSqrt();
  bound->stddev.offset = sd.segment<3>(kOffsetIndex);
  bound->stddev.sensitivity = sd.segment<3>(kSensitivityIndex);
  bound->stddev.nonorthogonality_rad = sd.segment<3>(kNonorthogonalityIndex);
  bound->relative_sensitivity_stddev = sd.segment<3>(kRelativeSensitivityIndex);
  bound->misalignment_stddev_rad = sd.segment<3>(kMisalignmentIndex);
  bound->status = CramerRaoStatus::kSuccess;
  bound->message = "ok";
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d k;
  k << 0.0, -a(2), a(1), a(2), 0.0, -a(0), -a(1), a(0), 0.0;
  return k;
}
}  // namespace

const char* ToString(CramerRaoStatus status) {
  switch (status) {
    case CramerRaoStatus::kNotRun: return "not_run";
    case CramerRaoStatus::kSuccess: return "success";
    case CramerRaoStatus::kSingular: return "singular";
  }
  return "unknown";
}

bool CramerRaoStatusFromString(const std::string& text, CramerRaoStatus* status) {
  return internal::EnumFromString(
      text, {CramerRaoStatus::kNotRun, CramerRaoStatus::kSuccess, CramerRaoStatus::kSingular},
      status);
}

std::string CramerRaoBound::BriefReport() const {
  return std::string("Cramer-Rao bound: ") + ToString(status) +
         (IsSolutionUsable() ? "" : ": " + message);
}

CramerRaoBound NormOnlyBound(const SensorModel& sensor, const Dataset& design,
                             const CramerRaoOptions& options) {
  CheckNoise(sensor, options, "NormOnlyBound");
  // The observations: step means (turntable) or samples (free rotation).
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> sigmas;
  if (!design.steps.empty()) {
    for (const Step& s : design.steps) {
      points.push_back(s.mean);
      sigmas.push_back(ObservationSigma(sensor, options, s.count));
    }
  } else {
    for (const Sample& s : design.samples) {
      points.push_back(s.b);
      sigmas.push_back(ObservationSigma(sensor, options, 1));
    }
  }
  if (points.empty()) {
    throw std::invalid_argument("NormOnlyBound: the design has no observations");
  }
  if (!(std::abs(sensor.w.determinant()) > 0.0)) {
    throw std::invalid_argument("NormOnlyBound: the sensor matrix is singular");
  }
  // The chart (docs/MATH.md section 4): M upper triangular with M^T M = W^-T W^-1.
  const Eigen::Matrix3d u = ToGauge(sensor.w.inverse(), Gauge::kUpperTriangular);
  const Eigen::Vector3d& o = sensor.offset;
  const int upper[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
  constexpr int kP = 9;

  CramerRaoBound bound;
  bound.observations = static_cast<int>(points.size());
  for (const auto& e : upper) {
    bound.chart.push_back("m" + std::to_string(e[0]) + std::to_string(e[1]));
  }
  for (const char* name : {"ox", "oy", "oz"}) bound.chart.push_back(name);

  Eigen::Matrix<double, kP, kP> info = Eigen::Matrix<double, kP, kP>::Zero();
  for (std::size_t i = 0; i < points.size(); ++i) {
    // g = |M (b - o)|^2 - F^2 (docs/MATH.md section 5):
    //   grad_b g = 2 M^T M (b - o), dg/do = -grad_b g,
    //   dg/dM = 2 (M (b - o)) (b - o)^T.
    const Eigen::Vector3d d = points[i] - o;
    const Eigen::Vector3d y = u * d;
    const Eigen::Vector3d grad_b = 2.0 * u.transpose() * y;
    Eigen::Matrix<double, kP, 1> grad;
    for (int k = 0; k < 6; ++k) grad(k) = 2.0 * y(upper[k][0]) * d(upper[k][1]);
    grad.tail<3>() = -grad_b;
    // Var(g) to first order: grad_b g^T Sigma grad_b g, Sigma diagonal.
    const double var = grad_b.cwiseProduct(sigmas[i]).squaredNorm();
    info.noalias() += grad * grad.transpose() / var;
  }
  bound.information = info;

  Eigen::MatrixXd inverse;
  if (!InvertInformation(bound.information, &inverse, &bound.message)) {
    bound.status = CramerRaoStatus::kSingular;
    return bound;
  }
  // Delta method: d(gauge-free)/d(chart) with W = M^-1.
  Eigen::Matrix<double, kP, 1> chart;
  for (int k = 0; k < 6; ++k) chart(k) = u(upper[k][0], upper[k][1]);
  chart.tail<3>() = o;
  const Eigen::MatrixXd jac = DeltaJacobian(
      [&](const DeltaVector& x) -> DeltaVector {
        Eigen::Matrix<internal::DeltaScalar, 3, 3> ua;
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) {
            ua(r, c) = internal::DeltaScalar(0.0, Eigen::VectorXd::Zero(kP));
          }
        }
        for (int k = 0; k < 6; ++k) ua(upper[k][0], upper[k][1]) = x(k);
        const Eigen::Matrix<internal::DeltaScalar, 3, 1> oa = x.tail<3>();
        return GaugeFreeOf<internal::DeltaScalar>(
            internal::UpperTriangularInverse<internal::DeltaScalar>(ua), oa,
            false);
      },
      chart);
  FinishBound(inverse, jac, false, &bound);
  return bound;
}

CramerRaoBound KnownAngleBound(const SensorModel& sensor,
                               const FieldModel& field, const Dataset& design,
                               const CramerRaoOptions& options) {
  CheckNoise(sensor, options, "KnownAngleBound");
  if (design.kind != DataKind::kTurntable || design.steps.empty()) {
    throw std::invalid_argument(
        "KnownAngleBound: needs turntable steps (sweep and angle)");
  }
  for (const Step& s : design.steps) {
    if (s.sweep == Sweep::kNone) {
      throw std::invalid_argument("KnownAngleBound: a step has no sweep label");
    }
  }
  const Eigen::Matrix3d& w = sensor.w;
  const Eigen::Vector3d& o = sensor.offset;
  // The field in table axes as F (sin beta, cos beta cos phi, cos beta sin phi):
  // beta = elevation out of the plane across the axis t1, phi = direction in
  // that plane.
  const Eigen::Vector3d f_true = field.InTable();
  const double f_mag = f_true.norm();
  const double beta = std::asin(f_true(0) / f_mag);
  const double phi = std::atan2(f_true(2), f_true(1));
  const Eigen::Vector3d df_dbeta =
      f_mag * Eigen::Vector3d(std::cos(beta), -std::sin(beta) * std::cos(phi),
                              -std::sin(beta) * std::sin(phi));
  const Eigen::Vector3d df_dphi =
      f_mag * Eigen::Vector3d(0.0, -std::cos(beta) * std::sin(phi),
                              std::cos(beta) * std::cos(phi));

  CramerRaoBound bound;
  bound.observations = static_cast<int>(design.steps.size());
  const char* axes = "xyz";
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      bound.chart.push_back("w" + std::to_string(r) + std::to_string(c));
    }
  }
  for (const char* name : {"ox", "oy", "oz"}) bound.chart.push_back(name);
  int index_beta = -1, index_phi = -1;
  int index_zero[3] = {-1, -1, -1};
  if (options.estimate_field) {
    index_beta = static_cast<int>(bound.chart.size());
    bound.chart.push_back("field_elevation_rad");
    if (!options.estimate_angle_zeros) {
      index_phi = static_cast<int>(bound.chart.size());
      bound.chart.push_back("field_direction_rad");
    }
  }
  if (options.estimate_angle_zeros) {
    for (Sweep k : design.SweepsPresent()) {
      index_zero[SweepIndex(k)] = static_cast<int>(bound.chart.size());
      bound.chart.push_back(std::string("zero_") + axes[SweepIndex(k)] + "_rad");
    }
  }
  const int p = static_cast<int>(bound.chart.size());

  Eigen::MatrixXd info = Eigen::MatrixXd::Zero(p, p);
  Eigen::MatrixXd jac_i(3, p);
  for (const Step& s : design.steps) {
    const int k = SweepIndex(s.sweep);
    const double angle =
        (s.angle_deg + options.angle_zero_deg[static_cast<std::size_t>(k)]) *
        kDegToRad;
    // b = W R_k(-(theta + z_k)) C_k f + o (docs/MATH.md section 2), linear
    // in f.
    const Eigen::Vector3d v = TurntableFieldInSensor<double>(k, f_true, angle);
    jac_i.setZero();
    for (int j = 0; j < 3; ++j) jac_i.block<1, 3>(j, 3 * j) = v.transpose();
    jac_i.block<3, 3>(0, 9).setIdentity();
    if (index_beta >= 0) {
      jac_i.col(index_beta) = w * TurntableFieldInSensor<double>(k, df_dbeta, angle);
    }
    if (index_phi >= 0) {
      jac_i.col(index_phi) = w * TurntableFieldInSensor<double>(k, df_dphi, angle);
    }
    // d/dz R_k(-(theta + z)) = -K_k R_k(-(theta + z)), K_k = [e_k]x.
    if (index_zero[k] >= 0) {
      jac_i.col(index_zero[k]) = -w * Skew(Eigen::Vector3d::Unit(k)) * v;
    }
    const Eigen::Vector3d sigma = ObservationSigma(sensor, options, s.count);
    const Eigen::Vector3d weight = sigma.cwiseAbs2().cwiseInverse();
    info.noalias() += jac_i.transpose() * weight.asDiagonal() * jac_i;
  }
  bound.information = info;

  Eigen::MatrixXd inverse;
  if (!InvertInformation(bound.information, &inverse, &bound.message)) {
    bound.status = CramerRaoStatus::kSingular;
    return bound;
  }
  // Delta method on (W, o), the first 12 entries of the chart.
  Eigen::Matrix<double, 12, 1> wo;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) wo(3 * r + c) = w(r, c);
  }
  wo.tail<3>() = o;
  Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(kGaugeFreeSize, p);
  jac.leftCols(12) = DeltaJacobian(
      [](const DeltaVector& x) -> DeltaVector {
        const Eigen::Matrix<internal::DeltaScalar, 3, 1> oa = x.tail<3>();
        return GaugeFreeOf<internal::DeltaScalar>(internal::RowMajorMatrix(x),
                                                  oa, true);
      },
      wo);
  FinishBound(inverse, jac, true, &bound);
  return bound;
}

}  // namespace magcal
