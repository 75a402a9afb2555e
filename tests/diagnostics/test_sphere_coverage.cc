// The coverage of the sphere of field directions and its hints
// (sphere_coverage.h), on directions whose distribution is known exactly.
#include "magcal/sphere_coverage.h"

#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "magcal/units.h"

namespace magcal {
namespace {

// A sensor that is not round (raw = W B + b0) and its true calibration.
Eigen::Matrix3d SensorW() {
  Eigen::Matrix3d w;
  w << 1.037, 0.021, -0.013,  //
      0.0, 0.962, 0.028,       //
      0.0, 0.0, 1.011;
  return w;
}
const Eigen::Vector3d kB0(0.137, -0.061, 0.093);
Calibration Truth() { return Calibration{SensorW().inverse(), kB0}; }
Eigen::Vector3d Raw(const Eigen::Vector3d& u) { return SensorW() * u + kB0; }

// n directions spread evenly over the part of the sphere with z in
// [z_min, 1]: the Fibonacci lattice (equal-area strata in z, golden-angle
// longitudes), so the sample moments converge as 1/n, not 1/sqrt(n).
std::vector<Eigen::Vector3d> Fibonacci(int n, double z_min) {
  std::vector<Eigen::Vector3d> out;
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = z_min + (1.0 - z_min) * (i + 0.5) / n;
    const double r = std::sqrt(1.0 - z * z);
    out.push_back(Raw(Eigen::Vector3d(r * std::cos(golden * i), r * std::sin(golden * i), z)));
  }
  return out;
}

TEST(SphereCoverage, FullSphereHasNoHints) {
  const SphereCoverage c = AnalyzeSphereCoverage(Fibonacci(4000, -1.0), Truth());
  ASSERT_TRUE(c.analyzed);
  EXPECT_EQ(c.samples, 4000);
  // 4000 points on 128 equal cells: about 31 each, none empty.
  EXPECT_DOUBLE_EQ(c.cell_fraction, 1.0);
  // Uniform on the sphere: mean 0, covariance I/3 (errors O(1/n)).
  EXPECT_LT(c.mean_resultant, 1e-2);
  EXPECT_NEAR(c.plane_spread, 1.0 / 3.0, 1e-2);
  // A 45 deg cap is (1 - cos 45 deg) / 2 = 14.64 % of the sphere.
  for (int a = 0; a < 6; ++a) EXPECT_NEAR(c.axis_fraction[a], 0.1464, 5e-3) << a;
  EXPECT_TRUE(c.hints.empty()) << c.Summary();
}

TEST(SphereCoverage, OneSidedCoverageNamesTheMissingAxis) {
  // Directions with z >= 0.2 only (the sensor never turned far over): the
  // mean of z uniform on [0.2, 1] is 0.6, and x, y average to 0, so the
  // mean resultant is 0.6. The -z cap (z <= -0.707) is empty.
  const SphereCoverage c = AnalyzeSphereCoverage(Fibonacci(4000, 0.2), Truth());
  ASSERT_TRUE(c.analyzed);
  EXPECT_NEAR(c.mean_resultant, 0.6, 2e-3);
  EXPECT_NEAR(c.mean_direction.z(), 1.0, 1e-4);
  EXPECT_EQ(c.axis_fraction[5], 0.0);
  // The bands are 0.25 high; the four with u_z < 0 are empty and the four
  // above hold samples (the band [0, 0.25) those with z >= 0.2): half the
  // cells.
  EXPECT_DOUBLE_EQ(c.cell_fraction, 0.5);
  ASSERT_EQ(c.hints.size(), 1u) << c.Summary();
  EXPECT_NE(c.hints[0].find("sensor's -z axis"), std::string::npos) << c.hints[0];
}

TEST(SphereCoverage, OneRotationAxisIsNamed) {
  // Turned about z only, with the field 60 deg from z: the directions are
  // the circle z = cos 60 deg = 0.5, a plane with normal z (spread 0); the
  // +z cap (z >= 0.707) and the -z cap are empty.
  std::vector<Eigen::Vector3d> ring;
  const double s = std::sin(60.0 * kDegToRad), z = std::cos(60.0 * kDegToRad);
  for (int i = 0; i < 720; ++i) {
    const double phi = 2.0 * kPi * i / 720.0;
    ring.push_back(Raw(Eigen::Vector3d(s * std::cos(phi), s * std::sin(phi), z)));
  }
  const SphereCoverage c = AnalyzeSphereCoverage(ring, Truth());
  ASSERT_TRUE(c.analyzed);
  EXPECT_LT(c.plane_spread, 1e-12);
  EXPECT_NEAR(std::abs(c.plane_normal.z()), 1.0, 1e-9);
  EXPECT_NEAR(c.mean_resultant, 0.5, 1e-9);
  ASSERT_EQ(c.hints.size(), 2u) << c.Summary();  // the axes, the plane
  EXPECT_NE(c.hints[0].find("+z and -z axes"), std::string::npos) << c.hints[0];
  EXPECT_NE(c.Summary().find("turned about its z axis only"), std::string::npos) << c.Summary();
}

TEST(SphereCoverage, NoSamplesIsNotAnalyzed) {
  EXPECT_FALSE(AnalyzeSphereCoverage({}, Truth()).analyzed);
  Calibration singular{Eigen::Matrix3d::Zero(), Eigen::Vector3d::Zero()};
  EXPECT_FALSE(AnalyzeSphereCoverage(Fibonacci(100, -1.0), singular).analyzed);
}

}  // namespace
}  // namespace magcal
