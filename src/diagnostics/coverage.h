// The preconditions that the ellipsoid fit and the norm fit share: enough
// points, and points that are not (nearly) in one plane.
#ifndef MAGCAL_DIAGNOSTICS_COVERAGE_H_
#define MAGCAL_DIAGNOSTICS_COVERAGE_H_

#include <string>
#include <vector>

#include <Eigen/Core>

namespace magcal::internal {

// sqrt(lambda_min / lambda_max) of the scatter matrix of the points about
// their mean: 0 for coplanar points (and for fewer than 2), 1 for an
// isotropic cloud.
double CoverageRatio(const std::vector<Eigen::Vector3d>& points);

enum class CoverageCheck { kOk, kTooFewPoints, kCoplanar };

// "N points; at least M are needed".
std::string TooFewPointsMessage(int points, int min_points);

// At least max(min_points, 10) points, and CoverageRatio(points) (set in
// *coverage_ratio once there are enough points) at least min_coverage_ratio.
// Sets *message for a failed check.
CoverageCheck CheckCoverage(const std::vector<Eigen::Vector3d>& points,
                            int min_points, double min_coverage_ratio,
                            double* coverage_ratio, std::string* message);

}  // namespace magcal::internal

#endif  // MAGCAL_DIAGNOSTICS_COVERAGE_H_
