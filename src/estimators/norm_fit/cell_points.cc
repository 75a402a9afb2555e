// Curvature-corrected cell means (estimators/norm_fit/cell_points.h).
#include "estimators/norm_fit/cell_points.h"

#include <cmath>

namespace magcal::internal {

std::vector<Eigen::Vector3d> CurvatureCorrectedMeans(const DirectionCells& cells,
                                                     const Calibration& c,
                                                     double noise_variance) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(cells.cells.size());
  const Eigen::Matrix3d& m = c.matrix;
  for (const DirectionCell& cell : cells.cells) {
    const double n = static_cast<double>(cell.count);
    const Eigen::Vector3d y = m * (cell.mean - c.offset);
    const double norm = y.norm();
    if (cell.count < 2 || !(norm > 0.0)) {
      out.push_back(cell.mean);
      continue;
    }
    const Eigen::Matrix3d cov = cell.scatter / n - noise_variance * ((n - 1.0) / n) *
                                                       Eigen::Matrix3d::Identity();
    const Eigen::Vector3d u = y / norm;
    // H = M^T (I - u u^T) M / |y|; tr(H C) = sum of H .* C (both symmetric).
    const Eigen::Matrix3d h =
        m.transpose() * (Eigen::Matrix3d::Identity() - u * u.transpose()) * m / norm;
    const double shift = 0.5 * h.cwiseProduct(cov).sum();
    // Along g = M^T u, the gradient of the norm: |M (m + t g - o)| gains t |g|^2.
    const Eigen::Vector3d g = m.transpose() * u;
    out.push_back(cell.mean + g * (shift / g.squaredNorm()));
  }
  return out;
}

CellNoise EstimateCellNoise(const DirectionCells& cells,
                            const std::vector<Eigen::Vector3d>& corrected,
                            const Calibration& c, double field, int parameters) {
  double raw = 0.0, norm = 0.0;
  for (std::size_t i = 0; i < cells.cells.size(); ++i) {
    const DirectionCell& cell = cells.cells[i];
    const Eigen::Vector3d y = c.Apply(corrected[i]);
    const double length = y.norm();
    if (!(length > 0.0)) continue;
    const Eigen::Vector3d g = c.matrix.transpose() * (y / length);
    const double n = static_cast<double>(cell.count);
    const double r = length - field;
    const double within = g.dot(cell.scatter * g);  // field units^2
    norm += n * r * r + within;
    raw += (n * r * r + within) / g.squaredNorm();
  }
  const double dof = static_cast<double>(cells.sample_count) - parameters;
  CellNoise out;
  if (dof > 0.0) {
    out.raw_variance = raw / dof;
    out.field_variance = norm / dof;
  }
  return out;
}

std::vector<Eigen::Vector3d> CountSigmas(const DirectionCells& cells, double sigma) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(cells.cells.size());
  for (const DirectionCell& cell : cells.cells) {
    out.push_back(Eigen::Vector3d::Constant(sigma / std::sqrt(static_cast<double>(cell.count))));
  }
  return out;
}

}  // namespace magcal::internal
