// Tests of the turntable and free-rotation simulator.
#include "magcal/simulator.h"

#include <cmath>

#include <Eigen/Dense>

#include <gtest/gtest.h>

#include "magcal/units.h"
#include "test_util.h"

namespace magcal {
namespace {

using testing::EigenNear;

TEST(Simulator, MountsAreCyclicProperRotations) {
  for (Sweep k : kAllSweeps) {
    const Eigen::Matrix3d c = MountMatrix(k);
    EXPECT_TRUE(EigenNear(c * c.transpose(), Eigen::Matrix3d::Identity(), 0));
    EXPECT_DOUBLE_EQ(c.determinant(), 1.0);
    // The sweep's own axis lies along the table axis t1.
    EXPECT_EQ(c(SweepIndex(k), 0), 1.0);
  }
}

// The table of docs/MATH.md section 2.2, every entry: sweep x puts sensor
// x, y, z along t1, t2, t3; sweep y puts y, z, x; sweep z puts z, x, y.
// C_k[sensor axis, table axis] = 1, so B(0) = C_k f; an anticyclic mount
// (y and z swapped) is a reflection the determinant test above would also
// catch, a different cyclic one (x's mount for y) only this test.
TEST(Simulator, MountsFollowTheCyclicOrderOfEverySweep) {
  const struct {
    Sweep sweep;
    int along[3];  // the sensor axis along t1, t2, t3
    int p, q;      // the turning channels
  } table[] = {{Sweep::kX, {0, 1, 2}, 1, 2},
               {Sweep::kY, {1, 2, 0}, 2, 0},
               {Sweep::kZ, {2, 0, 1}, 0, 1}};
  for (const auto& row : table) {
    Eigen::Matrix3d want = Eigen::Matrix3d::Zero();
    for (int t = 0; t < 3; ++t) want(row.along[t], t) = 1.0;
    EXPECT_EQ(MountMatrix(row.sweep), want) << ToString(row.sweep);
    int p = -1, q = -1;
    TurningAxes(row.sweep, &p, &q);
    EXPECT_EQ(p, row.p) << ToString(row.sweep);
    EXPECT_EQ(q, row.q) << ToString(row.sweep);
    // The field as the simulator gives it at theta = 0: f along t1, t2, t3
    // lands on the sensor axes of the table.
    FieldModel f;
    f.axis_azimuth_deg = 37.0;
    const Eigen::Vector3d b = FieldInSensor(f, row.sweep, 0.0);
    for (int t = 0; t < 3; ++t) {
      EXPECT_NEAR(b(row.along[t]), f.InTable()(t), 1e-12) << ToString(row.sweep);
    }
  }
}

TEST(Simulator, FieldTurnsByMinusThetaAboutTheSweepAxis) {
  FieldModel f;
  f.axis_azimuth_deg = 37.0;  // some axial field
  for (Sweep k : kAllSweeps) {
    const int a = SweepIndex(k);
    const Eigen::Vector3d b0 = FieldInSensor(f, k, 0.0);
    const Eigen::Vector3d b = FieldInSensor(f, k, 30.0);
    EXPECT_NEAR(b.norm(), f.magnitude, 1e-12);
    EXPECT_NEAR(b(a), f.InTable()(0), 1e-12);  // the axial part stays
    // The sensor turned +30 deg about axis a: the field turned -30 deg, so
    // (b0 x b) along a is -sin(30 deg) |b_perp|^2.
    const double perp2 = f.magnitude * f.magnitude - b0(a) * b0(a);
    EXPECT_NEAR(b0.cross(b)(a), -0.5 * perp2, 1e-10);
  }
}

TEST(Simulator, FieldGeometry) {
  FieldModel f;
  f.magnitude = 48.5;
  f.inclination_deg = 64.0;
  f.axis_azimuth_deg = 0.0;  // north-south: the horizontal field is axial
  const Eigen::Vector3d t = f.InTable();
  EXPECT_NEAR(t(0), 48.5 * std::cos(64.0 * kDegToRad), 1e-12);
  EXPECT_NEAR(t(1), 0.0, 1e-12);
  EXPECT_NEAR(t(2), 48.5 * std::sin(64.0 * kDegToRad), 1e-12);
}

TEST(Simulator, StepsAverageNoisySamples) {
  SimulatorOptions sim;
  sim.sensor = testing::NonDiagonalSensor();
  sim.sensor.noise = Eigen::Vector3d(0.3, 0.2, 0.1);
  sim.samples_per_step = 50;
  sim.sweeps = "y";
  sim.keep_samples = true;
  sim.seed = 5;
  const Dataset d = SimulateTurntable(sim);
  ASSERT_EQ(d.steps.size(), 360u);
  ASSERT_EQ(d.samples.size(), 360u * 50u);
  // Pooled within-step variance: 360 * 49 degrees of freedom, so the
  // relative standard error of the pooled sigma is 1 / sqrt(2 * 17640) = 0.53 %.
  Eigen::Vector3d var = Eigen::Vector3d::Zero();
  for (const Step& s : d.steps) var += s.stddev.cwiseAbs2();
  const Eigen::Vector3d pooled = (var / 360.0).cwiseSqrt();
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(pooled(j) / sim.sensor.noise(j), 1.0, 4 * 0.0053);
  }
  // Step means sit on the noise-free reading within 4 standard errors.
  const Eigen::Vector3d clean = sim.sensor.Reading(FieldInSensor(sim.field, Sweep::kY, 17.0));
  const Step& s17 = d.steps[17];
  EXPECT_EQ(s17.angle_deg, 17.0);
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(s17.mean(j), clean(j), 4 * sim.sensor.noise(j) / std::sqrt(50.0));
  }
}

TEST(Simulator, NonlinearityPerChannel) {
  SensorModel s;
  s.k2 = Eigen::Vector3d(1e-4, 0, 0);
  s.k3 = Eigen::Vector3d(0, 2e-5, 0);
  s.offset = Eigen::Vector3d(1, 2, 3);
  const Eigen::Vector3d b = s.Reading(Eigen::Vector3d(10, 20, 30));
  EXPECT_NEAR(b(0), 10 + 1e-4 * 100 + 1, 1e-12);
  EXPECT_NEAR(b(1), 20 + 2e-5 * 8000 + 2, 1e-12);
  EXPECT_NEAR(b(2), 33, 1e-12);
}

TEST(Simulator, FreeRotationLiesOnTheEllipsoid) {
  const SensorModel s = testing::NonDiagonalSensor();
  const Dataset d = SimulateFreeRotation(s, 48.5, 500, 11);
  ASSERT_EQ(d.samples.size(), 500u);
  const Eigen::Matrix3d m = s.w.inverse();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Sample& x : d.samples) {
    EXPECT_NEAR((m * (x.b - s.offset)).norm(), 48.5, 1e-10);
    mean += m * (x.b - s.offset) / 500.0;
  }
  // Uniform directions: the mean field is near zero, within 4 sigma of
  // F / sqrt(3 * 500) per axis.
  EXPECT_LT(mean.norm(), 4 * 48.5 / std::sqrt(1500.0) * std::sqrt(3.0));
}

TEST(Simulator, RejectsBadOptions) {
  SimulatorOptions sim;
  sim.step_deg = 0;
  EXPECT_THROW(SimulateTurntable(sim), std::invalid_argument);
  sim.step_deg = 1;
  sim.sweeps = "xq";
  EXPECT_THROW(SimulateTurntable(sim), std::invalid_argument);
}

}  // namespace
}  // namespace magcal
