// The norm fit's models (magcal/fit.h FitModel, docs/MATH.md section 3.2):
// which directions of the chart's 9 parameters (the 6 free entries of M,
// GaugedMatrix, then the 3 of o) each model lets the fit move, how Ceres
// holds the others, and the names, scales and start that go with them.
#ifndef MAGCAL_ESTIMATORS_NORM_FIT_MODEL_H_
#define MAGCAL_ESTIMATORS_NORM_FIT_MODEL_H_

#include <string>
#include <vector>

#include <Eigen/Core>

#include "magcal/calibration.h"
#include "magcal/fit.h"

namespace ceres {
class Problem;
}

namespace magcal::internal {

// The free parameters of M in the model: 6 (full), 3 (diagonal), 1 (sphere),
// 0 (offset only); with the offset's 3, the model's k.
int MatrixParameters(FitModel model);
inline int ModelParameters(FitModel model) { return MatrixParameters(model) + 3; }

// The 9 x k map from the model's k parameters to the chart's 9: the full
// model's identity; diagonal: M(0,0), M(1,1), M(2,2); sphere: s, M = s I.
Eigen::MatrixXd ModelBasis(FitModel model);

// Holds M's block `m` (6 entries) of `problem` to the model: a manifold of
// the directions it may move in (diagonal, sphere), or constant (offset
// only); nothing for the full model. `m` must already lie on the model.
void RestrictToModel(FitModel model, double* m, ceres::Problem* problem);

// Puts the 6 entries of M on the model: the off-diagonal entries 0; the
// sphere's diagonal the mean of the three; offset only, the identity.
void ProjectOnModel(FitModel model, double* m);

// The start on the model: the diagonal model takes the column norms of M
// (M^T M's diagonal is kept), the sphere their RMS, both with the start's
// offset. Offset only: M = I and the offset on the line from the points'
// centroid through the start's offset, at the distance t that makes the RMS
// of |b - o| equal to F (V + t^2 = F^2, V the points' mean squared distance
// from their centroid; t = 0 when V >= F^2): the start's side of the
// points, at the radius this model holds.
Calibration ModelStart(const Calibration& start, FitModel model,
                       const std::vector<Eigen::Vector3d>& points, double field);

// "x offset", "M(0,1)", "s (M = s I)": the model's k parameters by name.
std::vector<std::string> ModelParameterNames(FitModel model, Gauge gauge);

// The natural scale of each of the model's k parameters, for the second
// test of determinacy: M's entries, its RMS row norm; offsets, the field in
// raw units (F over that).
Eigen::VectorXd ModelParameterScales(FitModel model, const Eigen::Matrix3d& m,
                                     double field);

// "sphere model (one scale and the offset)": the model in words.
std::string ModelDescription(FitModel model);

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_NORM_FIT_MODEL_H_
