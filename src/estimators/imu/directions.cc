// Where a body axis points (magcal/imu_fit.h): its azimuth and inclination
// at each pose, and a pointing axis fitted to groups of rolled poses.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "magcal/imu_fit.h"
#include "magcal/units.h"

namespace magcal {

std::vector<AxisDirection> AxisDirections(const ImuFitResult& result,
                                          const Eigen::Vector3d& axis) {
  if (!result.IsSolutionUsable()) {
    throw std::invalid_argument("AxisDirections: the fit is not usable (" +
                                std::string(ToString(result.status)) + ")");
  }
  if (!(axis.norm() > 0.0) || !axis.allFinite()) {
    throw std::invalid_argument(
        "AxisDirections: the axis is zero or not finite");
  }
  std::vector<AxisDirection> out;
  const Eigen::Vector3d e = axis.normalized();
  for (const Eigen::Matrix3d& r : result.attitudes) {
    // World: x north, y west, z up.
    const Eigen::Vector3d w = r.transpose() * e;
    AxisDirection d;
    d.azimuth_deg = std::atan2(-w(1), w(0)) * kRadToDeg;
    if (d.azimuth_deg < 0.0) d.azimuth_deg += 360.0;
    d.inclination_deg = std::asin(std::max(-1.0, std::min(1.0, w(2)))) * kRadToDeg;
    out.push_back(d);
  }
  return out;
}

Eigen::Vector3d FitPointingAxis(const ImuFitResult& result,
                                const std::vector<std::vector<std::size_t>>& groups,
                                const Eigen::Vector3d& nominal) {
  if (!result.IsSolutionUsable()) {
    throw std::invalid_argument("FitPointingAxis: the fit is not usable (" +
                                std::string(ToString(result.status)) + ")");
  }
  for (const std::vector<std::size_t>& g : groups) {
    for (std::size_t i : g) {
      if (i >= result.attitudes.size()) {
        throw std::invalid_argument(
            "FitPointingAxis: pose index " + std::to_string(i) +
            " is not among the result's " +
            std::to_string(result.attitudes.size()) + " poses");
      }
    }
  }
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  bool any = false;
  for (const std::vector<std::size_t>& g : groups) {
    if (g.size() < 2) continue;
    Eigen::Matrix3d mean = Eigen::Matrix3d::Zero();
    for (std::size_t i : g)
      mean += result.attitudes[i] / static_cast<double>(g.size());
    for (std::size_t i : g) {
      const Eigen::Matrix3d d = result.attitudes[i] - mean;
      s += d * d.transpose();
    }
    any = true;
  }
  if (!any) throw std::invalid_argument("FitPointingAxis: needs a group of at least two poses");
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(s);
  // Rolled about one axis, one eigenvalue is near zero and the other two
  // are not; attitudes that do not vary leave all three near zero.
  if (!(eig.eigenvalues()(1) > 1e-12 * std::max(1.0, eig.eigenvalues()(2)))) {
    throw std::invalid_argument(
        "FitPointingAxis: the groups' attitudes do not vary: they do not "
        "determine the axis");
  }
  Eigen::Vector3d axis = eig.eigenvectors().col(0);
  return axis.dot(nominal) < 0.0 ? Eigen::Vector3d(-axis) : axis;
}

}  // namespace magcal
