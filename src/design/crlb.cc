// The norm-only and known-angle Cramer-Rao bounds (magcal/crlb.h).
#include "magcal/crlb.h"

#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "internal/enum_table.h"
#include "estimators/common/gauge_free.h"
#include "estimators/norm_fit/design.h"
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

// Inverts bound->information into *inverse; false, with bound's status
// kSingular and the reason, when it is singular.
bool InvertBoundInformation(CramerRaoBound* bound, Eigen::MatrixXd* inverse) {
  if (InvertInformation(bound->information, inverse, &bound->message)) {
    return true;
  }
  bound->status = CramerRaoStatus::kSingular;
  return false;
}

// --- The norm-only bound -----------------------------------------------------

// The entries of the upper-triangular M in the norm-only chart, in order;
// the chart is these 6 and o (3).
constexpr auto& kUpper = internal::kUpperEntries;
constexpr int kNormOnlyChartSize = 9;

// The observations: step means (turntable) or samples (free rotation), and
// each one's noise.
void NormOnlyObservations(const SensorModel& sensor, const Dataset& design,
                          const CramerRaoOptions& options,
                          std::vector<Eigen::Vector3d>* points,
                          std::vector<Eigen::Vector3d>* sigmas) {
  if (!design.steps.empty()) {
    for (const Step& s : design.steps) {
      points->push_back(s.mean);
      sigmas->push_back(ObservationSigma(sensor, options, s.count));
    }
  } else {
    for (const Sample& s : design.samples) {
      points->push_back(s.b);
      sigmas->push_back(ObservationSigma(sensor, options, 1));
    }
  }
}

// The delta method: d(gauge-free)/d(chart) at (M = u, o), with W = M^-1.
Eigen::MatrixXd NormOnlyDeltaJacobian(const Eigen::Matrix3d& u,
                                      const Eigen::Vector3d& o) {
  constexpr int kP = kNormOnlyChartSize;
  Eigen::Matrix<double, kP, 1> chart;
  for (int k = 0; k < 6; ++k) chart(k) = u(kUpper[k][0], kUpper[k][1]);
  chart.tail<3>() = o;
  return DeltaJacobian(
      [&](const DeltaVector& x) -> DeltaVector {
        Eigen::Matrix<internal::DeltaScalar, 3, 3> ua;
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) {
            ua(r, c) = internal::DeltaScalar(0.0, Eigen::VectorXd::Zero(kP));
          }
        }
        for (int k = 0; k < 6; ++k) ua(kUpper[k][0], kUpper[k][1]) = x(k);
        const Eigen::Matrix<internal::DeltaScalar, 3, 1> oa = x.tail<3>();
        return GaugeFreeOf<internal::DeltaScalar>(
            internal::UpperTriangularInverse<internal::DeltaScalar>(ua), oa,
            false);
      },
      chart);
}

// --- The known-angle bound ---------------------------------------------------

// Throws unless `design` is turntable steps, each with its sweep.
void CheckTurntableDesign(const Dataset& design) {
  if (design.kind != DataKind::kTurntable || design.steps.empty()) {
    throw std::invalid_argument(
        "KnownAngleBound: needs turntable steps (sweep and angle)");
  }
  for (const Step& s : design.steps) {
    if (s.sweep == Sweep::kNone) {
      throw std::invalid_argument("KnownAngleBound: a step has no sweep label");
    }
  }
}

// The true field in table axes as F (sin beta, cos beta cos phi, cos beta
// sin phi), beta = elevation out of the plane across the axis t1, phi =
// direction in that plane, and its derivatives by beta and phi.
struct FieldChart {
  Eigen::Vector3d f;
  Eigen::Vector3d df_dbeta;
  Eigen::Vector3d df_dphi;
};

FieldChart FieldInChart(const FieldModel& field) {
  FieldChart c;
  c.f = field.InTable();
  const double f_mag = c.f.norm();
  const double beta = std::asin(c.f(0) / f_mag);
  const double phi = std::atan2(c.f(2), c.f(1));
  c.df_dbeta =
      f_mag * Eigen::Vector3d(std::cos(beta), -std::sin(beta) * std::cos(phi),
                              -std::sin(beta) * std::sin(phi));
  c.df_dphi = f_mag * Eigen::Vector3d(0.0, -std::cos(beta) * std::sin(phi),
                                      std::cos(beta) * std::cos(phi));
  return c;
}

// The columns of the field's elevation and direction and of each sweep's
// angle zero in the known-angle chart; -1 for those not estimated.
struct KnownAngleColumns {
  int beta = -1;
  int phi = -1;
  int zero[3] = {-1, -1, -1};
};

// The known-angle chart's names in *chart: W (row-major), o, then the field
// and the angle zeros as the options estimate them.
KnownAngleColumns KnownAngleChart(const Dataset& design,
                                  const CramerRaoOptions& options,
                                  std::vector<std::string>* chart) {
  KnownAngleColumns columns;
  const char* axes = "xyz";
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      chart->push_back("w" + std::to_string(r) + std::to_string(c));
    }
  }
  for (const char* name : {"ox", "oy", "oz"}) chart->push_back(name);
  if (options.estimate_field) {
    columns.beta = static_cast<int>(chart->size());
    chart->push_back("field_elevation_rad");
    if (!options.estimate_angle_zeros) {
      columns.phi = static_cast<int>(chart->size());
      chart->push_back("field_direction_rad");
    }
  }
  if (options.estimate_angle_zeros) {
    for (Sweep k : design.SweepsPresent()) {
      columns.zero[SweepIndex(k)] = static_cast<int>(chart->size());
      chart->push_back(std::string("zero_") + axes[SweepIndex(k)] + "_rad");
    }
  }
  return columns;
}

// I = sum_i J_i^T Sigma_i^-1 J_i over the design's steps, J_i the Jacobian
// of the predicted reading in the chart of p columns (crlb.h).
Eigen::MatrixXd KnownAngleInformation(const SensorModel& sensor,
                                      const FieldChart& field,
                                      const Dataset& design,
                                      const CramerRaoOptions& options,
                                      const KnownAngleColumns& columns, int p) {
  const Eigen::Matrix3d& w = sensor.w;
  Eigen::MatrixXd info = Eigen::MatrixXd::Zero(p, p);
  Eigen::MatrixXd jac_i(3, p);
  for (const Step& s : design.steps) {
    const int k = SweepIndex(s.sweep);
    const double angle =
        (s.angle_deg + options.angle_zero_deg[static_cast<std::size_t>(k)]) *
        kDegToRad;
    // b = W R_k(-(theta + z_k)) C_k f + o (docs/MATH.md section 2), linear
    // in f.
    const Eigen::Vector3d v = TurntableFieldInSensor<double>(k, field.f, angle);
    jac_i.setZero();
    for (int j = 0; j < 3; ++j) jac_i.block<1, 3>(j, 3 * j) = v.transpose();
    jac_i.block<3, 3>(0, 9).setIdentity();
    if (columns.beta >= 0) {
      jac_i.col(columns.beta) =
          w * TurntableFieldInSensor<double>(k, field.df_dbeta, angle);
    }
    if (columns.phi >= 0) {
      jac_i.col(columns.phi) =
          w * TurntableFieldInSensor<double>(k, field.df_dphi, angle);
    }
    // d/dz R_k(-(theta + z)) = -K_k R_k(-(theta + z)), K_k = [e_k]x.
    if (columns.zero[k] >= 0) {
      jac_i.col(columns.zero[k]) = -w * Skew(Eigen::Vector3d::Unit(k)) * v;
    }
    const Eigen::Vector3d sigma = ObservationSigma(sensor, options, s.count);
    const Eigen::Vector3d weight = sigma.cwiseAbs2().cwiseInverse();
    info.noalias() += jac_i.transpose() * weight.asDiagonal() * jac_i;
  }
  return info;
}

// The delta method on (W, o), the first 12 entries of the chart of p
// columns (the others do not enter the gauge-free vector).
Eigen::MatrixXd KnownAngleDeltaJacobian(const Eigen::Matrix3d& w,
                                        const Eigen::Vector3d& o, int p) {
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
  return jac;
}

constexpr internal::EnumName<CramerRaoStatus> kCramerRaoStatusNames[] = {
    {CramerRaoStatus::kNotRun, "not_run"},
    {CramerRaoStatus::kSuccess, "success"},
    {CramerRaoStatus::kSingular, "singular"},
};

}  // namespace

const char* ToString(CramerRaoStatus status) {
  return internal::NameOf(status, kCramerRaoStatusNames);
}

bool CramerRaoStatusFromString(const std::string& text, CramerRaoStatus* status) {
  return internal::ValueOf(text, kCramerRaoStatusNames, status);
}

std::string CramerRaoBound::BriefReport() const {
  return std::string("Cramer-Rao bound: ") + ToString(status) +
         (IsSolutionUsable() ? "" : ": " + message);
}

CramerRaoBound NormOnlyBound(const SensorModel& sensor, const Dataset& design,
                             const CramerRaoOptions& options) {
  CheckNoise(sensor, options, "NormOnlyBound");
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> sigmas;
  NormOnlyObservations(sensor, design, options, &points, &sigmas);
  if (points.empty()) {
    throw std::invalid_argument(
        "NormOnlyBound: the design has no observations");
  }
  if (!(std::abs(sensor.w.determinant()) > 0.0)) {
    throw std::invalid_argument("NormOnlyBound: the sensor matrix is singular");
  }
  // The chart (docs/MATH.md section 4): M upper triangular with M^T M = W^-T
  // W^-1.
  const Eigen::Matrix3d u =
      ToGauge(sensor.w.inverse(), Gauge::kUpperTriangular);
  const Eigen::Vector3d& o = sensor.offset;

  CramerRaoBound bound;
  bound.observations = static_cast<int>(points.size());
  for (const auto& e : kUpper) {
    bound.chart.push_back("m" + std::to_string(e[0]) + std::to_string(e[1]));
  }
  for (const char* name : {"ox", "oy", "oz"}) bound.chart.push_back(name);
  bound.information = internal::NormOnlyInformation(u, o, points, sigmas);

  Eigen::MatrixXd inverse;
  if (!InvertBoundInformation(&bound, &inverse)) return bound;
  FinishBound(inverse, NormOnlyDeltaJacobian(u, o), false, &bound);
  return bound;
}

CramerRaoBound KnownAngleBound(const SensorModel& sensor,
                               const FieldModel& field, const Dataset& design,
                               const CramerRaoOptions& options) {
  CheckNoise(sensor, options, "KnownAngleBound");
  CheckTurntableDesign(design);
  const FieldChart field_chart = FieldInChart(field);

  CramerRaoBound bound;
  bound.observations = static_cast<int>(design.steps.size());
  const KnownAngleColumns columns =
      KnownAngleChart(design, options, &bound.chart);
  const int p = static_cast<int>(bound.chart.size());
  bound.information =
      KnownAngleInformation(sensor, field_chart, design, options, columns, p);

  Eigen::MatrixXd inverse;
  if (!InvertBoundInformation(&bound, &inverse)) return bound;
  FinishBound(inverse, KnownAngleDeltaJacobian(sensor.w, sensor.offset, p),
              true, &bound);
  return bound;
}

}  // namespace magcal
