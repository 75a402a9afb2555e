// magcal imu: the joint magnetometer-accelerometer fit from a CSV of poses
// gives the library's numbers in its JSON; a file without the
// accelerometer's columns is an input error naming it; too few poses exit 3
// with the status.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "magcal/imu_fit.h"
#include "magcal/units.h"
#include "test_util.h"

namespace magcal {
namespace {

// n poses of the SAP-like pair of tests/estimators/test_imu_fit.cc, noise
// 1 mg and 0.05 uT, as rows bx,by,bz,ax,ay,az (and the poses themselves).
std::string PosesCsv(int n, std::vector<ImuPose>* poses) {
  Eigen::Matrix3d wa, wm0;
  wa << 1.0213, 0.0127, -0.0084, 0.0, 0.9871, 0.0153, 0.0, 0.0, 1.0042;
  wm0 << 1.037, 0.021, -0.013, 0.0, 0.962, 0.028, 0.0, 0.0, 1.011;
  const Eigen::Matrix3d wm =
      wm0 * Eigen::AngleAxisd(2.0 * kDegToRad,
                              Eigen::Vector3d(0.36, -0.48, 0.8).normalized())
                .toRotationMatrix()
                .transpose();
  const Eigen::Vector3d oa(0.0213, -0.0137, 0.0311), om(31.7, -18.2, 45.3);
  const double dip = 66.6 * kDegToRad;
  std::mt19937_64 rng(41);
  std::normal_distribution<double> z(0.0, 1.0);
  std::string csv = "bx,by,bz,ax,ay,az\n";
  char buf[200];
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix3d r = Eigen::Quaterniond(z(rng), z(rng), z(rng), z(rng))
                                  .normalized()
                                  .toRotationMatrix();
    ImuPose p;
    p.a = wa * (r * Eigen::Vector3d(0.0, 0.0, 1.0)) + oa +
          0.001 * Eigen::Vector3d(z(rng), z(rng), z(rng));
    p.b = wm * (r *
                (48.5 * Eigen::Vector3d(std::cos(dip), 0.0, -std::sin(dip)))) +
          om + 0.05 * Eigen::Vector3d(z(rng), z(rng), z(rng));
    // 17 significant digits: the file holds the doubles exactly.
    std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  p.b(0), p.b(1), p.b(2), p.a(0), p.a(1), p.a(2));
    csv += buf;
    poses->push_back(p);
  }
  return csv;
}

TEST(CliImu, TheJsonHoldsTheLibrarysFit) {
  const auto dir = testing::ScratchDir();
  std::vector<ImuPose> poses;
  testing::WriteText(dir / "poses.csv", PosesCsv(24, &poses));
  const auto run = testing::RunMagcal("imu '" + (dir / "poses.csv").string() +
                                      "' --field 48.5 --axis +y --json '" +
                                      (dir / "out.json").string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_NE(run.out.find("predicted heading error"), std::string::npos)
      << run.out;
  const nlohmann::json j =
      nlohmann::json::parse(testing::ReadText(dir / "out.json"));
  ImuFitOptions o;
  o.field_magnitude = 48.5;
  const ImuFitResult r = FitImu(poses, o);
  ASSERT_TRUE(r.IsSolutionUsable());
  EXPECT_EQ(j["status"], "success");
  EXPECT_EQ(j["poses"], 24);
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) {
      EXPECT_NEAR(j["calibration"]["matrix"][row][col].get<double>(),
                  r.magnetometer.matrix(row, col), 1e-12);
      EXPECT_NEAR(j["accelerometer"]["matrix"][row][col].get<double>(),
                  r.accelerometer.matrix(row, col), 1e-12);
    }
  }
  EXPECT_NEAR(j["dip_deg"].get<double>(), r.dip_deg, 1e-10);
  EXPECT_NEAR(j["alignment"]["angle_deg"].get<double>(), r.alignment_angle_deg,
              1e-10);
  EXPECT_NEAR(j["heading"]["error_rms_deg"].get<double>(),
              r.heading_error_rms_deg, 1e-10);
  ASSERT_EQ(j["heading"]["per_pose"].size(), 24u);
  const std::vector<AxisDirection> d =
      AxisDirections(r, Eigen::Vector3d::UnitY());
  EXPECT_NEAR(j["heading"]["per_pose"][5]["azimuth_deg"].get<double>(),
              d[5].azimuth_deg, 1e-9);
  EXPECT_EQ(j["heading"]["per_pose"][5]["line"],
            7);  // the header, then poses 0-4
}

TEST(CliImu, AnAccelerometerReadingGravityIsNegatedByAccelSign) {
  // The same poses with the accelerometer's columns negated (a sensor that
  // reports the gravity vector): --accel-sign -1 gives the same fit.
  const auto dir = testing::ScratchDir();
  std::vector<ImuPose> poses;
  const std::string csv = PosesCsv(24, &poses);
  std::string flipped = "bx,by,bz,ax,ay,az\n";
  for (const ImuPose& p : poses) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  p.b(0), p.b(1), p.b(2), -p.a(0), -p.a(1), -p.a(2));
    flipped += buf;
  }
  testing::WriteText(dir / "up.csv", csv);
  testing::WriteText(dir / "down.csv", flipped);
  const auto up =
      testing::RunMagcal("imu '" + (dir / "up.csv").string() + "' -q --json -");
  const auto down = testing::RunMagcal("imu '" + (dir / "down.csv").string() +
                                       "' --accel-sign -1 -q --json -");
  ASSERT_EQ(up.status, 0) << up.err;
  ASSERT_EQ(down.status, 0) << down.err;
  const nlohmann::json a = nlohmann::json::parse(up.out),
                       b = nlohmann::json::parse(down.out);
  EXPECT_EQ(a["calibration"], b["calibration"]);
  EXPECT_EQ(a["dip_deg"], b["dip_deg"]);
  EXPECT_EQ(b["accelerometer"]["sign"], -1);
}

TEST(CliImu, MissingAccelerometerColumnsAndTooFewPosesAreNamed) {
  const auto dir = testing::ScratchDir();
  testing::WriteText(dir / "field.csv", "bx,by,bz\n1,2,3\n2,3,4\n");
  const auto missing =
      testing::RunMagcal("imu '" + (dir / "field.csv").string() + "'");
  EXPECT_EQ(missing.status, 1);
  EXPECT_NE(missing.err.find((dir / "field.csv").string()), std::string::npos)
      << missing.err;
  EXPECT_NE(missing.err.find("ax"), std::string::npos) << missing.err;
  EXPECT_NE(missing.err.find("--accel-columns"), std::string::npos)
      << missing.err;
  EXPECT_EQ(missing.err.find("--columns bx"), std::string::npos) << missing.err;

  std::vector<ImuPose> poses;
  testing::WriteText(dir / "few.csv", PosesCsv(9, &poses));
  const auto few =
      testing::RunMagcal("imu '" + (dir / "few.csv").string() + "' --json -");
  EXPECT_EQ(few.status, 3) << few.err;
  const nlohmann::json j = nlohmann::json::parse(few.out);
  EXPECT_EQ(j["status"], "too_few_poses");
  EXPECT_TRUE(j["calibration"].is_null());

  const auto positions = testing::RunMagcal(
      "imu '" + (dir / "few.csv").string() + "' --columns 1,2,3");
  EXPECT_EQ(positions.status, 2);
  EXPECT_NE(positions.err.find("by name"), std::string::npos) << positions.err;
  const auto bad_axis =
      testing::RunMagcal("imu '" + (dir / "few.csv").string() + "' --axis y");
  EXPECT_EQ(bad_axis.status, 2);
  EXPECT_NE(bad_axis.err.find("--axis"), std::string::npos) << bad_axis.err;
}

}  // namespace
}  // namespace magcal
