// Where a body axis points (magcal/imu_fit.h): its azimuth and inclination
// at each pose, and a pointing axis fitted to groups of rolled poses.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimators/imu/parts.h"
#include "magcal/imu_fit.h"
#include "magcal/units.h"

namespace magcal {

AxisDirection internal::DirectionOfWorld(const Eigen::Vector3d& w) {
  // World: x north, y west, z up.
  const Eigen::Vector3d u = w.normalized();
  AxisDirection d;
  d.azimuth_deg = std::atan2(-u(1), u(0)) * kRadToDeg;
  if (d.azimuth_deg < 0.0) d.azimuth_deg += 360.0;
  d.inclination_deg =
      std::asin(std::max(-1.0, std::min(1.0, u(2)))) * kRadToDeg;
  return d;
}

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
    out.push_back(internal::DirectionOfWorld(r.transpose() * e));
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
  bool any = false;
  for (const std::vector<std::size_t>& g : groups) any = any || g.size() >= 2;
  if (!any) {
    throw std::invalid_argument(
        "FitPointingAxis: needs a group of at least two poses");
  }
  bool varies = false;
  const Eigen::Vector3d axis =
      internal::PointingAxisOf(result.attitudes, groups, nominal, &varies);
  if (!varies) {
    throw std::invalid_argument(
        "FitPointingAxis: the groups' attitudes do not vary: they do not "
        "determine the axis");
  }
  return axis;
}

AxisDirection AxisDirectionOf(const Calibration& accelerometer,
                              const Calibration& magnetometer,
                              const Eigen::Vector3d& a,
                              const Eigen::Vector3d& b,
                              const Eigen::Vector3d& axis) {
  if (!(axis.norm() > 0.0) || !axis.allFinite()) {
    throw std::invalid_argument(
        "AxisDirectionOf: the axis is zero or not finite");
  }
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const Eigen::Vector3d g = accelerometer.Apply(a);
  const Eigen::Vector3d f = magnetometer.Apply(b);
  AxisDirection d{kNaN, kNaN};
  if (!(g.norm() > 0.0)) return d;
  const Eigen::Vector3d up = g.normalized();
  const Eigen::Vector3d horizontal = f - f.dot(up) * up;
  if (!(horizontal.norm() > 1e-12 * f.norm())) return d;
  const Eigen::Vector3d north = horizontal.normalized();
  const Eigen::Vector3d east = north.cross(up);
  const Eigen::Vector3d e = axis.normalized();
  d.azimuth_deg = std::atan2(e.dot(east), e.dot(north)) * kRadToDeg;
  if (d.azimuth_deg < 0.0) d.azimuth_deg += 360.0;
  d.inclination_deg =
      std::asin(std::max(-1.0, std::min(1.0, e.dot(up)))) * kRadToDeg;
  return d;
}

}  // namespace magcal
