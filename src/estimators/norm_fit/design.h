// What the data's design lets the norm fit determine, judged at its
// estimate (docs/MATH.md section 5.6): the expected (Fisher) information of
// the norm constraint with the points moved onto the fitted surface, so
// that the noise does not add the out-of-plane spread that the observed
// information mistakes for curvature near a turntable axis; and, for a
// model that holds parameters, how far the offset would move if what it
// holds were off by a stated amount.
#ifndef MAGCAL_ESTIMATORS_NORM_FIT_DESIGN_H_
#define MAGCAL_ESTIMATORS_NORM_FIT_DESIGN_H_

#include <Eigen/Core>
#include <limits>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/fit.h"

namespace magcal::internal {

// The Fisher information of the norm constraint g = |M (b - o)|^2 - F^2 in
// the chart (the 6 entries of the upper-triangular M = u, then o) over
// `points` with per-channel standard deviations `sigmas` (raw units):
// sum_i grad g_i grad g_i^T / Var(g_i), Var to first order in the noise.
Eigen::MatrixXd NormOnlyInformation(const Eigen::Matrix3d& u,
                                    const Eigen::Vector3d& o,
                                    const std::vector<Eigen::Vector3d>& points,
                                    const std::vector<Eigen::Vector3d>& sigmas);

// The entries of the upper-triangular M in the norm-only chart, in order
// (as GaugedMatrix for Gauge::kUpperTriangular); the chart is these 6 and o.
inline constexpr int kUpperEntries[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};

// The held parameters' stated sizes: 1 deg of non-orthogonality (an
// off-diagonal entry of M of that fraction of its diagonal) and 1 % of
// sensitivity difference between axes.
inline constexpr double kHeldAngleDeg = 1.0;
inline constexpr double kHeldScaleFraction = 0.01;

struct NormDesign {
  bool evaluated = false;
  // The offset's standard errors from the expected information in the
  // model's own parameters, in raw units, with the sigmas given (unit
  // sigmas for an unweighted fit: then only the ratio means anything).
  Eigen::Vector3d offset_std =
      Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  // What the same points would give spread over the whole sphere:
  // sqrt(3 / sum_i 1 / sigma_i^2), sigma_i the noise along point i's normal.
  double ideal_offset_std = std::numeric_limits<double>::quiet_NaN();
  // max_j offset_std(j) / ideal_offset_std.
  double std_ratio = std::numeric_limits<double>::quiet_NaN();
  // Smaller models: per axis, the root sum of squares of the offset's shifts
  // when each held parameter is off by its stated size (kHeldAngleDeg,
  // kHeldScaleFraction), raw units; zero for the full model.
  Eigen::Vector3d held_offset_shift =
      Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  // The same for the sensitivities s_j = sqrt((W W^T)_jj): the estimate's
  // error, the held parameter's own part included (raw units per field unit).
  Eigen::Vector3d held_sensitivity_shift =
      Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
};

// The design at the fitted calibration `c` (any gauge, |M (b - o)| = field
// on the fitted surface) of `model`. sigmas empty: unit sigmas. Not
// evaluated (evaluated = false) when the information is singular.
NormDesign AssessNormDesign(const std::vector<Eigen::Vector3d>& points,
                            const std::vector<Eigen::Vector3d>& sigmas,
                            const Calibration& c, double field, FitModel model);

// Whether a model that holds parameters fits its points (docs/MATH.md
// section 5.7). Held non-orthogonality and sensitivity differences leave a
// residual that is a quadratic form in the field's direction u_i (the unit
// vector of M (b_i - o)): r_i = |M (b_i - o)| - F ~ F u_i^T E u_i, E the
// symmetric error of what is held. The residuals are regressed, weighted by
// their noise along u_i, on what the fit could absorb (the offset's u_i,
// and the quadratics of the scales it fits) and then also on the held
// quadratics; the drop in the weighted sum of squares over the augmented
// fit's residual variance is chi^2 with `dof` degrees of freedom (the rank
// the held quadratics add) where the model is right, whatever the noise
// level. structure_fraction is the RMS of the fitted held part over F, less
// the share the noise alone gives it (dof / chi2 of it): about 0 where the
// model is right.
struct HeldMisfit {
  bool evaluated = false;
  double chi2 = std::numeric_limits<double>::quiet_NaN();
  int dof = 0;
  double structure_fraction = std::numeric_limits<double>::quiet_NaN();
  // The largest structure (RMS over F) that the held parameters within
  // their stated sizes (kHeldAngleDeg, kHeldScaleFraction) could leave on
  // these points after the fitted ones absorb their part: the sum over
  // the held quadratics of each one's visible RMS at its size.
  double stated_fraction = std::numeric_limits<double>::quiet_NaN();
};
HeldMisfit AssessHeldMisfit(const std::vector<Eigen::Vector3d>& points,
                            const std::vector<Eigen::Vector3d>& sigmas,
                            const Calibration& c, double field, FitModel model);

// The 0.999 quantile of chi^2 with dof = 1..6 degrees of freedom (NaN
// beyond).
double ChiSquare999(int dof);

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_NORM_FIT_DESIGN_H_
