// The joint fit's test truth (magcal/imu_fit.h): a SAP-like sensor pair and
// its poses, for the estimator's and the program's tests.
#ifndef MAGCAL_TESTS_IMU_TEST_UTIL_H_
#define MAGCAL_TESTS_IMU_TEST_UTIL_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "magcal/crlb.h"
#include "magcal/imu_fit.h"
#include "magcal/units.h"

namespace magcal::testing {

// A sensor pair with non-round, non-diagonal truths: the accelerometer's W_a
// upper triangular (it defines the body), the magnetometer's own
// non-orthogonal W_m0 and a 2 deg rotation to the body about a
// non-principal axis (W_m = W_m0 R^T, so that M_m = R W_m0^-1).
struct ImuTestTruth {
  Eigen::Matrix3d wa, wm0, rotation;
  Eigen::Vector3d oa, om;
  double gravity = 1.0, field = 48.5, dip_deg = 66.6;

  Eigen::Matrix3d Wm() const { return wm0 * rotation.transpose(); }
  // The noise-free readings in attitude r (world to body).
  Eigen::Vector3d Accel(const Eigen::Matrix3d& r) const {
    return wa * (r * Eigen::Vector3d(0.0, 0.0, gravity)) + oa;
  }
  Eigen::Vector3d Mag(const Eigen::Matrix3d& r) const {
    const double dip = dip_deg * kDegToRad;
    return Wm() * (r * (field *
                        Eigen::Vector3d(std::cos(dip), 0.0, -std::sin(dip)))) +
           om;
  }
};

inline ImuTestTruth SapLike() {
  ImuTestTruth t;
  t.wa << 1.0213, 0.0127, -0.0084, 0.0, 0.9871, 0.0153, 0.0, 0.0, 1.0042;
  t.oa = Eigen::Vector3d(0.0213, -0.0137, 0.0311);
  t.wm0 << 1.037, 0.021, -0.013, 0.0, 0.962, 0.028, 0.0, 0.0, 1.011;
  t.rotation = Eigen::AngleAxisd(2.0 * kDegToRad,
                                 Eigen::Vector3d(0.36, -0.48, 0.8).normalized())
                   .toRotationMatrix();
  t.om = Eigen::Vector3d(31.7, -18.2, 45.3);
  return t;
}

// The truth as the bound takes it (crlb.h), in `attitudes`.
inline ImuTruth BoundTruth(const ImuTestTruth& t,
                           const std::vector<Eigen::Matrix3d>& attitudes) {
  ImuTruth truth;
  truth.accel_w = t.wa;
  truth.accel_offset = t.oa;
  truth.mag_w = t.Wm();
  truth.mag_offset = t.om;
  truth.gravity = t.gravity;
  truth.field = t.field;
  truth.dip_deg = t.dip_deg;
  truth.attitudes = attitudes;
  return truth;
}

// n poses with attitudes uniform over the rotations (seeded), readings with
// white noise sigma_a, sigma_m per axis; *attitudes the truth (world to body).
inline std::vector<ImuPose> ImuPoses(
    const ImuTestTruth& t, int n, double sigma_a, double sigma_m,
    std::uint64_t seed, std::vector<Eigen::Matrix3d>* attitudes = nullptr) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> z(0.0, 1.0);
  std::vector<ImuPose> poses;
  for (int i = 0; i < n; ++i) {
    const Eigen::Quaterniond q(z(rng), z(rng), z(rng), z(rng));
    const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
    if (attitudes != nullptr) attitudes->push_back(r);
    ImuPose p;
    p.a = t.Accel(r) + sigma_a * Eigen::Vector3d(z(rng), z(rng), z(rng));
    p.b = t.Mag(r) + sigma_m * Eigen::Vector3d(z(rng), z(rng), z(rng));
    poses.push_back(p);
  }
  return poses;
}

// A survey instrument's two rolls (the SAP5's calibration): 8 shots each
// about `laser` (body, unit), 45 deg a shot, pointing it at azimuth 30 deg,
// inclination 10 deg, then at 250 and -25 deg; appended to *attitudes
// (world to body), their indices returned as the two pointing groups.
inline std::vector<std::vector<std::size_t>> AppendRolls(
    const Eigen::Vector3d& laser, std::vector<Eigen::Matrix3d>* attitudes) {
  const double targets[2][2] = {{30.0, 10.0}, {250.0, -25.0}};
  std::vector<std::vector<std::size_t>> groups(2);
  for (int g = 0; g < 2; ++g) {
    const double az = targets[g][0] * kDegToRad,
                 inc = targets[g][1] * kDegToRad;
    const Eigen::Vector3d w(std::cos(inc) * std::cos(az),
                            -std::cos(inc) * std::sin(az), std::sin(inc));
    const Eigen::Matrix3d r0 =
        Eigen::Quaterniond::FromTwoVectors(w, laser).toRotationMatrix();
    for (int k = 0; k < 8; ++k) {
      groups[g].push_back(attitudes->size());
      attitudes->push_back(
          Eigen::AngleAxisd(0.25 * kPi * k + 0.1, laser).toRotationMatrix() *
          r0);
    }
  }
  return groups;
}

}  // namespace magcal::testing

#endif  // MAGCAL_TESTS_IMU_TEST_UTIL_H_
