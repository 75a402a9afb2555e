// The mounting rotation check (magcal/mounting.h): every rotation of both
// firmwares' tables is identified from simulated attitudes, the tables'
// duplicates are one candidate, and what the data cannot tell is named.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "magcal/mounting.h"

namespace magcal {
namespace {

constexpr double kPi = 3.14159265358979323846;

// `count` attitudes (body to NED) drawn uniformly, or with `max_tilt_deg`
// > 0 level within that tilt at any heading; the calibrated field in the
// sensor's axes of a compass mounted as `mount` (v_body = mount v_sensor)
// and the accelerometer's down in the body's, each with noise `noise`
// (relative, per axis).
void Simulate(const Eigen::Matrix3d& mount, int count, double max_tilt_deg,
              double noise, unsigned seed, std::vector<Eigen::Vector3d>* field,
              std::vector<Eigen::Vector3d>* down) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  // Inclination 63.41 deg, declination 3.07 deg, F = 1.
  const double inc = 63.41 * kPi / 180.0, dec = 3.07 * kPi / 180.0;
  const Eigen::Vector3d ned(std::cos(inc) * std::cos(dec),
                            std::cos(inc) * std::sin(dec), std::sin(inc));
  field->clear();
  down->clear();
  for (int i = 0; i < count; ++i) {
    Eigen::Matrix3d r_nb;
    if (max_tilt_deg > 0.0) {
      const double t = max_tilt_deg * kPi / 180.0;
      r_nb = (Eigen::AngleAxisd(kPi * uniform(rng), Eigen::Vector3d::UnitZ()) *
              Eigen::AngleAxisd(t * uniform(rng), Eigen::Vector3d::UnitY()) *
              Eigen::AngleAxisd(t * uniform(rng), Eigen::Vector3d::UnitX()))
                 .toRotationMatrix();
    } else {
      Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
      r_nb = q.normalized().toRotationMatrix();
    }
    const Eigen::Vector3d body = r_nb.transpose() * ned;
    const Eigen::Vector3d d = r_nb.transpose() * Eigen::Vector3d::UnitZ();
    field->push_back(
        mount.transpose() * body +
        noise * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)));
    down->push_back(
        d + noise * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)));
  }
}

bool SameOrAlias(const RotationScore& s, int id) {
  return s.id == id ||
         std::find(s.same_as.begin(), s.same_as.end(), id) != s.same_as.end();
}

TEST(MountingRotation, EveryRotationOfBothTablesIsIdentified) {
  for (const auto* table : {&Px4Rotations(), &ArduPilotRotations()}) {
    for (const SensorRotation& truth : *table) {
      std::vector<Eigen::Vector3d> field, down;
      // 0.5 % noise on 80 tumbled attitudes: the dip's noise is about
      // 0.005 sqrt(2) rad = 0.4 deg a sample.
      Simulate(truth.matrix, 80, 0.0, 0.005, 17 + truth.id, &field, &down);
      for (double inclination :
           {63.41, std::numeric_limits<double>::quiet_NaN()}) {
        MountingOptions o;
        o.inclination_deg = inclination;
        const MountingCheck c = CheckMountingRotation(field, down, *table, o);
        ASSERT_EQ(c.status, MountingStatus::kDetermined)
            << truth.name << ": " << c.reason;
        EXPECT_TRUE(SameOrAlias(c.scores[0], truth.id))
            << truth.name << " found as " << c.scores[0].name;
        // The dip's RMS is the noise's, 0.4 deg; the next distinct rotation
        // is at least 7 deg off (ArduPilot's PITCH_7 next to NONE).
        EXPECT_LT(c.scores[0].dip_rms_deg, 1.0) << truth.name;
        EXPECT_GT(c.margin, 2.0) << truth.name;
        EXPECT_GT(c.scores[1].dip_rms_deg, 2.5) << truth.name;
      }
    }
  }
}

// The tables against the firmwares' own code, not against the simulator:
// PX4 rotate_3f and ArduPilot Vector3::rotate of ROTATION_YAW_90 give
// (-y, x, z), of ROTATION_ROLL_90 (x, -z, y), of ROTATION_PITCH_90 (z, y, -x).
TEST(MountingRotation, TablesMatchTheFirmwaresLiterals) {
  const Eigen::Vector3d v(0.3, -0.5, 0.7);
  for (const auto* table : {&Px4Rotations(), &ArduPilotRotations()}) {
    EXPECT_LT(((*table)[2].matrix * v - Eigen::Vector3d(0.5, 0.3, 0.7)).norm(),
              1e-12);
    EXPECT_LT(
        ((*table)[16].matrix * v - Eigen::Vector3d(0.3, -0.7, -0.5)).norm(),
        1e-12);
    EXPECT_LT(
        ((*table)[24].matrix * v - Eigen::Vector3d(0.7, -0.5, -0.3)).norm(),
        1e-12);
  }
}

TEST(MountingRotation, DuplicatesOfATableAreOneCandidate) {
  // PX4 26 PITCH_180_YAW_90 is 14 ROLL_180_YAW_270.
  const std::vector<SensorRotation>& t = Px4Rotations();
  ASSERT_EQ(t.size(), 48u);
  EXPECT_EQ(t[47].name, "ROTATION_ROLL_270_YAW_315");
  EXPECT_LT((t[26].matrix - t[14].matrix).cwiseAbs().maxCoeff(), 1e-12);
  std::vector<Eigen::Vector3d> field, down;
  Simulate(t[26].matrix, 60, 0.0, 0.002, 5, &field, &down);
  const MountingCheck c = CheckMountingRotation(field, down, t);
  ASSERT_EQ(c.status, MountingStatus::kDetermined) << c.reason;
  EXPECT_EQ(c.scores[0].id, 14);
  EXPECT_TRUE(SameOrAlias(c.scores[0], 26));
  // Each table's matrices are rotations (ArduPilot's explicit 38 to its
  // printed 6 digits).
  for (const auto* table : {&Px4Rotations(), &ArduPilotRotations()}) {
    for (const SensorRotation& r : *table) {
      EXPECT_LT((r.matrix * r.matrix.transpose() - Eigen::Matrix3d::Identity())
                    .norm(),
                2e-6)
          << r.name;
      EXPECT_NEAR(r.matrix.determinant(), 1.0, 2e-6) << r.name;
    }
  }
  ASSERT_EQ(ArduPilotRotations().size(), 42u);
  EXPECT_EQ(ArduPilotRotations()[41].name, "ROTATION_PITCH_7");
}

TEST(MountingRotation, WhatTheDataCannotTellIsNamed) {
  const std::vector<SensorRotation>& t = Px4Rotations();
  std::vector<Eigen::Vector3d> field, down;
  // Always level (within 1 deg): a yaw mounting keeps the dip.
  Simulate(t[2].matrix, 200, 1.0, 0.001, 9, &field, &down);
  MountingOptions o;
  o.inclination_deg = 63.41;
  MountingCheck c = CheckMountingRotation(field, down, t, o);
  EXPECT_EQ(c.status, MountingStatus::kAmbiguous) << c.reason;
  EXPECT_LT(c.tilt_range_deg, 2.0);
  EXPECT_NE(c.reason.find("do not tell"), std::string::npos) << c.reason;
  // A mounting 20 deg off any entry: none fits.
  const Eigen::Matrix3d odd =
      Eigen::AngleAxisd(20.0 * kPi / 180.0,
                        Eigen::Vector3d(1, 2, 3).normalized())
          .toRotationMatrix();
  Simulate(odd, 80, 0.0, 0.001, 10, &field, &down);
  c = CheckMountingRotation(field, down, t, o);
  EXPECT_EQ(c.status, MountingStatus::kNoRotationFits) << c.reason;
  // Too few pairs, and non-finite ones skipped.
  field.resize(9);
  down.resize(9);
  field.push_back(Eigen::Vector3d(std::nan(""), 0, 0));
  down.push_back(Eigen::Vector3d(0, 0, 1));
  c = CheckMountingRotation(field, down, t, o);
  EXPECT_EQ(c.status, MountingStatus::kTooFewSamples);
  EXPECT_EQ(c.samples, 9u);
  EXPECT_TRUE(c.scores.empty());
}

}  // namespace
}  // namespace magcal
