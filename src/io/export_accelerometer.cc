// The joint fit's part of the firmware export (io/export_parts.h): its
// accelerometer and the heading error of the rotation a format drops.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "io/export_parts.h"
#include "magcal/imu_fit.h"
#include "magcal/units.h"

namespace magcal::internal {

// The largest heading error (deg) over headings 0-359 of a level body whose
// field is turned by q^T (the exported field q^T B), under the dip.
double LevelHeadingError(const Eigen::Matrix3d& q, double dip_deg) {
  const Eigen::Vector3d m_w(std::cos(dip_deg * kDegToRad), 0.0,
                            -std::sin(dip_deg * kDegToRad));
  // The level body's heading: up its z, uncalibrated (identity) readings.
  auto heading = [](const Eigen::Vector3d& b) {
    return HeadingDeg(Calibration(), Calibration(), Eigen::Vector3d::UnitZ(),
                      b);
  };
  double worst = 0.0;
  for (int psi = 0; psi < 360; ++psi) {
    const double c = std::cos(psi * kDegToRad), s = std::sin(psi * kDegToRad);
    Eigen::Matrix3d rz;  // world to body of the level body at heading psi
    rz << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
    const Eigen::Vector3d b = rz * m_w;
    double e = heading(q.transpose() * b) - heading(b);
    e = std::remainder(e, 360.0);  // HeadingDeg is in deg
    worst = std::max(worst, std::abs(e));
  }
  return worst;
}

// The accelerometer's part of the file into r: PX4 and ArduPilot take an
// offset and a scale per axis in m/s^2 (the cross-axis terms left out,
// with the tilt error they leave over directions spread over the sphere),
// the other formats M_a and o_a as they are.
void ExportAccelerometer(const ExportInput& in, const ExportOptions& o,
                         ExportResult* r) {
  const Eigen::Matrix3d& m = in.accelerometer.matrix;
  if (!NeedsSymmetric(o.format)) {
    // The readings as recorded: M (P a - o) = (M P) (a - P^T o).
    // (+ 0: a zero entry negated is written 0, not -0.)
    r->accelerometer.matrix = (m * in.accel_axes).array() + 0.0;
    r->accelerometer.offset =
        (in.accel_axes.transpose() * in.accelerometer.offset).array() + 0.0;
    return;
  }
  if (in.accel_axes != Eigen::Matrix3d::Identity()) {
    const bool gravity = in.accel_axes == -Eigen::Matrix3d::Identity();
    throw std::invalid_argument(
        std::string("export --format ") + ToString(o.format) +
        (gravity ? ": the accelerometer reports the gravity vector "
                   "(--accel-sign -1, or --accel-axes -x-y-z); "
                 : ": the accelerometer's axes were mapped (--accel-axes, or "
                   "--accel-sign with them); ") +
        ToString(o.format) +
        (gravity ? "'s accelerometer parameters are for one that reports the "
                   "specific force (use matlab, c or json)"
                 : " calibrates the accelerometer in the axes of its own "
                   "rotation parameters, which this calibration does not know "
                   "(use matlab, c or json, or fit with the accelerometer's "
                   "axes as the firmware reads them)"));
  }
  r->accelerometer.offset = in.accel_ms2_per_unit * in.accelerometer.offset;
  r->accelerometer.matrix = m.diagonal().asDiagonal();
  // Over 2,000 body directions n (a Fibonacci sphere): the reading
  // W_a n, and the angle between n and what the diagonal makes of it.
  const Eigen::Matrix3d w = m.inverse();
  const Eigen::Matrix3d d = r->accelerometer.matrix;
  constexpr int kDirections = 2000;
  double worst = 0.0;
  for (int k = 0; k < kDirections; ++k) {
    const double z = 1.0 - (2.0 * k + 1.0) / kDirections;
    const double phi = 2.39996322972865332 * k;  // the golden angle
    const double rho = std::sqrt(1.0 - z * z);
    const Eigen::Vector3d n(rho * std::cos(phi), rho * std::sin(phi), z);
    const Eigen::Vector3d g = d * (w * n);
    worst = std::max(worst, std::atan2(g.cross(n).norm(), g.dot(n)));
  }
  r->accel_dropped_tilt_deg = worst * kRadToDeg;
  if (r->accel_dropped_tilt_deg > 1e-9) {
    r->warnings.push_back(
        {WarningCode::kRotationDropped,
         "the accelerometer's cross-axis terms are not in this form (" +
             std::string(ToString(o.format)) +
             " takes a scale per axis): a tilt error of up to " +
             Num(r->accel_dropped_tilt_deg) + " deg"});
  }
}

}  // namespace magcal::internal
