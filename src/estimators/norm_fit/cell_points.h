// The points a norm fit of direction cells fits (docs/MATH.md section 3.6).
#ifndef MAGCAL_ESTIMATORS_NORM_FIT_CELL_POINTS_H_
#define MAGCAL_ESTIMATORS_NORM_FIT_CELL_POINTS_H_

#include <vector>

#include <Eigen/Core>

#include "magcal/calibration.h"
#include "magcal/direction_cells.h"

namespace magcal::internal {

// Each cell's mean moved along the normal of the ellipsoid of `c` so that
// its norm |M (m - o)| gains the cell's curvature term 1/2 tr(H C): to
// second order the mean of |M (b_i - o)| over the cell's samples, H the
// Hessian of |M (b - o)| at the mean and C the cell's covariance (scatter /
// count) less the noise's share noise_variance (n - 1) / n I (per channel,
// raw units^2; 0 keeps the whole covariance).
std::vector<Eigen::Vector3d> CurvatureCorrectedMeans(const DirectionCells& cells,
                                                     const Calibration& c,
                                                     double noise_variance);

// The noise of one sample, from the cells at calibration `c` (field F):
// the radial scatter of the samples about the shell, between the cells
// (n_c r_c^2, r_c = |M (m'_c - o)| - F at the corrected means m'_c) plus
// within them (the scatter along the normal), over N - k. In raw units along
// the normal (divided by |M^T u|), and in field units (the norm residual).
struct CellNoise {
  double raw_variance = 0.0;
  double field_variance = 0.0;
};
CellNoise EstimateCellNoise(const DirectionCells& cells,
                            const std::vector<Eigen::Vector3d>& corrected,
                            const Calibration& c, double field, int parameters);

// sigma / sqrt(count) on every channel of every cell.
std::vector<Eigen::Vector3d> CountSigmas(const DirectionCells& cells, double sigma);

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_NORM_FIT_CELL_POINTS_H_
