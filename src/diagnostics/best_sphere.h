// The geometric best circle (Dim = 2) or sphere (Dim = 3) through a set of
// points: the centre c and radius R that minimise sum_i (|p_i - c| - R)^2,
// the sum of squared radial (orthogonal) distances. Used by the nonlinearity
// measures of docs/MATH.md section 6; no Ceres (the problem has 3 or 4 unknowns).
#ifndef MAGCAL_DIAGNOSTICS_BEST_SPHERE_H_
#define MAGCAL_DIAGNOSTICS_BEST_SPHERE_H_

#include <vector>

#include <Eigen/Core>

#include "magcal/nonlinearity.h"

namespace magcal::internal {

template <int Dim>
struct BestSphere {
  Eigen::Matrix<double, Dim, 1> centre = Eigen::Matrix<double, Dim, 1>::Zero();
  double radius = 0.0;
  int iterations = 0;
  // kSuccess: the relative change of the cost below the tolerance;
  // kMaxIterations: stopped there, the result is the best seen;
  // kDegenerate: too few points, or all on a line / plane.
  ShapeFitStatus status = ShapeFitStatus::kDegenerate;
};

struct BestSphereOptions {
  // Fit the centre (true) or keep it at the origin. With the centre fixed
  // the least-squares radius is the mean of |p_i| and no iteration is needed.
  bool fit_centre = true;
  // A radius > 0 is kept fixed; <= 0 fits it.
  double fixed_radius = 0.0;
  int max_iterations = 100;
  // Stop when the cost changes by less than this fraction of itself (or the
  // step by less than this fraction of the radius).
  double tolerance = 1e-15;
};

// Start: the algebraic (Kasa) fit |p|^2 = 2 c.p + (R^2 - |c|^2), linear in
// (c, R^2 - |c|^2). Then Levenberg-Marquardt on r_i = |p_i - c| - R with
// the Jacobian dr_i/dc = -(p_i - c)^T / |p_i - c|, dr_i/dR = -1.
template <int Dim>
BestSphere<Dim> FitBestSphere(
    const std::vector<Eigen::Matrix<double, Dim, 1>>& points,
    const BestSphereOptions& options);

extern template BestSphere<2> FitBestSphere<2>(
    const std::vector<Eigen::Vector2d>&, const BestSphereOptions&);
extern template BestSphere<3> FitBestSphere<3>(
    const std::vector<Eigen::Vector3d>&, const BestSphereOptions&);

}  // namespace magcal::internal

#endif  // MAGCAL_DIAGNOSTICS_BEST_SPHERE_H_
