// The fits' shared preconditions: enough points, not (nearly) coplanar.
#include "diagnostics/coverage.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Eigenvalues>

namespace magcal::internal {

double CoverageRatio(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 2) return 0.0;
  // The points divided by a power of two near the largest |coordinate|
  // (exact; the ratio is unit-free), so that the scatter neither overflows
  // nor underflows.
  double largest = 0.0;
  for (const Eigen::Vector3d& p : points) largest = std::max(largest, p.cwiseAbs().maxCoeff());
  const int k = largest > 0.0 && std::isfinite(largest) ? std::ilogb(largest) : 0;
  auto scaled = [k](const Eigen::Vector3d& p) {
    return Eigen::Vector3d(std::ldexp(p(0), -k), std::ldexp(p(1), -k), std::ldexp(p(2), -k));
  };
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) mean += scaled(p);
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector3d d = scaled(p) - mean;
    scatter.noalias() += d * d.transpose();
  }
  const Eigen::Vector3d lambda =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter, Eigen::EigenvaluesOnly)
          .eigenvalues();  // ascending
  if (!(lambda(2) > 0.0)) return 0.0;
  return std::sqrt(std::max(lambda(0), 0.0) / lambda(2));
}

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
