// The joint magnetometer-accelerometer fit (magcal/imu_fit.h): exact
// recovery of both sensors, their rotation, the dip and the attitudes from
// noise-free poses; standard errors that match the scatter over seeds; and
// named statuses for the designs that do not determine it.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "imu_test_util.h"
#include "magcal/crlb.h"
#include "magcal/imu_fit.h"
#include "magcal/units.h"
#include "test_util.h"

namespace magcal {
namespace {

using testing::EigenNear;

using Truth = testing::ImuTestTruth;
using testing::SapLike;

std::vector<ImuPose> Poses(const Truth& t, int n, double sigma_a,
                           double sigma_m, std::uint64_t seed,
                           std::vector<Eigen::Matrix3d>* attitudes = nullptr) {
  return testing::ImuPoses(t, n, sigma_a, sigma_m, seed, attitudes);
}

ImuFitOptions Options(const Truth& t) {
  ImuFitOptions o;
  o.field_magnitude = t.field;
  o.gravity = t.gravity;
  return o;
}

TEST(ImuFit, NoiseFreePosesGiveBothSensorsTheirRotationAndTheDip) {
  const Truth t = SapLike();
  std::vector<Eigen::Matrix3d> attitudes;
  const std::vector<ImuPose> poses = Poses(t, 24, 0.0, 0.0, 7, &attitudes);
  const ImuFitResult r = FitImu(poses, Options(t));
  ASSERT_TRUE(r.IsSolutionUsable()) << ToString(r.status) << ": " << r.message;
  EXPECT_TRUE(EigenNear(r.accelerometer.matrix, t.wa.inverse(), 1e-9));
  EXPECT_TRUE(EigenNear(r.accelerometer.offset, t.oa, 1e-9));
  EXPECT_TRUE(EigenNear(r.magnetometer.matrix, t.Wm().inverse(), 1e-9));
  EXPECT_TRUE(EigenNear(r.magnetometer.offset, t.om, 1e-9));
  EXPECT_TRUE(EigenNear(r.alignment, t.rotation, 1e-9));
  EXPECT_NEAR(r.alignment_angle_deg, 2.0, 1e-9);
  EXPECT_NEAR(r.dip_deg, t.dip_deg, 1e-9);
  ASSERT_EQ(r.attitudes.size(), attitudes.size());
  for (std::size_t i = 0; i < attitudes.size(); ++i) {
    EXPECT_TRUE(EigenNear(r.attitudes[i], attitudes[i], 1e-9)) << i;
  }
  // In the body frame the calibrated field and gravity keep the dip in every
  // pose: sin(dip) = -(up . B) / (|up| |B|).
  for (const ImuPose& p : poses) {
    const Eigen::Vector3d up = r.accelerometer.Apply(p.a),
                          b = r.magnetometer.Apply(p.b);
    EXPECT_NEAR(std::asin(-up.dot(b) / (up.norm() * b.norm())) * kRadToDeg,
                t.dip_deg, 1e-9);
  }
}

TEST(ImuFit, StandardErrorsMatchTheScatterOverSeeds) {
  // SAP-like noise, 24 poses: each seed's errors of the rotation vector's
  // three components and of the dip over their standard errors are about
  // N(0, 1) (t with 3N - 22 = 50 degrees of freedom where the noise is
  // estimated: RMS 1.02). Over 100 seeds, 400 such ratios: their RMS has a
  // sampling error of 1 / sqrt(800) = 3.5 %, so [0.85, 1.2] is over 4 of it
  // either side; beyond 3 lie 0.27 % of N(0, 1), about 1 of 400, and more
  // than 8 would be a 1e-4 chance.
  const Truth t = SapLike();
  const Eigen::Vector3d truth_deg = RotationVectorDeg(t.rotation);
  double sum = 0.0, angle_sum = 0.0;
  int count = 0, beyond3 = 0;
  for (std::uint64_t seed = 1; seed <= 100; ++seed) {
    const ImuFitResult r =
        FitImu(Poses(t, 24, 0.001, 0.05, 1000 + seed), Options(t));
    ASSERT_TRUE(r.IsSolutionUsable()) << seed << ": " << r.message;
    const double za =
        (r.alignment_angle_deg - truth_deg.norm()) / r.alignment_angle_std_deg;
    angle_sum += za * za;
    for (int j = 0; j < 4; ++j) {
      const double z =
          j < 3 ? (r.alignment_deg(j) - truth_deg(j)) / r.alignment_std_deg(j)
                : (r.dip_deg - t.dip_deg) / r.dip_std_deg;
      sum += z * z;
      ++count;
      beyond3 += std::abs(z) > 3.0;
    }
  }
  const double rms = std::sqrt(sum / count);
  std::printf(
      "imu fit: RMS of error / standard error %.3f over %d, %d beyond 3\n", rms,
      count, beyond3);
  EXPECT_GT(rms, 0.85);
  EXPECT_LT(rms, 1.2);
  EXPECT_LE(beyond3, 8);
  // The rotation angle's own: 100 ratios, the RMS's sampling error
  // 1 / sqrt(200) = 7 %: [0.75, 1.25] is over 3 of it.
  const double angle_rms = std::sqrt(angle_sum / 100.0);
  std::printf("imu fit: the angle's RMS error / standard error %.3f\n",
              angle_rms);
  EXPECT_GT(angle_rms, 0.75);
  EXPECT_LT(angle_rms, 1.25);
}

// A level vehicle's readings at heading psi (deg east of north): its x axis
// at (cos psi, -sin psi, 0) in the world (x north, y west, z up).
void LevelReadings(const Truth& t, double psi_deg, Eigen::Vector3d* a,
                   Eigen::Vector3d* b) {
  const double psi = psi_deg * kDegToRad, dip = t.dip_deg * kDegToRad;
  Eigen::Matrix3d axes;
  axes.col(0) = Eigen::Vector3d(std::cos(psi), -std::sin(psi), 0.0);
  axes.col(2) = Eigen::Vector3d::UnitZ();
  axes.col(1) = axes.col(2).cross(axes.col(0));
  const Eigen::Matrix3d r = axes.transpose();  // world to body
  *a = t.wa * (r * Eigen::Vector3d(0.0, 0.0, t.gravity)) + t.oa;
  *b = t.Wm() * (r * (t.field *
                      Eigen::Vector3d(std::cos(dip), 0.0, -std::sin(dip)))) +
       t.om;
}

TEST(ImuFit, HeadingIsExactNoiseFreeAndItsPredictedErrorMatchesTheScatter) {
  const Truth t = SapLike();
  const ImuFitResult exact = FitImu(Poses(t, 24, 0.0, 0.0, 7), Options(t));
  ASSERT_TRUE(exact.IsSolutionUsable()) << exact.message;
  for (double psi : {0.0, 37.3, 161.9, 270.0, 333.3}) {
    Eigen::Vector3d a, b;
    LevelReadings(t, psi, &a, &b);
    EXPECT_NEAR(HeadingDeg(exact.accelerometer, exact.magnetometer, a, b), psi,
                1e-9);
  }
  // With noise, the heading error of each seed's calibration over headings
  // 0, 5, ..., 355 against the error its covariance predicts: over 100
  // seeds the two RMS agree within 20 % (issue 30's target; the RMS over
  // seeds has a sampling error of about 1 / sqrt(2 * 100) = 7 % per
  // heading, less over the 72 headings).
  double actual = 0.0, predicted = 0.0;
  int n = 0;
  for (std::uint64_t seed = 1; seed <= 100; ++seed) {
    const ImuFitResult r =
        FitImu(Poses(t, 24, 0.001, 0.05, 5000 + seed), Options(t));
    ASSERT_TRUE(r.IsSolutionUsable()) << seed << ": " << r.message;
    predicted += r.heading_error_rms_deg * r.heading_error_rms_deg;
    EXPECT_GE(r.heading_error_max_deg, r.heading_error_rms_deg);
    for (int psi = 0; psi < 360; psi += 5) {
      Eigen::Vector3d a, b;
      LevelReadings(t, psi, &a, &b);
      double e = HeadingDeg(r.accelerometer, r.magnetometer, a, b) - psi;
      e -= 360.0 * std::round(e / 360.0);
      actual += e * e;
      ++n;
    }
  }
  const double rms_actual = std::sqrt(actual / n),
               rms_predicted = std::sqrt(predicted / 100.0);
  std::printf("imu fit: heading error RMS %.4f deg, predicted %.4f deg\n",
              rms_actual, rms_predicted);
  EXPECT_NEAR(rms_actual / rms_predicted, 1.0, 0.2);
}

TEST(ImuFit, ThePredictedAzimuthErrorAtEachPoseMatchesTheScatter) {
  // One design (24 attitudes, seed 9), 100 noise seeds: at each pose, the
  // error of the azimuth of the body axis (0.3, 0.8, -0.52) computed by
  // each seed's calibrations from the pose's noise-free readings, against
  // the error each fit predicts there. Pooled over the poses whose axis is
  // not near the vertical (the azimuth is not defined there), the mean
  // squared error over the mean predicted variance: 1 within the sampling
  // error of 100 seeds (sqrt(2 / 100) = 14 % per pose, the poses'
  // correlated within a seed: 0.3 is over 2 of it).
  const Truth t = SapLike();
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, 0.8, -0.52).normalized();
  std::vector<Eigen::Matrix3d> attitudes;
  const std::vector<ImuPose> exact = Poses(t, 24, 0.0, 0.0, 9, &attitudes);
  std::vector<double> truth_az(24);
  std::vector<bool> level(24);
  const ImuFitResult e = FitImu(exact, Options(t));
  ASSERT_TRUE(e.IsSolutionUsable());
  for (int i = 0; i < 24; ++i) {
    truth_az[i] = AxisDirectionOf(e.accelerometer, e.magnetometer, exact[i].a,
                                  exact[i].b, axis)
                      .azimuth_deg;
    // The axis' world direction R^T axis within 60 deg of the horizontal.
    level[i] = std::abs((attitudes[i].transpose() * axis)(2)) < 0.87;
  }
  double actual = 0.0, predicted = 0.0;
  for (std::uint64_t seed = 1; seed <= 100; ++seed) {
    std::vector<ImuPose> noisy = exact;
    std::mt19937_64 rng(7000 + seed);
    std::normal_distribution<double> z(0.0, 1.0);
    for (ImuPose& p : noisy) {
      p.a += 0.001 * Eigen::Vector3d(z(rng), z(rng), z(rng));
      p.b += 0.05 * Eigen::Vector3d(z(rng), z(rng), z(rng));
    }
    ImuFitOptions o = Options(t);
    o.azimuth_axis = 2.0 * axis;  // any length
    const ImuFitResult r = FitImu(noisy, o);
    ASSERT_TRUE(r.IsSolutionUsable()) << seed << ": " << r.message;
    ASSERT_EQ(r.azimuth_error_per_pose_deg.size(), 24u);
    EXPECT_TRUE(EigenNear(r.azimuth_axis, axis, 1e-15));
    for (int i = 0; i < 24; ++i) {
      if (!level[i]) continue;
      double d = AxisDirectionOf(r.accelerometer, r.magnetometer, exact[i].a,
                                 exact[i].b, axis)
                     .azimuth_deg -
                 truth_az[i];
      d -= 360.0 * std::round(d / 360.0);
      actual += d * d;
      predicted +=
          r.azimuth_error_per_pose_deg[i] * r.azimuth_error_per_pose_deg[i];
    }
  }
  std::printf("imu fit: per-pose azimuth error MSE / predicted %.3f\n",
              actual / predicted);
  EXPECT_NEAR(actual / predicted, 1.0, 0.3);
  // Without an axis, the heading's (the body's x).
  EXPECT_TRUE(EigenNear(e.azimuth_axis, Eigen::Vector3d::UnitX(), 0.0));
}

TEST(ImuFit, ThePredictedAzimuthErrorOfAHeldLaserMatchesTheScatter) {
  // A survey's shots: 8 spread, then two rolls of 8 about a laser 2 deg off
  // +y, each roll pointing it at one target (held in the fit). At each shot
  // the fitted laser's azimuth from the shot's noise-free readings under
  // each seed's calibrations, less the true laser's under the truth's,
  // against the error the fit predicts there (the laser's own uncertainty
  // included). Pooled over 100 seeds and the shots whose laser lies within
  // 60 deg of the horizontal, the mean squared error over the mean
  // predicted variance, and the same over the rolls' shots alone: 1 within
  // 0.3 (sampling error about 14 % a shot, correlated within a seed).
  const Truth t = SapLike();
  const Eigen::Vector3d laser =
      (Eigen::AngleAxisd(2.0 * kDegToRad, Eigen::Vector3d(0.6, 0.0, 0.8)) *
       Eigen::Vector3d::UnitY())
          .normalized();
  std::vector<Eigen::Matrix3d> attitudes;
  Poses(t, 8, 0.0, 0.0, 31, &attitudes);
  const std::vector<std::vector<std::size_t>> groups =
      testing::AppendRolls(laser, &attitudes);
  std::vector<ImuPose> exact;
  for (const Eigen::Matrix3d& r : attitudes) {
    ImuPose p;
    p.a = t.Accel(r);
    p.b = t.Mag(r);
    exact.push_back(p);
  }
  Calibration acc, mag;
  acc.matrix = t.wa.inverse();
  acc.offset = t.oa;
  mag.matrix = t.Wm().inverse();
  mag.offset = t.om;
  std::vector<double> truth_az;
  std::vector<bool> level;
  for (std::size_t i = 0; i < exact.size(); ++i) {
    truth_az.push_back(
        AxisDirectionOf(acc, mag, exact[i].a, exact[i].b, laser).azimuth_deg);
    level.push_back(std::abs((attitudes[i].transpose() * laser)(2)) < 0.87);
  }
  ImuFitOptions o = Options(t);
  o.pointing_groups = groups;
  o.pointing_axis = Eigen::Vector3d::UnitY();
  double actual[2] = {0.0, 0.0}, predicted[2] = {0.0, 0.0};
  std::mt19937_64 rng(77);
  std::normal_distribution<double> z(0.0, 1.0);
  for (int seed = 0; seed < 100; ++seed) {
    std::vector<ImuPose> noisy = exact;
    for (ImuPose& p : noisy) {
      p.a += 0.001 * Eigen::Vector3d(z(rng), z(rng), z(rng));
      p.b += 0.05 * Eigen::Vector3d(z(rng), z(rng), z(rng));
    }
    const ImuFitResult r = FitImu(noisy, o);
    ASSERT_TRUE(r.IsSolutionUsable()) << seed << ": " << r.message;
    ASSERT_EQ(r.azimuth_error_per_pose_deg.size(), exact.size());
    for (std::size_t i = 0; i < exact.size(); ++i) {
      if (!level[i]) continue;
      double d = AxisDirectionOf(r.accelerometer, r.magnetometer, exact[i].a,
                                 exact[i].b, r.pointing_axis)
                     .azimuth_deg -
                 truth_az[i];
      d -= 360.0 * std::round(d / 360.0);
      const int rolled = i >= 8 ? 1 : 0;
      actual[rolled] += d * d;
      predicted[rolled] +=
          r.azimuth_error_per_pose_deg[i] * r.azimuth_error_per_pose_deg[i];
    }
  }
  std::printf(
      "imu fit: held laser's azimuth MSE / predicted: spread shots %.3f, "
      "rolls %.3f\n",
      actual[0] / predicted[0], actual[1] / predicted[1]);
  EXPECT_NEAR((actual[0] + actual[1]) / (predicted[0] + predicted[1]), 1.0,
              0.3);
  EXPECT_NEAR(actual[1] / predicted[1], 1.0, 0.3);
}

TEST(ImuFit, RotationAndDipRmseReachTheBound) {
  // One design (24 attitudes, seed 7), 100 noise seeds: the RMSE of the
  // rotation vector's components and of the dip over the Cramer-Rao bound
  // of the same design (crlb.h, ImuCramerRaoBound), pooled over the four.
  // Each RMSE over 100 seeds has a sampling error of 1 / sqrt(200) = 7 %,
  // the pooled one about half that: 1.1 (issue 30's target) is 3 of it
  // above an efficient estimator's 1.
  const Truth t = SapLike();
  std::vector<Eigen::Matrix3d> attitudes;
  Poses(t, 24, 0.0, 0.0, 7, &attitudes);
  const ImuTruth truth = testing::BoundTruth(t, attitudes);
  const ImuBound bound = ImuCramerRaoBound(truth, 0.001, 0.05);
  ASSERT_EQ(bound.status, CramerRaoStatus::kSuccess);
  const Eigen::Vector3d truth_deg = RotationVectorDeg(t.rotation);
  std::mt19937_64 rng(99);
  std::normal_distribution<double> z(0.0, 1.0);
  Eigen::Vector4d sq = Eigen::Vector4d::Zero();
  const double dip = t.dip_deg * kDegToRad;
  for (int seed = 0; seed < 100; ++seed) {
    std::vector<ImuPose> poses;
    for (const Eigen::Matrix3d& r : attitudes) {
      ImuPose p;
      p.a = t.wa * (r * Eigen::Vector3d(0.0, 0.0, t.gravity)) + t.oa +
            0.001 * Eigen::Vector3d(z(rng), z(rng), z(rng));
      p.b = t.Wm() * (r * (t.field * Eigen::Vector3d(std::cos(dip), 0.0,
                                                     -std::sin(dip)))) +
            t.om + 0.05 * Eigen::Vector3d(z(rng), z(rng), z(rng));
      poses.push_back(p);
    }
    const ImuFitResult r = FitImu(poses, Options(t));
    ASSERT_TRUE(r.IsSolutionUsable()) << seed << ": " << r.message;
    const Eigen::Vector3d e = r.alignment_deg - truth_deg;
    sq += Eigen::Vector4d(e(0) * e(0), e(1) * e(1), e(2) * e(2),
                          (r.dip_deg - t.dip_deg) * (r.dip_deg - t.dip_deg));
  }
  const Eigen::Vector4d b(bound.alignment_std_deg(0),
                          bound.alignment_std_deg(1),
                          bound.alignment_std_deg(2), bound.dip_std_deg);
  const Eigen::Vector4d ratio = (sq / 100.0).cwiseSqrt().cwiseQuotient(b);
  const double pooled = std::sqrt(ratio.squaredNorm() / 4.0);
  std::printf(
      "imu fit: RMSE over the bound %.3f %.3f %.3f (rotation), %.3f (dip), "
      "pooled %.3f; "
      "bound %.4f deg, heading %.4f deg RMS\n",
      ratio(0), ratio(1), ratio(2), ratio(3), pooled,
      bound.alignment_std_deg.norm(), bound.heading_error_rms_deg);
  EXPECT_LT(pooled, 1.1);
  EXPECT_GT(pooled, 0.85);
}

// A survey instrument's calibration shots: a laser 0.7 deg off the body's
// +Y, 8 poses spread over the sphere, then two groups of 8 pointing the
// laser at a target (azimuth 30 and 250 deg, inclination 10 and -25) while
// rolling 45 deg a shot about it; readings with white noise.
struct PointingDesign {
  Eigen::Vector3d laser;
  std::vector<Eigen::Matrix3d> attitudes;
  std::vector<std::vector<std::size_t>> groups;
  std::vector<ImuPose> poses;
  double targets[2][2] = {{30.0, 10.0}, {250.0, -25.0}};
};

PointingDesign Pointing(const Truth& t, double sigma_a, double sigma_m,
                        std::uint64_t seed) {
  PointingDesign s;
  s.laser =
      (Eigen::AngleAxisd(0.7 * kDegToRad, Eigen::Vector3d(0.6, 0.0, 0.8)) *
       Eigen::Vector3d::UnitY())
          .normalized();
  Poses(t, 8, 0.0, 0.0, 11, &s.attitudes);
  s.groups.resize(2);
  for (int g = 0; g < 2; ++g) {
    const double az = s.targets[g][0] * kDegToRad,
                 inc = s.targets[g][1] * kDegToRad;
    // World x north, y west, z up.
    const Eigen::Vector3d w(std::cos(inc) * std::cos(az),
                            -std::cos(inc) * std::sin(az), std::sin(inc));
    const Eigen::Matrix3d r0 =
        Eigen::Quaterniond::FromTwoVectors(w, s.laser).toRotationMatrix();
    for (int k = 0; k < 8; ++k) {
      s.groups[g].push_back(s.attitudes.size());
      s.attitudes.push_back(
          Eigen::AngleAxisd(0.25 * kPi * k + 0.1, s.laser).toRotationMatrix() *
          r0);
    }
  }
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> z(0.0, 1.0);
  const double dip = t.dip_deg * kDegToRad;
  for (const Eigen::Matrix3d& r : s.attitudes) {
    ImuPose p;
    p.a = t.wa * (r * Eigen::Vector3d(0.0, 0.0, t.gravity)) + t.oa +
          sigma_a * Eigen::Vector3d(z(rng), z(rng), z(rng));
    p.b = t.Wm() * (r * (t.field *
                         Eigen::Vector3d(std::cos(dip), 0.0, -std::sin(dip)))) +
          t.om + sigma_m * Eigen::Vector3d(z(rng), z(rng), z(rng));
    s.poses.push_back(p);
  }
  return s;
}

TEST(ImuFit, APointingAxisIsFoundFromRollsAndItsDirectionsAreTheTargets) {
  // Noise-free: the axis fitted afterwards from the free fit's attitudes is
  // the laser, and its azimuth and inclination at every rolled shot are the
  // target's (1e-9).
  const Truth t = SapLike();
  const PointingDesign s = Pointing(t, 0.0, 0.0, 1);
  const ImuFitResult r = FitImu(s.poses, Options(t));
  ASSERT_TRUE(r.IsSolutionUsable()) << r.message;
  const Eigen::Vector3d found =
      FitPointingAxis(r, s.groups, Eigen::Vector3d::UnitY());
  EXPECT_TRUE(EigenNear(found, s.laser, 1e-9));
  const std::vector<AxisDirection> d = AxisDirections(r, found);
  ASSERT_EQ(d.size(), s.poses.size());
  for (int g = 0; g < 2; ++g) {
    for (std::size_t i : s.groups[g]) {
      EXPECT_NEAR(d[i].azimuth_deg, s.targets[g][0], 1e-9) << i;
      EXPECT_NEAR(d[i].inclination_deg, s.targets[g][1], 1e-9) << i;
    }
  }
  EXPECT_THROW(FitPointingAxis(r, {{3}}, Eigen::Vector3d::UnitY()),
               std::invalid_argument);
}

TEST(ImuFit, PointingGroupsHoldEachTargetInTheFit) {
  // Noise-free, the groups in the fit: every parameter, the laser (0.7 deg
  // off +Y) and the two targets exact (1e-9), and each shot's own readings
  // point the laser at its target.
  const Truth t = SapLike();
  const PointingDesign s = Pointing(t, 0.0, 0.0, 1);
  ImuFitOptions o = Options(t);
  o.pointing_groups = s.groups;
  o.pointing_axis = Eigen::Vector3d::UnitY();
  const ImuFitResult r = FitImu(s.poses, o);
  ASSERT_TRUE(r.IsSolutionUsable()) << ToString(r.status) << ": " << r.message;
  EXPECT_TRUE(EigenNear(r.accelerometer.matrix, t.wa.inverse(), 1e-9));
  EXPECT_TRUE(EigenNear(r.magnetometer.matrix, t.Wm().inverse(), 1e-9));
  EXPECT_TRUE(EigenNear(r.magnetometer.offset, t.om, 1e-9));
  EXPECT_NEAR(r.dip_deg, t.dip_deg, 1e-9);
  EXPECT_TRUE(EigenNear(r.pointing_axis, s.laser, 1e-9));
  EXPECT_NEAR(r.pointing_axis_angle_deg, 0.7, 1e-9);
  ASSERT_EQ(r.targets.size(), 2u);
  for (int g = 0; g < 2; ++g) {
    EXPECT_NEAR(r.targets[g].azimuth_deg, s.targets[g][0], 1e-9);
    EXPECT_NEAR(r.targets[g].inclination_deg, s.targets[g][1], 1e-9);
    for (std::size_t i : s.groups[g]) {
      EXPECT_TRUE(EigenNear(r.attitudes[i], s.attitudes[i], 1e-9)) << i;
      const AxisDirection d =
          AxisDirectionOf(r.accelerometer, r.magnetometer, s.poses[i].a,
                          s.poses[i].b, r.pointing_axis);
      EXPECT_NEAR(d.azimuth_deg, s.targets[g][0], 1e-9) << i;
      EXPECT_NEAR(d.inclination_deg, s.targets[g][1], 1e-9) << i;
    }
  }
  // The targets come in the groups' order, whatever their poses' order.
  ImuFitOptions reversed = o;
  reversed.pointing_groups = {s.groups[1], s.groups[0]};
  const ImuFitResult rr = FitImu(s.poses, reversed);
  ASSERT_TRUE(rr.IsSolutionUsable()) << rr.message;
  ASSERT_EQ(rr.targets.size(), 2u);
  EXPECT_NEAR(rr.targets[0].azimuth_deg, s.targets[1][0], 1e-9);
  EXPECT_NEAR(rr.targets[1].azimuth_deg, s.targets[0][0], 1e-9);
  // A group whose poses do not roll leaves the axis undetermined: a status.
  PointingDesign still = s;
  for (std::size_t i : still.groups[0]) {
    still.poses[i] = still.poses[still.groups[0][0]];
  }
  still.groups.resize(1);
  o.pointing_groups = still.groups;
  const ImuFitResult u = FitImu(still.poses, o);
  EXPECT_EQ(u.status, ImuFitStatus::kUnobservable) << u.message;
  EXPECT_THAT(u.message, ::testing::HasSubstr("pointing axis tilt"));
  // Groups that name no pose, or one twice, are the caller's error.
  o.pointing_groups = {{0, 1}, {1, 2}};
  EXPECT_THROW(FitImu(s.poses, o), std::invalid_argument);
  o.pointing_groups = {{0, 40}};
  EXPECT_THROW(FitImu(s.poses, o), std::invalid_argument);
  o.pointing_groups = {{3}};
  EXPECT_THROW(FitImu(s.poses, o), std::invalid_argument);
  o.pointing_groups = s.groups;
  o.pointing_axis = Eigen::Vector3d::Zero();
  EXPECT_THROW(FitImu(s.poses, o), std::invalid_argument);
}

TEST(ImuFit, ThePointingAxisStandardErrorMatchesTheScatter) {
  // SAP-like noise (1 mg, 0.05 uT) over 60 seeds: the laser's error (its two
  // components across +Y's normal plane) over its standard error is
  // chi-square with 2 degrees of freedom, the error squared over
  // pointing_axis_std_deg^2 (the two variances summed) about 1 when they
  // are alike: mean 1 with the standard deviation 1/sqrt(60) = 0.13 of an
  // exponential's mean; 4 of them allowed.
  const Truth t = SapLike();
  double sum = 0.0;
  const int seeds = 60;
  for (int seed = 0; seed < seeds; ++seed) {
    const PointingDesign s = Pointing(t, 1e-3, 0.05, 100 + seed);
    ImuFitOptions o = Options(t);
    o.pointing_groups = s.groups;
    o.pointing_axis = Eigen::Vector3d::UnitY();
    o.accel_noise = 1e-3;
    o.mag_noise = 0.05;
    const ImuFitResult r = FitImu(s.poses, o);
    ASSERT_TRUE(r.IsSolutionUsable()) << seed << ": " << r.message;
    const double err =
        std::acos(std::min(1.0, r.pointing_axis.dot(s.laser))) * kRadToDeg;
    sum += err * err / (r.pointing_axis_std_deg * r.pointing_axis_std_deg);
  }
  const double mean = sum / seeds;
  std::printf("pointing axis: mean (error / std)^2 %.3f over %d seeds\n", mean,
              seeds);
  EXPECT_NEAR(mean, 1.0, 4.0 / std::sqrt(static_cast<double>(seeds)));
}

TEST(ImuFit, AMagnetometerMountedTurnedIsFoundWhateverTheTurn) {
  // The magnetometer's axes turned against the accelerometer's by a quarter
  // or half turn (a board mounted rotated) besides the 2 deg: the start's
  // dot-product alignment, begun at no rotation, still reaches the whole
  // rotation (for these three turns; no search over the cube's turns yet).
  for (const Eigen::Matrix3d& mount :
       {Eigen::Matrix3d(Eigen::AngleAxisd(0.5 * kPi, Eigen::Vector3d::UnitZ())),
        Eigen::Matrix3d(Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX())),
        Eigen::Matrix3d(
            Eigen::AngleAxisd(0.5 * kPi, Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(0.5 * kPi, Eigen::Vector3d::UnitX()))}) {
    Truth t = SapLike();
    t.rotation = t.rotation * mount;
    const ImuFitResult r = FitImu(Poses(t, 24, 0.0, 0.0, 7), Options(t));
    ASSERT_TRUE(r.IsSolutionUsable()) << r.message;
    EXPECT_TRUE(EigenNear(r.magnetometer.matrix, t.Wm().inverse(), 1e-9));
    EXPECT_TRUE(EigenNear(r.alignment, t.rotation, 1e-9));
    EXPECT_NEAR(r.dip_deg, t.dip_deg, 1e-9);
  }
}

TEST(ImuFit, TheNoiseIsEstimatedFromTheResiduals) {  // sigma_hat^2 = RSS / dof
                                                     // per sensor, dof its 3N
                                                     // rows less their
  // leverages (their sum over both sensors is 22 + 3N): with N = 60 about
  // 79 per sensor, so the relative sampling error of sigma_hat is about
  // 1 / sqrt(2 * 79) = 8 %: within 20 % of the truth (2.5 of it).
  const Truth t = SapLike();
  const ImuFitResult r = FitImu(Poses(t, 60, 0.001, 0.05, 77), Options(t));
  ASSERT_TRUE(r.IsSolutionUsable()) << r.message;
  std::printf(
      "imu fit: noise %.4g g, %.4g uT; alignment %.3f +- %.3f deg, dip %.3f +- "
      "%.3f deg\n",
      r.accel_noise, r.mag_noise, r.alignment_angle_deg,
      r.alignment_std_deg.norm(), r.dip_deg, r.dip_std_deg);
  EXPECT_NEAR(r.accel_noise / 0.001, 1.0, 0.2);
  EXPECT_NEAR(r.mag_noise / 0.05, 1.0, 0.2);
}

TEST(ImuFit, TooFewPosesAndPosesAboutOneAxisAreStatuses) {
  const Truth t = SapLike();
  const ImuFitResult few = FitImu(Poses(t, 9, 0.001, 0.05, 3), Options(t));
  EXPECT_EQ(few.status, ImuFitStatus::kTooFewPoses);
  EXPECT_FALSE(few.IsSolutionUsable());
  EXPECT_NE(few.message.find("9 poses; at least 10"), std::string::npos)
      << few.message;
  // Not usable: no calibration, attitudes or estimates, and the direction
  // functions refuse it.
  EXPECT_TRUE(few.magnetometer.matrix.isIdentity());
  EXPECT_TRUE(few.attitudes.empty());
  EXPECT_TRUE(std::isnan(few.dip_deg));
  EXPECT_THROW(AxisDirections(few, Eigen::Vector3d::UnitY()),
               std::invalid_argument);
  const ImuFitResult many = FitImu(Poses(t, 501, 0.001, 0.05, 3), Options(t));
  EXPECT_EQ(many.status, ImuFitStatus::kTooManyPoses);
  EXPECT_NE(many.message.find("at most 500"), std::string::npos)
      << many.message;

  // 24 poses turned about the body's z axis only: the readings lie on two
  // circles, which determine neither sensor.
  std::vector<ImuPose> one_axis;
  const double dip = t.dip_deg * kDegToRad;
  const Eigen::Matrix3d tilt =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()).toRotationMatrix();
  for (int i = 0; i < 24; ++i) {
    const Eigen::Matrix3d r =
        Eigen::AngleAxisd(0.26 * i, Eigen::Vector3d::UnitZ())
            .toRotationMatrix() *
        tilt;
    ImuPose p;
    p.a = t.wa * (r * Eigen::Vector3d(0.0, 0.0, t.gravity)) + t.oa;
    p.b = t.Wm() * (r * (t.field *
                         Eigen::Vector3d(std::cos(dip), 0.0, -std::sin(dip)))) +
          t.om;
    one_axis.push_back(p);
  }
  const ImuFitResult one = FitImu(one_axis, Options(t));
  EXPECT_FALSE(one.IsSolutionUsable());
  EXPECT_EQ(one.status, ImuFitStatus::kStartFailed) << one.message;
  EXPECT_NE(one.message.find("norm fit failed"), std::string::npos)
      << one.message;
}

TEST(ImuFit, AMagnetometerAxisReversedGivesANegativeDipAndSaysSo) {
  // One magnetometer axis reversed against the accelerometer's: the data fit
  // -W_m with the dip negated exactly as well (docs/MATH.md section 10.1),
  // so the fit cannot tell; it says so in a warning.
  Truth t = SapLike();
  t.wm0.row(2) = -t.wm0.row(2);
  const ImuFitResult r = FitImu(Poses(t, 24, 0.0, 0.0, 7), Options(t));
  ASSERT_TRUE(r.IsSolutionUsable()) << r.message;
  EXPECT_NEAR(r.dip_deg, -t.dip_deg, 1e-9);
  EXPECT_THAT(magcal::testing::Codes(r.warnings),
              ::testing::Contains(WarningCode::kNegativeDip));
  const ImuFitResult right =
      FitImu(Poses(SapLike(), 24, 0.0, 0.0, 7), Options(t));
  EXPECT_TRUE(right.warnings.empty());
}

TEST(ImuFit, TheBoundRefusesATruthItCannotUse) {
  ImuTruth truth;
  EXPECT_THROW(ImuCramerRaoBound(truth, 0.001, 0.05),
               std::invalid_argument);  // no attitudes
  truth.attitudes.assign(24, Eigen::Matrix3d::Identity());
  EXPECT_THROW(ImuCramerRaoBound(truth, 0.0, 0.05), std::invalid_argument);
  truth.accel_w(2, 0) = 0.01;
  EXPECT_THROW(ImuCramerRaoBound(truth, 0.001, 0.05), std::invalid_argument);
  truth.accel_w(2, 0) = 0.0;
  truth.weights.assign(23, 1.0);  // one a pose
  EXPECT_THROW(ImuCramerRaoBound(truth, 0.001, 0.05), std::invalid_argument);
  truth.weights.assign(24, 1.0);
  truth.weights[3] = -1.0;
  EXPECT_THROW(ImuCramerRaoBound(truth, 0.001, 0.05), std::invalid_argument);
}

TEST(ImuFit, TheBoundOfWeightedPosesIsThatOfRepeatedOnes) {
  // The information of a pose of weight k is k times its own: the bound
  // with weights equals that of the attitudes repeated (to the rounding of
  // the inverse, 1e-9 relative), and with every weight 4 it halves.
  const Truth t = SapLike();
  std::vector<Eigen::Matrix3d> attitudes;
  Poses(t, 12, 0.0, 0.0, 21, &attitudes);
  ImuTruth truth = testing::BoundTruth(t, {});
  ImuTruth repeated = truth;
  for (std::size_t i = 0; i < attitudes.size(); ++i) {
    const int k = 1 + static_cast<int>(i % 3);
    truth.attitudes.push_back(attitudes[i]);
    truth.weights.push_back(k);
    for (int c = 0; c < k; ++c) repeated.attitudes.push_back(attitudes[i]);
  }
  const ImuBound w = ImuCramerRaoBound(truth, 0.001, 0.05);
  const ImuBound r = ImuCramerRaoBound(repeated, 0.001, 0.05);
  ASSERT_EQ(w.status, CramerRaoStatus::kSuccess);
  ASSERT_EQ(r.status, CramerRaoStatus::kSuccess);
  EXPECT_NEAR(w.dip_std_deg / r.dip_std_deg, 1.0, 1e-9);
  EXPECT_TRUE(EigenNear(w.alignment_std_deg, r.alignment_std_deg, 1e-9));
  EXPECT_NEAR(w.heading_error_rms_deg / r.heading_error_rms_deg, 1.0, 1e-9);
  ImuTruth four = truth, one = truth;
  four.weights.assign(12, 4.0);
  one.weights.clear();
  EXPECT_NEAR(ImuCramerRaoBound(four, 0.001, 0.05).dip_std_deg /
                  ImuCramerRaoBound(one, 0.001, 0.05).dip_std_deg,
              0.5, 1e-9);
}

TEST(ImuFit, ATurntableAxisPerpendicularToTheFieldIsAWeakDesign) {
  // The paper's three sweeps about x, y, z on a horizontal table, 10 deg
  // steps, noise 1 mg and 0.05 uT. With the axis east-west (perpendicular
  // to the field) gravity and the field share one body plane a sweep: the
  // bound is singular, the noise-free fit unobservable, and the noisy one
  // converges with an information ratio near 1e-6 and says weak_design
  // (docs/MATH.md section 10.6). With the axis at 45 deg none of that.
  const Truth t = SapLike();
  auto sweeps = [&](double azimuth_deg, double sa, double sm) {
    const Eigen::Vector3d axis(std::cos(azimuth_deg * kDegToRad),
                               -std::sin(azimuth_deg * kDegToRad), 0.0);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> z(0.0, 1.0);
    const double dip = t.dip_deg * kDegToRad;
    std::vector<ImuPose> poses;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Matrix3d mount =
          Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::Unit(k), axis)
              .toRotationMatrix();
      for (int step = 0; step < 36; ++step) {
        const Eigen::Matrix3d r =
            (Eigen::AngleAxisd(10.0 * step * kDegToRad, axis) * mount)
                .transpose();
        ImuPose p;
        p.a = t.wa * (r * Eigen::Vector3d(0.0, 0.0, t.gravity)) + t.oa +
              sa * Eigen::Vector3d(z(rng), z(rng), z(rng));
        p.b = t.Wm() * (r * (t.field * Eigen::Vector3d(std::cos(dip), 0.0,
                                                       -std::sin(dip)))) +
              t.om + sm * Eigen::Vector3d(z(rng), z(rng), z(rng));
        poses.push_back(p);
      }
    }
    return FitImu(poses, Options(t));
  };
  EXPECT_EQ(sweeps(90.0, 0.0, 0.0).status, ImuFitStatus::kUnobservable);
  const ImuFitResult ew = sweeps(90.0, 1e-3, 0.05);
  ASSERT_TRUE(ew.IsSolutionUsable()) << ew.message;
  EXPECT_LT(ew.information_ratio, 1e-5);
  EXPECT_THAT(testing::Codes(ew.warnings),
              ::testing::Contains(WarningCode::kWeakDesign));
  const ImuFitResult az45 = sweeps(45.0, 1e-3, 0.05);
  ASSERT_TRUE(az45.IsSolutionUsable()) << az45.message;
  EXPECT_GT(az45.information_ratio, 1e-4);
  EXPECT_TRUE(az45.warnings.empty())
      << ::testing::PrintToString(testing::Messages(az45.warnings));
  EXPECT_TRUE(sweeps(45.0, 0.0, 0.0).IsSolutionUsable());
  std::printf(
      "turntable: information ratio %.3g east-west, %.3g at 45 deg; "
      "dip std %.3f and %.4f deg\n",
      ew.information_ratio, az45.information_ratio, ew.dip_std_deg,
      az45.dip_std_deg);
}

TEST(ImuFit, APosesWeightIsThatPoseRepeated) {
  // Maximum likelihood with the noises given: a pose of weight k adds the
  // same terms to the cost as k copies of it (whose attitudes share one
  // optimum), so both give one calibration, to the solver's tolerance
  // (1e-9 relative on the cost; 1e-7 on the parameters is 100x that).
  const Truth t = SapLike();
  const std::vector<ImuPose> poses = Poses(t, 16, 0.001, 0.05, 5);
  std::vector<ImuPose> weighted = poses, repeated;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const int k = 1 + static_cast<int>(i % 3);
    weighted[i].weight = k;
    for (int c = 0; c < k; ++c) repeated.push_back(poses[i]);
  }
  ImuFitOptions o = Options(t);
  o.accel_noise = 0.001;
  o.mag_noise = 0.05;
  const ImuFitResult w = FitImu(weighted, o), r = FitImu(repeated, o);
  ASSERT_TRUE(w.IsSolutionUsable()) << w.message;
  ASSERT_TRUE(r.IsSolutionUsable()) << r.message;
  EXPECT_TRUE(EigenNear(w.magnetometer.matrix, r.magnetometer.matrix, 1e-7));
  EXPECT_TRUE(EigenNear(w.magnetometer.offset, r.magnetometer.offset, 1e-7));
  EXPECT_TRUE(EigenNear(w.accelerometer.matrix, r.accelerometer.matrix, 1e-7));
  EXPECT_NEAR(w.dip_deg, r.dip_deg, 1e-7);
  // The information is the same too: so are the standard errors.
  EXPECT_NEAR(w.dip_std_deg / r.dip_std_deg, 1.0, 1e-6);
  EXPECT_TRUE(EigenNear(w.alignment_std_deg, r.alignment_std_deg, 1e-6));
  // And the weights leave an unweighted fit where it was: all weights 2.5
  // scale every residual alike.
  std::vector<ImuPose> even = poses;
  for (ImuPose& p : even) p.weight = 2.5;
  const ImuFitResult e = FitImu(even, Options(t)),
                     u = FitImu(poses, Options(t));
  ASSERT_TRUE(e.IsSolutionUsable() && u.IsSolutionUsable());
  EXPECT_TRUE(EigenNear(e.magnetometer.matrix, u.magnetometer.matrix, 1e-9));
  // The noise is that of a pose of weight 1: sqrt(2.5) times the means'.
  EXPECT_NEAR(e.mag_noise / u.mag_noise, std::sqrt(2.5), 1e-6);
  weighted[3].weight = 0.0;
  EXPECT_THROW(FitImu(weighted, o), std::invalid_argument);
}

TEST(ImuFit, InvalidOptionsThrow) {
  ImuFitOptions o;
  o.gravity = 0.0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "gravity must be positive");
  EXPECT_THROW(FitImu(Poses(SapLike(), 24, 0.0, 0.0, 1), o),
               std::invalid_argument);
}

}  // namespace
}  // namespace magcal
