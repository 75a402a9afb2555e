// Determinacy and standard errors of the known-angle fit (parts.h): the
// information over every free parameter and its tests, the covariance of
// W, o and e, the delta method for the sensitivities and the misalignment,
// and the design test.
#include <ceres/ceres.h>

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <vector>

#include "estimators/common/gauge_free.h"
#include "estimators/common/information.h"
#include "estimators/turntable/parts.h"
#include "magcal/units.h"
#include "internal/text_format.h"

namespace magcal::internal {
namespace {

// The parameter blocks of the information, W, o, e first (the covariance's
// 13 x 13 block is theirs), then the zeros and the drifts; their names in
// *names, one per column.
std::vector<double*> InformationBlocks(const std::vector<TurntableSweep>& sweeps,
                                       bool fit_drift, TurntableParameters* p,
                                       std::vector<std::string>* names) {
  std::vector<double*> blocks = {p->w.data(), p->o.data(), &p->elevation};
  *names = {"W(0,0)",   "W(0,1)",   "W(0,2)",         "W(1,0)", "W(1,1)",
            "W(1,2)",   "W(2,0)",   "W(2,1)",         "W(2,2)", "x offset",
            "y offset", "z offset", "field elevation"};
  for (const TurntableSweep& d : sweeps) {
    const int k = SweepIndex(d.sweep);
    blocks.push_back(&p->zero[k]);
    names->push_back(std::string("angle zero of sweep ") + ToString(d.sweep));
  }
  if (fit_drift) {
    for (const TurntableSweep& d : sweeps) {
      blocks.push_back(p->drift[SweepIndex(d.sweep)].data());
      for (const char* c : {"x", "y", "z"}) {
        names->push_back(std::string("drift of ") + c + " in sweep " +
                         ToString(d.sweep));
      }
    }
  }
  return blocks;
}

// The delta method on W (row-major, the covariance's order, with covariance
// cw): the covariance of the sensitivities and, for det W > 0, of the
// misalignment's rotation vector in degrees (zero rows otherwise).
Eigen::Matrix<double, 6, 6> DerivedCovariance(
    const Eigen::Matrix3d& sensor_matrix, double det,
    const Eigen::Matrix<double, 9, 9>& cw) {
  Eigen::Matrix<double, 9, 1> w_row_major;
  for (int i = 0; i < 9; ++i) w_row_major(i) = sensor_matrix(i / 3, i % 3);
  return internal::DeltaCovariance(
      [det](const internal::DeltaVector& x) -> internal::DeltaVector {
        using internal::DeltaScalar;
        const Eigen::Matrix<DeltaScalar, 3, 3> w = internal::RowMajorMatrix(x);
        internal::DeltaVector out(6);
        out.head<3>() = internal::ShapeOf(w).head<3>();
        if (det > 0.0) {
          out.tail<3>() = internal::RotationVectorOf<DeltaScalar>(
                              internal::MisalignmentOf<DeltaScalar>(w)) *
                          DeltaScalar(kRadToDeg);
        } else {
          for (int j = 3; j < 6; ++j) out(j) = DeltaScalar(0.0, Eigen::VectorXd::Zero(9));
        }
        return out;
      },
      w_row_major, cw);
}

}  // namespace

void EvaluateDeterminacy(const std::vector<TurntableSweep>& sweeps, double magnitude,
                         const TurntableFitOptions& options,
                         ceres::Problem* problem, TurntableFitOnce* f) {
  TurntableParameters& p = f->p;
  const std::vector<double*> blocks =
      InformationBlocks(sweeps, options.fit_drift, &p, &f->parameter_names);
  f->information = internal::EvaluateInformation(problem, blocks);
  Eigen::MatrixXd c;
  if (!f->information.Covariance(options.determinacy.min_information_ratio, &c)) return;
  f->covariance = c.topLeftCorner<13, 13>();
  // The natural scales, in the order of `blocks`.
  const double w_scale = p.W().norm() / std::sqrt(3.0);
  Eigen::VectorXd scale = Eigen::VectorXd::Ones(c.rows());
  scale.head<9>().setConstant(w_scale);
  scale.segment<3>(9).setConstant(w_scale * magnitude);
  if (options.fit_drift)
    scale.tail(3 * sweeps.size()).setConstant(w_scale * magnitude);
  f->poorly_determined = internal::PoorlyDetermined(
      c, scale, options.determinacy.max_relative_std, &f->worst_relative_std);
  f->covariance_ok = f->poorly_determined.empty();
}

std::string UnobservableMessage(const TurntableFitOnce& f, const TurntableFitOptions& options) {
  if (!f.poorly_determined.empty()) {
    return internal::UndeterminedMessage(
        f.parameter_names, f.poorly_determined, f.worst_relative_std,
        options.determinacy.max_relative_std,
        "A sweep whose readings hardly turn (the field near its turntable "
        "axis) determines neither its channels' offsets nor their scale: "
        "tilt the axis away from the field");
  }
  return internal::UndeterminedMessage(
      f.parameter_names, f.information, options.determinacy.min_information_ratio,
      "A sweep whose readings do not turn (the field along its turntable "
      "axis) determines neither its channels' offsets nor their scale: "
      "tilt the axis away from the field");
}

bool IsUnobservable(const TurntableFitOnce& f, const TurntableFitOptions& options) {
  return f.information.evaluated &&
         (f.information.ratio < options.determinacy.min_information_ratio ||
          !f.poorly_determined.empty());
}

void FillStandardErrors(const TurntableFitOnce& f, const TurntableFitOptions& options,
                        bool unobservable, TurntableFitResult* r) {
  TurntableFitSummary& sum = r->summary;
  r->uncertainty.covariance_ok = f.covariance_ok;
  sum.information_ratio = f.information.ratio;
  if (options.determinacy.compute_covariance && !f.covariance_ok && f.solved &&
      !unobservable) {
    sum.warnings.push_back(
        {WarningCode::kNoStandardErrors,
         "the information matrix could not be inverted: no standard errors"});
  }
  if (!f.covariance_ok) return;
  const Eigen::Matrix<double, 13, 13>& c = f.covariance;
  for (int j = 0; j < 3; ++j)
    r->uncertainty.offset_std(j) = std::sqrt(c(9 + j, 9 + j));
  for (int i = 0; i < 9; ++i) {
    r->uncertainty.sensor_matrix_std(i / 3, i % 3) = std::sqrt(c(i, i));
  }
  r->uncertainty.field_elevation_std_deg = std::sqrt(c(12, 12)) * kRadToDeg;
  const double det = r->sensor_matrix.determinant();
  const Eigen::Matrix<double, 6, 6> cd =
      DerivedCovariance(r->sensor_matrix, det, c.topLeftCorner<9, 9>());
  r->uncertainty.sensitivity_std = cd.diagonal().head<3>().cwiseSqrt();
  if (det > 0.0)
    r->uncertainty.misalignment_std_deg = cd.diagonal().tail<3>().cwiseSqrt();
}

void TestDesign(const std::vector<TurntableSweep>& sweeps, double magnitude,
                const TurntableFitOptions& options, TurntableFitResult* r) {
  TurntableFitSummary& sum = r->summary;
  sum.max_design_std_ratio = options.determinacy.max_design_std_ratio;
  double noise2 = 0.0;
  int steps = 0;
  for (const TurntableSweep& d : sweeps) {
    noise2 += std::pow(r->points.step_noise(SweepIndex(d.sweep)), 2);
    steps += static_cast<int>(d.steps.size());
  }
  const double sigma = std::sqrt(noise2 / static_cast<double>(sweeps.size()));
  const double scale = r->sensor_matrix.norm() * magnitude;
  if (!r->uncertainty.covariance_ok || !(sigma > 1e-10 * scale) || steps == 0)
    return;
  const double design = sigma * std::sqrt(3.0) / (magnitude * std::sqrt(steps));
  sum.design_std_ratio = r->uncertainty.sensor_matrix_std.maxCoeff() / design;
  if (sum.status != TurntableFitStatus::kSuccess ||
      !(sum.design_std_ratio > options.determinacy.max_design_std_ratio)) {
    return;
  }
  sum.status = TurntableFitStatus::kWeak;
  sum.message =
      Format("weakly determined: W's standard errors reach %.0fx what these steps "
          "would give with the field across the turntable axis",
          sum.design_std_ratio) +
      Format(" (above %.0fx is weak)", options.determinacy.max_design_std_ratio) +
      Format("; the field stands %.1f deg out of the plane the table turns in: "
          "turn the axis so that the field lies across it",
          std::abs(r->field_elevation_deg));
}

}  // namespace magcal::internal
