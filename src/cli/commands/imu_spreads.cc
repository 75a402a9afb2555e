// The joint fit's spreads (cli/commands/imu_spreads.h).
#include "cli/commands/imu_spreads.h"

#include <algorithm>
#include <cmath>

#include "magcal/units.h"

namespace magcal::cli {
namespace {

// The angle (deg) of b below the plane normal to up.
double DipOf(const Eigen::Vector3d& up, const Eigen::Vector3d& b) {
  return std::asin(std::max(
             -1.0, std::min(1.0, -up.dot(b) / (up.norm() * b.norm())))) *
         kRadToDeg;
}

double StdOf(const std::vector<double>& x) {
  if (x.size() < 2) return 0.0;
  double m = 0.0, s = 0.0;
  for (double v : x) m += v / static_cast<double>(x.size());
  for (double v : x) s += (v - m) * (v - m);
  return std::sqrt(s / static_cast<double>(x.size() - 1));
}

}  // namespace

Spreads SpreadsOf(const ImuFitResult& r, const std::vector<ImuPose>& poses,
                  double gravity, double field) {
  std::vector<double> mag, accel;
  Spreads out;
  for (const ImuPose& q : poses) {
    const Eigen::Vector3d up = r.accelerometer.Apply(q.a);
    const Eigen::Vector3d b = r.magnetometer.Apply(q.b);
    accel.push_back(up.norm() / gravity);
    mag.push_back(b.norm() / field);
    out.dips.push_back(DipOf(up, b));
    out.raw_dips.push_back(DipOf(q.a, q.b));
  }
  out.mag_norm = StdOf(mag);
  out.accel_norm = StdOf(accel);
  out.dip = StdOf(out.dips);
  out.raw_dip = StdOf(out.raw_dips);
  return out;
}

RollSpread SpreadOf(const ImuFitResult& r, const std::vector<ImuPose>& poses,
                    const std::vector<std::size_t>& group) {
  double c = 0.0, s = 0.0;
  std::vector<double> inclination;
  for (std::size_t i : group) {
    const AxisDirection d =
        AxisDirectionOf(r.accelerometer, r.magnetometer, poses[i].a, poses[i].b,
                        r.pointing_axis);
    c +=
        std::cos(d.azimuth_deg * kDegToRad) / static_cast<double>(group.size());
    s +=
        std::sin(d.azimuth_deg * kDegToRad) / static_cast<double>(group.size());
    inclination.push_back(d.inclination_deg);
  }
  const double length = std::min(1.0, std::hypot(c, s));
  return {std::sqrt(-2.0 * std::log(length)) * kRadToDeg, StdOf(inclination)};
}

}  // namespace magcal::cli
