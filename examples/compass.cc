// A compass, not only a sphere: calibrate a magnetometer together with its
// accelerometer from static poses (magcal/imu_fit.h), recover the rotation
// between the two sensors that no norm fit can see, and read a heading.
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "magcal/imu_fit.h"
#include "magcal/units.h"

int main() {
  // The truth: an accelerometer (upper triangular, its axes the body's), a
  // magnetometer with soft iron, both with offsets, turned 2 deg against
  // each other about a non-principal axis.
  Eigen::Matrix3d wa, wm0;
  wa << 1.0213, 0.0127, -0.0084, 0.0, 0.9871, 0.0153, 0.0, 0.0, 1.0042;
  wm0 << 1.037, 0.021, -0.013, 0.0, 0.962, 0.028, 0.0, 0.0, 1.011;
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(2.0 * magcal::kDegToRad,
                        Eigen::Vector3d(0.36, -0.48, 0.8).normalized())
          .toRotationMatrix();
  const Eigen::Matrix3d wm = wm0 * turn.transpose();
  const Eigen::Vector3d oa(0.0213, -0.0137, 0.0311), om(31.7, -18.2, 45.3);
  const double field_ut = 48.5, dip = 66.6 * magcal::kDegToRad;
  const Eigen::Vector3d up(0.0, 0.0, 1.0);  // g units
  const Eigen::Vector3d m(field_ut * std::cos(dip), 0.0,
                          -field_ut * std::sin(dip));  // x north, z up

  // 24 static poses spread over the sphere: 1 mg and 0.05 uT of noise.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> z(0.0, 1.0);
  std::vector<magcal::ImuPose> poses;
  for (int i = 0; i < 24; ++i) {
    const Eigen::Matrix3d r = Eigen::Quaterniond(z(rng), z(rng), z(rng), z(rng))
                                  .normalized()
                                  .toRotationMatrix();  // world to body
    magcal::ImuPose p;
    p.a = wa * (r * up) + oa + 0.001 * Eigen::Vector3d(z(rng), z(rng), z(rng));
    p.b = wm * (r * m) + om + 0.05 * Eigen::Vector3d(z(rng), z(rng), z(rng));
    poses.push_back(p);
  }

  magcal::ImuFitOptions options;
  options.field_magnitude = field_ut;
  options.gravity = 1.0;  // readings in g
  const magcal::ImuFitResult fit = magcal::FitImu(poses, options);
  if (!fit.IsSolutionUsable()) {
    std::printf("no calibration (%s): %s\n", magcal::ToString(fit.status),
                fit.message.c_str());
    return 1;
  }
  std::printf(
      "rotation of the magnetometer to the accelerometer: %.3f deg "
      "(true 2.000)\n",
      fit.alignment_angle_deg);
  const Eigen::Vector3d truth = magcal::RotationVectorDeg(turn);
  bool within = true;
  for (int j = 0; j < 3; ++j) {
    std::printf("  rotation vector %c: %7.4f +- %.4f deg (true %7.4f)\n",
                "xyz"[j], fit.alignment_deg(j), fit.alignment_std_deg(j),
                truth(j));
    within = within && std::abs(fit.alignment_deg(j) - truth(j)) <
                           4.0 * fit.alignment_std_deg(j);
  }
  std::printf("dip %.3f +- %.3f deg (true 66.600)\n", fit.dip_deg,
              fit.dip_std_deg);
  std::printf(
      "predicted heading error of a level vehicle (1 sigma): RMS "
      "%.3f deg, largest %.3f deg\n",
      fit.heading_error_rms_deg, fit.heading_error_max_deg);

  // A level vehicle heading 120 deg east of north: its readings, and the
  // heading the two calibrations compute from them.
  const double psi = 120.0 * magcal::kDegToRad;
  const Eigen::Matrix3d level =
      Eigen::AngleAxisd(-psi, Eigen::Vector3d::UnitZ())
          .toRotationMatrix()
          .transpose();  // world to body: body x at heading psi
  const Eigen::Vector3d a = wa * (level * up) + oa, b = wm * (level * m) + om;
  const double heading =
      magcal::HeadingDeg(fit.accelerometer, fit.magnetometer, a, b);
  std::printf("heading of a vehicle at 120 deg: %.3f deg\n", heading);
  // Within 4 standard errors: 2.5e-4 by chance alone.
  return within && std::abs(heading - 120.0) < 4.0 * fit.heading_error_max_deg
             ? 0
             : 1;
}
