#include "internal/coverage.h"

#include <algorithm>
#include <cstdio>

#include "magcal/ellipsoid_fit.h"

namespace magcal::internal {

std::string TooFewPointsMessage(int points, int min_points) {
  return std::to_string(points) + " points; at least " + std::to_string(min_points) +
         " are needed";
}

CoverageCheck CheckCoverage(const std::vector<Eigen::Vector3d>& points,
                            int min_points, double min_coverage_ratio,
                            double* coverage_ratio, std::string* message) {
  const int n = static_cast<int>(points.size());
  const int needed = std::max(min_points, 10);
  if (n < needed) {
    *message = TooFewPointsMessage(n, needed);
    return CoverageCheck::kTooFewPoints;
  }
  *coverage_ratio = CoverageRatio(points);
  if (*coverage_ratio < min_coverage_ratio) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "the points lie (nearly) in one plane (coverage %.3g < %.3g): "
                  "one sweep or one turn determines no ellipsoid",
                  *coverage_ratio, min_coverage_ratio);
    *message = buf;
    return CoverageCheck::kCoplanar;
  }
  return CoverageCheck::kOk;
}

}  // namespace magcal::internal
