// Tests of the calibration B = M (b - o) and its gauge-free parameters.
#include "magcal/calibration.h"

#include <cmath>

#include <gtest/gtest.h>

#include "magcal/units.h"
#include "test_util.h"

namespace magcal {
namespace {

using testing::EigenNear;

TEST(Calibration, ApplyAndBiasAreConsistentWithEq1) {
  Calibration c;
  c.matrix << 0.93, 0.021, -0.013, 0.0, 1.061, 0.017, 0.0, 0.0, 0.897;
  c.offset << 3.7, -1.3, 0.45;
  const Eigen::Vector3d b(12.3, -7.9, 40.2);
  // eq 1: B = M b + b0 with b0 = -M o.
  EXPECT_TRUE(EigenNear(c.Apply(b), c.matrix * b + c.Bias(), 1e-14));
}

TEST(Calibration, GaugeFreeQuantitiesFromTheGramMatrix) {
  const SensorModel s = testing::NonDiagonalSensor();
  const GaugeFreeParameters g = GaugeFreeFromSensor(s.w, s.offset);
  const Eigen::Matrix3d gram = s.w * s.w.transpose();
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(g.sensitivity(j), std::sqrt(gram(j, j)), 1e-15);
  // gamma_xy = 90 deg - acos(G_xy / (s_x s_y))
  const double expected_xy =
      kPi / 2 - std::acos(gram(0, 1) / (g.sensitivity(0) * g.sensitivity(1)));
  EXPECT_NEAR(g.nonorthogonality_rad(0), expected_xy, 1e-15);
}

TEST(Calibration, GaugesPreserveTheNorm) {
  Eigen::Matrix3d m;
  m << 0.93, 0.041, -0.023, -0.012, 1.061, 0.017, 0.031, -0.008, 0.897;
  const Eigen::Matrix3d r = ToGauge(m, Gauge::kUpperTriangular);
  const Eigen::Matrix3d p = ToGauge(m, Gauge::kSymmetric);
  EXPECT_NEAR(r(1, 0), 0.0, 0.0);
  EXPECT_NEAR(r(2, 0), 0.0, 0.0);
  EXPECT_NEAR(r(2, 1), 0.0, 0.0);
  EXPECT_TRUE(EigenNear(p, p.transpose(), 1e-15));
  EXPECT_TRUE(EigenNear(r.transpose() * r, m.transpose() * m, 1e-13));
  EXPECT_TRUE(EigenNear(p.transpose() * p, m.transpose() * m, 1e-13));
  // Gauge-free quantities agree across gauges.
  Calibration a{m, Eigen::Vector3d(1, 2, 3)}, b{r, Eigen::Vector3d(1, 2, 3)};
  EXPECT_TRUE(EigenNear(GaugeFree(a).sensitivity, GaugeFree(b).sensitivity, 1e-13));
  EXPECT_TRUE(EigenNear(GaugeFree(a).nonorthogonality_rad,
                        GaugeFree(b).nonorthogonality_rad, 1e-13));
}

}  // namespace
}  // namespace magcal
