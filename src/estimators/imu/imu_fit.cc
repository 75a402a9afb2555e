// The joint magnetometer-accelerometer fit (magcal/imu_fit.h): the solve,
// the noise from the residuals, the determinacy, the standard errors and
// the result.
#include "magcal/imu_fit.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimators/common/information.h"
#include "estimators/common/option_checks.h"
#include "estimators/common/solver.h"
#include "estimators/imu/parts.h"
#include "internal/enum_table.h"
#include "internal/text_format.h"
#include "magcal/units.h"

namespace magcal {

double HeadingDeg(const Calibration& accelerometer,
                  const Calibration& magnetometer, const Eigen::Vector3d& a,
                  const Eigen::Vector3d& b) {
  // The body x axis' azimuth.
  return AxisDirectionOf(accelerometer, magnetometer, a, b,
                         Eigen::Vector3d::UnitX())
      .azimuth_deg;
}

namespace {

using internal::ImuParameters;

constexpr std::size_t kMinPoses = 10;
// The information and the leverages are dense: (22 + 3N)^2 and 6N (22 + 3N).
constexpr std::size_t kMaxPoses = 500;
using internal::kCalibrationParameters;
using internal::kDipIndex;
using internal::kOaIndex;
using internal::kOmIndex;

constexpr internal::EnumName<ImuFitStatus> kStatusNames[] = {
    {ImuFitStatus::kSuccess, "success"},
    {ImuFitStatus::kTooFewPoses, "too_few_poses"},
    {ImuFitStatus::kTooManyPoses, "too_many_poses"},
    {ImuFitStatus::kStartFailed, "start_failed"},
    {ImuFitStatus::kNoConvergence, "no_convergence"},
    {ImuFitStatus::kUnobservable, "unobservable"},
};

// Each sensor's residual RMS per axis (raw units) under p, each pose's
// squared residuals times its weight: that of a pose of weight 1.
void ResidualRms(const std::vector<ImuPose>& poses, const ImuParameters& p,
                 double gravity, double field, double* accel, double* mag) {
  double sa = 0.0, sm = 0.0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    Eigen::Vector3d a, b;
    internal::ImuModel(p, i, gravity, field, &a, &b);
    sa += poses[i].weight * (a - poses[i].a).squaredNorm();
    sm += poses[i].weight * (b - poses[i].b).squaredNorm();
  }
  const double n = 3.0 * static_cast<double>(poses.size());
  *accel = std::sqrt(sa / n);
  *mag = std::sqrt(sm / n);
}

// The residual degrees of freedom of each sensor: 3N less the leverages of
// its rows, sum_i h_ii with H = J (J^T J)^-1 J^T the hat matrix of the
// whitened problem (the parameters' share of each sensor's residuals). False
// where J is rank-deficient.
bool SensorDof(ceres::Problem* problem, double* dof_a, double* dof_m) {
  ceres::CRSMatrix crs;
  if (!problem->Evaluate(ceres::Problem::EvaluateOptions(), nullptr, nullptr,
                         nullptr, &crs)) {
    return false;
  }
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r) {
    for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k)
      j(r, crs.cols[k]) = crs.values[k];
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(j);
  if (qr.rank() < j.cols()) return false;
  const Eigen::MatrixXd q =
      qr.householderQ() * Eigen::MatrixXd::Identity(j.rows(), j.cols());
  *dof_a = 0.0;
  *dof_m = 0.0;
  for (Eigen::Index r = 0; r < j.rows(); ++r) {
    // Each pose's block: 3 accelerometer rows, then 3 magnetometer rows.
    (r % 6 < 3 ? *dof_a : *dof_m) += 1.0 - q.row(r).squaredNorm();
  }
  return *dof_a > 0.0 && *dof_m > 0.0;
}

// One maximum-likelihood solve from p with the noises sigma_a, sigma_m;
// `problem` keeps the residuals for the information.
ceres::Solver::Summary Solve(const std::vector<ImuPose>& poses,
                             const ImuFitOptions& options, double field,
                             double sigma_a, double sigma_m, ImuParameters* p,
                             std::unique_ptr<ceres::Problem>* problem) {
  *problem = std::make_unique<ceres::Problem>();
  internal::AddPoseResiduals(poses, options.gravity, field, sigma_a, sigma_m, p,
                             problem->get());
  ceres::Solver::Options solver = internal::SolverOptionsOf(options.solver);
  solver.linear_solver_type = ceres::DENSE_SCHUR;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, problem->get(), &summary);
  return summary;
}

// The names of the parameters in the information's columns, for the
// undetermined message.
std::vector<std::string> ParameterNames(const ImuParameters& p) {
  std::vector<std::string> n = {"W_a(1,1)", "W_a(1,2)", "W_a(1,3)",
                                "W_a(2,2)", "W_a(2,3)", "W_a(3,3)",
                                "o_a x",    "o_a y",    "o_a z"};
  for (int r = 1; r <= 3; ++r) {
    for (int c = 1; c <= 3; ++c)
      n.push_back("W_m(" + std::to_string(r) + "," + std::to_string(c) + ")");
  }
  for (const char* s : {"o_m x", "o_m y", "o_m z", "dip"}) n.emplace_back(s);
  if (p.Pointed()) {
    n.emplace_back("pointing axis tilt 1");
    n.emplace_back("pointing axis tilt 2");
  }
  for (std::size_t i = 0; i < p.attitude.size(); ++i) {
    const std::string pose = "pose " + std::to_string(i + 1);
    if (p.PoseBlockSize(i) == 1) {
      n.push_back(pose + " roll about the pointing axis");
    } else if (p.Pointed() && p.anchor[i] >= 0) {
      for (const char* s :
           {" target rotation x", " target rotation y", " target rotation z"})
        n.push_back(pose + s);
    } else {
      for (const char* s : {" rotation x", " rotation y", " rotation z"})
        n.push_back(pose + s);
    }
  }
  return n;
}

// The calibrations, alignment, dip and attitudes of p into r; with the
// pointing groups, the axis and each group's target in their order.
void FillEstimates(const ImuParameters& p,
                   const std::vector<std::vector<std::size_t>>& groups,
                   ImuFitResult* r) {
  r->accelerometer.matrix = p.Wa().inverse();
  r->accelerometer.offset = Eigen::Vector3d(p.oa[0], p.oa[1], p.oa[2]);
  r->magnetometer.matrix = p.Wm().inverse();
  r->magnetometer.offset = Eigen::Vector3d(p.om[0], p.om[1], p.om[2]);
  r->dip_deg = p.dip * kRadToDeg;
  if (r->magnetometer.matrix.determinant() > 0.0) {
    r->alignment = MisalignmentRotation(r->magnetometer.matrix);
    r->alignment_deg = internal::RotationVectorOfAlignment(r->alignment);
    r->alignment_angle_deg = r->alignment_deg.norm();
  }
  r->attitudes.clear();
  for (std::size_t i = 0; i < p.attitude.size(); ++i)
    r->attitudes.push_back(p.Attitude(i));
  r->targets.clear();
  if (p.Pointed()) {
    r->pointing_axis = p.PointingAxis();
    r->pointing_axis_angle_deg =
        std::acos(std::max(-1.0, std::min(1.0, r->pointing_axis.dot(p.n)))) *
        kRadToDeg;
    for (const std::vector<std::size_t>& g : groups) {
      const AxisDirection d = internal::DirectionOfWorld(p.Target(g.front()));
      r->targets.push_back(d);
    }
  }
}

constexpr const char* kAdvice =
    "turn the device about more than one axis: poses spread over the sphere "
    "determine both "
    "sensors and their rotation";

// Each parameter's natural scale for the second determinacy test: a
// matrix's entries its RMS entry, the offsets the readings' size (g |W_a|,
// F |W_m|), the dip, the tilts and the attitudes one radian.
Eigen::VectorXd ParameterScales(const ImuParameters& p, double gravity,
                                double field) {
  Eigen::VectorXd s = Eigen::VectorXd::Ones(p.Columns());
  const double wa = p.Wa().norm() / std::sqrt(6.0), wm = p.Wm().norm() / 3.0;
  s.segment(0, 6).setConstant(wa);
  s.segment(kOaIndex, 3).setConstant(gravity * wa);
  s.segment(internal::kWmIndex, 9).setConstant(wm);
  s.segment(kOmIndex, 3).setConstant(field * wm);
  return s;
}

// The determinacy test and the standard errors; false (kUnobservable set)
// where the information does not determine every parameter.
bool FillStandardErrors(ceres::Problem* problem, ImuParameters* p,
                        const ImuFitOptions& options, double field,
                        ImuFitResult* r) {
  const internal::Information info =
      internal::EvaluateInformation(problem, p->Blocks());
  r->information_ratio = info.ratio;
  Eigen::MatrixXd c;
  if (!info.evaluated ||
      !info.Covariance(options.determinacy.min_information_ratio, &c)) {
    r->status = ImuFitStatus::kUnobservable;
    r->message = internal::UndeterminedMessage(
        ParameterNames(*p), info, options.determinacy.min_information_ratio,
        kAdvice);
    return false;
  }
  // The second test: a standard error beyond its parameter's scale.
  double worst = 0.0;
  const std::vector<int> poor =
      internal::PoorlyDetermined(c, ParameterScales(*p, options.gravity, field),
                                 options.determinacy.max_relative_std, &worst);
  if (!poor.empty()) {
    r->status = ImuFitStatus::kUnobservable;
    r->message = internal::UndeterminedMessage(
        ParameterNames(*p), poor, worst, options.determinacy.max_relative_std,
        kAdvice);
    return false;
  }
  for (int j = 0; j < 3; ++j) {
    r->accel_offset_std(j) = std::sqrt(c(kOaIndex + j, kOaIndex + j));
    r->mag_offset_std(j) = std::sqrt(c(kOmIndex + j, kOmIndex + j));
  }
  r->dip_std_deg = std::sqrt(c(kDipIndex, kDipIndex)) * kRadToDeg;
  const Eigen::Matrix3d alignment = internal::AlignmentCovariance(*p, c);
  r->alignment_std_deg = alignment.diagonal().cwiseSqrt();
  // The angle |v|'s, by the delta method along v's direction.
  if (r->alignment_deg.norm() > 0.0) {
    const Eigen::Vector3d u = r->alignment_deg.normalized();
    r->alignment_angle_std_deg = std::sqrt(u.dot(alignment * u));
  }
  if (p->Pointed()) {
    const double v = c(kCalibrationParameters, kCalibrationParameters) +
                     c(kCalibrationParameters + 1, kCalibrationParameters + 1);
    r->pointing_axis_std_deg = std::sqrt(v) * kRadToDeg;
  }
  internal::PredictHeadingError(
      *p, c, options.gravity, field, &r->heading_error_rms_deg,
      &r->heading_error_max_deg, &r->heading_error_by_heading_deg);
  r->azimuth_axis = p->Pointed() ? r->pointing_axis
                    : options.azimuth_axis.norm() > 0.0
                        ? Eigen::Vector3d(options.azimuth_axis.normalized())
                        : Eigen::Vector3d(Eigen::Vector3d::UnitX());
  r->azimuth_error_per_pose_deg = internal::PredictAzimuthErrors(
      *p, c, options.gravity, field, r->azimuth_axis, p->Pointed());
  return true;
}

}  // namespace

const char* ToString(ImuFitStatus status) {
  return internal::NameOf(status, kStatusNames);
}

bool ImuFitOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!(field_magnitude >= 0.0) || !std::isfinite(field_magnitude)) {
    return fail("field_magnitude must be zero (relative) or positive");
  }
  if (!(gravity > 0.0) || !std::isfinite(gravity))
    return fail("gravity must be positive");
  if (!(weak_information_ratio >= 0.0) ||
      !std::isfinite(weak_information_ratio))
    return fail("weak_information_ratio must be zero or positive");
  if (!(mag_noise >= 0.0) || !std::isfinite(mag_noise) ||
      !(accel_noise >= 0.0) || !std::isfinite(accel_noise)) {
    return fail(
        "mag_noise and accel_noise must be zero (estimated) or positive");
  }
  if (!azimuth_axis.allFinite()) return fail("azimuth_axis must be finite");
  if (!pointing_groups.empty() &&
      (!(pointing_axis.norm() > 0.0) || !pointing_axis.allFinite())) {
    return fail("pointing_groups need a pointing_axis (nonzero, finite)");
  }
  for (const std::vector<std::size_t>& g : pointing_groups) {
    if (g.size() < 2) return fail("a pointing group needs at least two poses");
  }
  return internal::PartIsValid(solver, "solver", error) &&
         internal::PartIsValid(determinacy, "determinacy", error);
}

namespace {

// The result of a fit that is not usable: its status, why, and the counts;
// no calibration, attitudes or estimates.
ImuFitResult NotUsable(ImuFitStatus status, const std::string& message,
                       const ImuFitResult& r) {
  ImuFitResult out;
  out.status = status;
  out.message = message;
  out.poses = r.poses;
  out.iterations = r.iterations;
  out.information_ratio = r.information_ratio;
  out.warnings = r.warnings;
  return out;
}

// The solve from the start p: with the noises given, or from the start's
// residuals and then, solved once, each sensor's own residuals over its
// degrees of freedom (the leverages), solved again with them.
ceres::Solver::Summary SolveWithNoise(const std::vector<ImuPose>& poses,
                                      const ImuFitOptions& options,
                                      double field, ImuParameters* p,
                                      std::unique_ptr<ceres::Problem>* problem,
                                      ImuFitResult* r) {
  double rms_a = 0.0, rms_m = 0.0;
  ResidualRms(poses, *p, options.gravity, field, &rms_a, &rms_m);
  // Floored so that noise-free data weigh the sensors by their scale.
  double sigma_a = options.accel_noise > 0.0
                       ? options.accel_noise
                       : std::max(rms_a, 1e-9 * options.gravity);
  double sigma_m = options.mag_noise > 0.0 ? options.mag_noise
                                           : std::max(rms_m, 1e-9 * field);
  ceres::Solver::Summary summary =
      Solve(poses, options, field, sigma_a, sigma_m, p, problem);
  r->iterations = static_cast<int>(summary.iterations.size());
  if (!(options.accel_noise > 0.0 && options.mag_noise > 0.0) &&
      summary.IsSolutionUsable()) {
    const double n = static_cast<double>(poses.size());
    // Without the leverages the two share 3N - 22 equally.
    double dof_a = 0.5 * (3.0 * n - kCalibrationParameters), dof_m = dof_a;
    SensorDof(problem->get(), &dof_a, &dof_m);
    ResidualRms(poses, *p, options.gravity, field, &rms_a, &rms_m);
    if (!(options.accel_noise > 0.0)) {
      sigma_a = std::max(rms_a * std::sqrt(3.0 * n / std::max(dof_a, 1.0)),
                         1e-12 * options.gravity);
    }
    if (!(options.mag_noise > 0.0)) {
      sigma_m = std::max(rms_m * std::sqrt(3.0 * n / std::max(dof_m, 1.0)),
                         1e-12 * field);
    }
    summary = Solve(poses, options, field, sigma_a, sigma_m, p, problem);
    r->iterations += static_cast<int>(summary.iterations.size());
  }
  r->accel_noise = sigma_a;
  r->mag_noise = sigma_m;
  return summary;
}

// The pose counts the fit takes; the status and why where it does not.
bool CountsFit(std::size_t n, ImuFitResult* r) {
  if (n < kMinPoses) {
    *r = NotUsable(
        ImuFitStatus::kTooFewPoses,
        std::to_string(n) + " poses; at least " + std::to_string(kMinPoses) +
            " are needed (each sensor's norm fit of the start needs 10)",
        *r);
    return false;
  }
  if (n > kMaxPoses) {
    *r = NotUsable(
        ImuFitStatus::kTooManyPoses,
        std::to_string(n) + " poses; at most " + std::to_string(kMaxPoses) +
            ": a pose is the mean of the samples at rest (average them, or "
            "find the still intervals first)",
        *r);
    return false;
  }
  return true;
}

}  // namespace

ImuFitResult FitImu(const std::vector<ImuPose>& poses,
                    const ImuFitOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("FitImu: " + why);
  for (const ImuPose& q : poses) {
    if (!q.a.allFinite() || !q.b.allFinite()) {
      throw std::invalid_argument("FitImu: a pose has a non-finite reading");
    }
    if (!(q.weight > 0.0) || !std::isfinite(q.weight)) {
      throw std::invalid_argument(
          "FitImu: a pose's weight must be finite and positive");
    }
  }
  std::vector<bool> grouped(poses.size(), false);
  for (const std::vector<std::size_t>& g : options.pointing_groups) {
    for (std::size_t i : g) {
      if (i >= poses.size()) {
        throw std::invalid_argument("FitImu: pointing group pose " +
                                    std::to_string(i) + " is not among the " +
                                    std::to_string(poses.size()) + " poses");
      }
      if (grouped[i]) {
        throw std::invalid_argument("FitImu: pose " + std::to_string(i) +
                                    " is in two pointing groups");
      }
      grouped[i] = true;
    }
  }
  ImuFitResult r;
  r.poses = poses.size();
  if (!CountsFit(poses.size(), &r)) return r;
  const double field =
      options.field_magnitude > 0.0 ? options.field_magnitude : 1.0;
  ImuParameters p;
  if (!internal::ImuStart(poses, options, &p, &why)) {
    return NotUsable(ImuFitStatus::kStartFailed, why, r);
  }
  std::unique_ptr<ceres::Problem> problem;
  ceres::Solver::Summary summary =
      SolveWithNoise(poses, options, field, &p, &problem, &r);
  if (summary.IsSolutionUsable() &&
      summary.termination_type != ceres::NO_CONVERGENCE &&
      !options.pointing_groups.empty()) {
    // The free fit's attitudes start the pointed one: the axis they roll
    // about, each group's target and each pose's roll.
    std::vector<Eigen::Matrix3d> attitudes;
    for (std::size_t i = 0; i < p.attitude.size(); ++i)
      attitudes.push_back(p.Attitude(i));
    bool varies = false;
    const Eigen::Vector3d u = internal::PointingAxisOf(
        attitudes, options.pointing_groups, options.pointing_axis, &varies);
    p.Point(options.pointing_axis, u, options.pointing_groups);
    const int free_iterations = r.iterations;
    summary = SolveWithNoise(poses, options, field, &p, &problem, &r);
    r.iterations += free_iterations;
  }
  if (!summary.IsSolutionUsable() ||
      summary.termination_type == ceres::NO_CONVERGENCE) {
    return NotUsable(ImuFitStatus::kNoConvergence,
                     "the joint fit did not converge: " + summary.message, r);
  }
  ResidualRms(poses, p, options.gravity, field, &r.accel_residual_rms,
              &r.mag_residual_rms);
  FillEstimates(p, options.pointing_groups, &r);
  if (options.determinacy.compute_covariance &&
      !FillStandardErrors(problem.get(), &p, options, field, &r)) {
    return NotUsable(r.status, r.message, r);
  }
  if (options.determinacy.compute_covariance &&
      r.information_ratio < options.weak_information_ratio) {
    r.warnings.push_back(
        {WarningCode::kWeakDesign,
         internal::Format(
             "the poses barely determine the model (information ratio %.2g, "
             "below %.2g; poses spread over the sphere give 1e-4 and more): "
             "the estimates and their standard errors rest on the noise. A "
             "turntable whose axis is perpendicular to the field (east-west) "
             "keeps gravity and the field in one body plane a sweep: turn its "
             "axis towards north, or add poses off the sweeps",
             r.information_ratio, options.weak_information_ratio)});
  }
  if (r.dip_deg < 0.0) {
    r.warnings.push_back(
        {WarningCode::kNegativeDip,
         internal::Format(
             "the dip is %.2f deg, negative: right in the southern hemisphere; "
             "in "
             "the northern, one of the magnetometer's axes is reversed against "
             "the accelerometer's (the headings are then 180 deg off), or the "
             "accelerometer reports the gravity vector rather than the "
             "specific "
             "force (negate its readings)",
             r.dip_deg)});
  }
  r.status = ImuFitStatus::kSuccess;
  r.message = "converged";
  return r;
}

}  // namespace magcal
