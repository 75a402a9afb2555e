// A sensor mounted 1.5 deg off on the turntable fixture. Its calibration
// B = M (b - o) with and without that rotation gives the same |B| for every
// reading, so no norm constraint (eq 2) can see it (docs/MATH.md section 4). The
// known turntable angles can: the known-angle fit recovers it.
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>

#include "magcal/simulator.h"
#include "magcal/turntable_fit.h"
#include "magcal/units.h"

int main() {
  using namespace magcal;
  // An orthogonal sensor with gain errors, turned 1.5 deg about a skew axis
  // on the fixture: b = S R^T B + o, so M = W^-1 = R S^-1.
  const Eigen::Vector3d axis = Eigen::Vector3d(0.2, -0.5, 0.84).normalized();
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(1.5 * kDegToRad, axis).toRotationMatrix();
  SimulatorOptions sim;
  sim.sensor.w =
      Eigen::Vector3d(1.043, 0.968, 1.012).asDiagonal() * r.transpose();
  sim.sensor.offset << 2.31, -0.87, 1.54;
  sim.sensor.noise.setConstant(0.406);  // MicroMag-like, per sample (uT)
  sim.field.axis_azimuth_deg = 45.0;
  const Dataset data = SimulateTurntable(sim);  // 3 x 360 steps of 100

  // What eq 2 sees: the calibrated norm with and without the rotation.
  const Eigen::Matrix3d m = sim.sensor.w.inverse();
  const Eigen::Matrix3d m_unrotated = r.transpose() * m;  // = S^-1
  double worst = 0.0;
  for (const Step& s : data.steps) {
    const Eigen::Vector3d b = s.mean - sim.sensor.offset;
    worst =
        std::max(worst, std::abs((m * b).norm() - (m_unrotated * b).norm()));
  }
  std::printf(
      "norm with and without the 1.5 deg rotation differ by at most %.2g uT\n",
      worst);

  TurntableFitOptions options;
  options.field_magnitude = sim.field.magnitude;
  const TurntableFitResult fit = FitTurntable(data, options);
  std::printf("%s\n", fit.summary.BriefReport().c_str());
  if (!fit.summary.IsSolutionUsable()) return 1;

  const Eigen::Vector3d truth = RotationVectorDeg(r);
  std::printf("misalignment (rotation vector, deg)\n");
  std::printf("  true    %8.4f %8.4f %8.4f   |.| = %.4f\n", truth(0), truth(1),
              truth(2), truth.norm());
  const Eigen::Vector3d& est = fit.misalignment_deg;
  const Eigen::Vector3d& sd = fit.uncertainty.misalignment_std_deg;
  std::printf("  fitted  %8.4f %8.4f %8.4f   |.| = %.4f\n", est(0), est(1),
              est(2), est.norm());
  std::printf("  +-      %8.4f %8.4f %8.4f   (1 sigma, ceres::Covariance)\n",
              sd(0), sd(1), sd(2));
  std::printf("offset  %.4f %.4f %.4f uT (true 2.31 -0.87 1.54) +- %.2g\n",
              fit.offset(0), fit.offset(1), fit.offset(2),
              fit.uncertainty.offset_std.maxCoeff());
  // A smoke test: the recovered rotation within 5 sigma of the truth.
  for (int j = 0; j < 3; ++j) {
    if (std::abs(est(j) - truth(j)) > 5 * sd(j)) return 1;
  }
  return 0;
}
