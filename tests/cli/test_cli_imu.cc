// magcal imu: the joint magnetometer-accelerometer fit from a CSV of poses
// gives the library's numbers in its JSON; a file without the
// accelerometer's columns is an input error naming it; too few poses exit 3
// with the status.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "imu_test_util.h"
#include "magcal/imu_fit.h"
#include "magcal/units.h"
#include "test_util.h"

namespace magcal {
namespace {

// n poses of the SAP-like pair of tests/estimators/test_imu_fit.cc, noise
// 1 mg and 0.05 uT, as rows bx,by,bz,ax,ay,az (and the poses themselves).
std::string PosesCsv(int n, std::vector<ImuPose>* poses) {
  std::string csv = "bx,by,bz,ax,ay,az\n";
  char buf[200];
  for (const ImuPose& p :
       testing::ImuPoses(testing::SapLike(), n, 0.001, 0.05, 41)) {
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
  o.azimuth_axis = Eigen::Vector3d::UnitY();  // --axis +y
  const ImuFitResult r = FitImu(poses, o);
  ASSERT_TRUE(r.IsSolutionUsable());
  EXPECT_EQ(j["status"], "success");
  // The predicted azimuth error of +y at every pose.
  ASSERT_EQ(j["heading"]["error_at_poses_deg"].size(), 24u);
  for (int i : {0, 5, 23}) {
    EXPECT_NEAR(j["heading"]["error_at_poses_deg"][i].get<double>(),
                r.azimuth_error_per_pose_deg[i], 1e-12);
    EXPECT_NEAR(j["heading"]["per_pose"][i]["azimuth_error_deg"].get<double>(),
                r.azimuth_error_per_pose_deg[i], 1e-12);
  }
  EXPECT_EQ(j["heading"]["error_at_poses_axis"][1], 1.0);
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
  EXPECT_NEAR(j["alignment"]["angle_std_deg"].get<double>(),
              r.alignment_angle_std_deg, 1e-12);
  EXPECT_EQ(j["accelerometer"]["field_magnitude"], 1.0);  // |g| in g
  EXPECT_NEAR(j["heading"]["error_rms_deg"].get<double>(),
              r.heading_error_rms_deg, 1e-10);
  // The predicted heading error at every whole degree, its RMS and largest
  // those above; each pose's dip as recorded and calibrated.
  ASSERT_EQ(j["heading"]["error_by_heading_deg"].size(), 360u);
  double sum = 0.0, largest = 0.0;
  for (const nlohmann::json& e : j["heading"]["error_by_heading_deg"]) {
    sum += e.get<double>() * e.get<double>();
    largest = std::max(largest, e.get<double>());
  }
  EXPECT_NEAR(std::sqrt(sum / 360.0), r.heading_error_rms_deg, 1e-12);
  EXPECT_NEAR(largest, r.heading_error_max_deg, 1e-12);
  ASSERT_EQ(j["dip_per_pose"].size(), 24u);
  const Eigen::Vector3d up = r.accelerometer.Apply(poses[3].a),
                        bb = r.magnetometer.Apply(poses[3].b);
  EXPECT_NEAR(j["dip_per_pose"][3]["deg"].get<double>(),
              std::asin(-up.dot(bb) / (up.norm() * bb.norm())) * kRadToDeg,
              1e-9);
  EXPECT_NEAR(j["dip_per_pose"][3]["raw_deg"].get<double>(),
              std::asin(-poses[3].a.dot(poses[3].b) /
                        (poses[3].a.norm() * poses[3].b.norm())) *
                  kRadToDeg,
              1e-9);
  EXPECT_GT(j["dip_spread_raw_deg"].get<double>(),
            j["dip_spread_deg"].get<double>());
  ASSERT_EQ(j["heading"]["per_pose"].size(), 24u);
  // Each pose's own readings give its azimuth.
  const AxisDirection d =
      AxisDirectionOf(r.accelerometer, r.magnetometer, poses[5].a, poses[5].b,
                      Eigen::Vector3d::UnitY());
  EXPECT_NEAR(j["heading"]["per_pose"][5]["azimuth_deg"].get<double>(),
              d.azimuth_deg, 1e-9);
  EXPECT_NEAR(j["heading"]["per_pose"][5]["inclination_deg"].get<double>(),
              d.inclination_deg, 1e-9);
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
  // In m/s^2 with --accel-units m/s2: the same magnetometer and dip, the
  // accelerometer's offset scaled by 9.80665 (1e-9 relative: the fit's
  // tolerance), and --accel-units with --gravity a usage error.
  std::string ms2 = "bx,by,bz,ax,ay,az\n";
  for (const ImuPose& p : poses) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  p.b(0), p.b(1), p.b(2), 9.80665 * p.a(0), 9.80665 * p.a(1),
                  9.80665 * p.a(2));
    ms2 += buf;
  }
  testing::WriteText(dir / "ms2.csv", ms2);
  const auto si = testing::RunMagcal("calibrate '" + (dir / "ms2.csv").string() +
                                     "' --method imu --accel-units m/s2 -q --json -");
  ASSERT_EQ(si.status, 0) << si.err;
  const nlohmann::json c = nlohmann::json::parse(si.out);
  EXPECT_NEAR(c["dip_deg"].get<double>(), a["dip_deg"].get<double>(), 1e-8);
  EXPECT_EQ(c["accelerometer"]["gravity"], 9.80665);
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(c["accelerometer"]["offset"][j].get<double>(),
                9.80665 * a["accelerometer"]["offset"][j].get<double>(), 1e-8);
  }
  const auto both = testing::RunMagcal("calibrate '" + (dir / "ms2.csv").string() +
                                       "' --method imu --accel-units g --gravity 1");
  EXPECT_EQ(both.status, 2) << both.err;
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

TEST(CliImu, CalibrateMethodImuIsTheJointFit) {
  const auto dir = testing::ScratchDir();
  std::vector<ImuPose> poses;
  testing::WriteText(dir / "poses.csv", PosesCsv(24, &poses));
  const std::string file = "'" + (dir / "poses.csv").string() + "'";
  const auto imu = testing::RunMagcal("imu " + file + " --field 48.5 --axis "
                                      "+x -q --json -");
  const auto calibrate = testing::RunMagcal(
      "calibrate " + file + " --method imu --field 48.5 --axis +x -q --json -");
  ASSERT_EQ(imu.status, 0) << imu.err;
  ASSERT_EQ(calibrate.status, 0) << calibrate.err;
  EXPECT_EQ(nlohmann::json::parse(imu.out),
            nlohmann::json::parse(calibrate.out));
  // Options of the other method are usage errors naming them.
  for (const std::string& extra :
       {std::string(" --method imu --robust huber"),
        std::string(" --method imu --timings"), std::string(" --axis +y"),
        std::string(" --rolls 1-8")}) {
    const auto bad = testing::RunMagcal("calibrate " + file + extra);
    EXPECT_EQ(bad.status, 2) << extra << ": " << bad.err;
    const std::string name = extra.substr(extra.rfind(" --"), 8);
    EXPECT_NE(bad.err.find(name.substr(1, 6)), std::string::npos)
        << extra << ": " << bad.err;
  }
  const auto report = testing::RunMagcal(
      "report " + file + " --method imu -o '" + (dir / "r").string() + "'");
  EXPECT_EQ(report.status, 2) << report.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "r"));
}

// A SAP5 instrument's 24 shots (tests/data/sap5-survey-instruments) as a
// CSV, one row a shot: ax,ay,az (its gravity vector, g) then bx,by,bz (uT),
// and the shots as the fit takes them (the accelerometer negated).
std::string SapCsv(const std::string& device, std::vector<ImuPose>* shots) {
  const std::string text = std::regex_replace(
      testing::ReadText(testing::RealDataPath("sap5-survey-instruments/" +
                                              device + ".json")),
      std::regex("\\bNaN\\b"), "null");
  const nlohmann::json j = nlohmann::json::parse(text);
  std::vector<double> m, g;
  for (const nlohmann::json& x : j["shots"]["mag"])
    if (x.is_number()) m.push_back(x.get<double>());
  for (const nlohmann::json& x : j["shots"]["grav"])
    if (x.is_number()) g.push_back(x.get<double>());
  std::string csv = "ax,ay,az,bx,by,bz\n";
  char buf[240];
  for (std::size_t i = 0; i < 24; ++i) {
    std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  g[3 * i], g[3 * i + 1], g[3 * i + 2], m[3 * i], m[3 * i + 1],
                  m[3 * i + 2]);
    csv += buf;
    ImuPose p;
    p.a = -Eigen::Vector3d(g[3 * i], g[3 * i + 1], g[3 * i + 2]);
    p.b = Eigen::Vector3d(m[3 * i], m[3 * i + 1], m[3 * i + 2]);
    shots->push_back(p);
  }
  return csv;
}

TEST(CliImu, ASurveyInstrumentsRollsGiveItsLaserAndTargets) {
  // magcal calibrate FILE --method imu --axis +y --rolls 9-16,17-24 on a
  // SAP5 device: the library's pointed fit, and each roll's target with the
  // spread of the laser's azimuth and inclination over its shots.
  const auto dir = testing::ScratchDir();
  std::vector<ImuPose> shots;
  testing::WriteText(dir / "ab.csv", SapCsv("ab", &shots));
  const std::string file = "'" + (dir / "ab.csv").string() + "'";
  const auto run = testing::RunMagcal(
      "calibrate " + file +
      " --method imu --accel-sign -1 --axis +y --rolls 9-16,17-24 --json '" +
      (dir / "ab.json").string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_NE(run.out.find("roll 2 (poses 17-24)"), std::string::npos)
      << run.out;
  const nlohmann::json j =
      nlohmann::json::parse(testing::ReadText(dir / "ab.json"));
  ImuFitOptions o;
  o.pointing_axis = Eigen::Vector3d::UnitY();
  o.pointing_groups = {{8, 9, 10, 11, 12, 13, 14, 15},
                       {16, 17, 18, 19, 20, 21, 22, 23}};
  const ImuFitResult r = FitImu(shots, o);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.message;
  const nlohmann::json& h = j["heading"];
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(h["pointing_axis"]["body"][k].get<double>(),
                r.pointing_axis(k), 1e-12);
  }
  EXPECT_NEAR(h["pointing_axis"]["angle_deg"].get<double>(),
              r.pointing_axis_angle_deg, 1e-10);
  ASSERT_EQ(h["rolls"].size(), 2u);
  for (int g = 0; g < 2; ++g) {
    const nlohmann::json& roll = h["rolls"][g];
    EXPECT_EQ(roll["poses"][0], 9 + 8 * g);
    EXPECT_EQ(roll["poses"][1], 16 + 8 * g);
    EXPECT_NEAR(roll["azimuth_deg"].get<double>(), r.targets[g].azimuth_deg,
                1e-10);
    // The circular spread sqrt(-2 ln R) of the shots' own azimuths.
    double c = 0.0, s = 0.0;
    for (std::size_t i = 8 + 8 * g; i < 16 + 8 * g; ++i) {
      const double az = AxisDirectionOf(r.accelerometer, r.magnetometer,
                                        shots[i].a, shots[i].b, r.pointing_axis)
                            .azimuth_deg *
                        kDegToRad;
      c += std::cos(az) / 8.0;
      s += std::sin(az) / 8.0;
    }
    EXPECT_NEAR(roll["azimuth_spread_deg"].get<double>(),
                std::sqrt(-2.0 * std::log(std::hypot(c, s))) * kRadToDeg,
                1e-9);
  }
  // Every pose's azimuth is the fitted laser's.
  ASSERT_EQ(h["per_pose"].size(), 24u);
  EXPECT_NEAR(h["per_pose"][12]["azimuth_deg"].get<double>(),
              AxisDirectionOf(r.accelerometer, r.magnetometer, shots[12].a,
                              shots[12].b, r.pointing_axis)
                  .azimuth_deg,
              1e-9);
  EXPECT_GT(j["dip_spread_deg"].get<double>(), 0.0);
  // Bad rolls are usage errors naming --rolls.
  for (const std::string& rolls :
       {std::string("16-9"), std::string("9-30"), std::string("9-16,12-20"),
        std::string("9"), std::string("a-b")}) {
    const auto bad = testing::RunMagcal("calibrate " + file +
                                        " --method imu --axis +y --rolls " +
                                        rolls);
    EXPECT_EQ(bad.status, 2) << rolls << ": " << bad.err;
    EXPECT_NE(bad.err.find("--rolls"), std::string::npos) << bad.err;
  }
  // The export: the magnetometer into the body and the accelerometer, its
  // rotation to the accelerometer said where the format drops it. This
  // accelerometer reports the gravity vector (--accel-sign -1): MATLAB's
  // A_acc, b_acc calibrate its readings as recorded, G = (D - b_acc) A_acc
  // = the fit's M_a (-D - o_a); PX4's parameters are for the specific
  // force, and refused.
  const auto matlab =
      testing::RunMagcal("calibrate " + file +
                         " --method imu --accel-sign -1 --units uT -q "
                         "--export matlab --export-file '" +
                         (dir / "ab.m").string() + "'");
  ASSERT_EQ(matlab.status, 0) << matlab.err;
  const std::string m_file = testing::ReadText(dir / "ab.m");
  const std::vector<double> aa = testing::MatlabArray(m_file, "A_acc"),
                            ba = testing::MatlabArray(m_file, "b_acc");
  ASSERT_EQ(aa.size(), 9u) << m_file;
  ASSERT_EQ(ba.size(), 3u) << m_file;
  const ImuFitResult free_fit = FitImu(shots);
  ASSERT_TRUE(free_fit.IsSolutionUsable());
  Eigen::Matrix3d a_acc;
  for (int k = 0; k < 9; ++k) a_acc(k / 3, k % 3) = aa[k];
  const Eigen::RowVector3d d = -shots[4].a.transpose();  // as recorded
  const Eigen::RowVector3d g =
      (d - Eigen::RowVector3d(ba[0], ba[1], ba[2])) * a_acc;
  // 17 digits in the file: 1e-12 of |g| = 1.
  EXPECT_LE((g.transpose() - free_fit.accelerometer.Apply(shots[4].a)).norm(),
            1e-12);
  const auto px4 =
      testing::RunMagcal("calibrate " + file +
                         " --method imu --accel-sign -1 --units uT -q "
                         "--export px4 --export-file '" +
                         (dir / "ab.params").string() + "'");
  EXPECT_EQ(px4.status, 2) << px4.err;
  EXPECT_NE(px4.err.find("--accel-sign"), std::string::npos) << px4.err;
  // The export's JSON (the readings as recorded, recorded_axes -x-y-z)
  // reads back to the same MATLAB file, and PX4 is refused from it alike.
  const auto exported =
      testing::RunMagcal("calibrate " + file +
                         " --method imu --accel-sign -1 --units uT -q "
                         "--export json --export-file '" +
                         (dir / "ab_export.json").string() + "'");
  ASSERT_EQ(exported.status, 0) << exported.err;
  const auto again = testing::RunMagcal(
      "export '" + (dir / "ab_export.json").string() + "' --format matlab");
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_EQ(again.out.substr(again.out.find("A_acc")),
            m_file.substr(m_file.find("A_acc")));
  const auto px4_again = testing::RunMagcal(
      "export '" + (dir / "ab_export.json").string() + "' --format px4");
  EXPECT_EQ(px4_again.status, 2) << px4_again.out;
  EXPECT_NE(px4_again.err.find("--accel-sign"), std::string::npos)
      << px4_again.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "ab.params"));
  // The same file from the JSON by magcal export (its accelerometer, sign
  // and dip read back).
  const auto json =
      testing::RunMagcal("calibrate " + file +
                         " --method imu --accel-sign -1 --units uT -q "
                         "--json '" +
                         (dir / "ab_ut.json").string() + "'");
  ASSERT_EQ(json.status, 0) << json.err;
  const auto json_file = testing::RunMagcal(
      "export '" + (dir / "ab_ut.json").string() + "' --format matlab -o '" +
      (dir / "ab2.m").string() + "'");
  ASSERT_EQ(json_file.status, 0) << json_file.err;
  const std::string m2 = testing::ReadText(dir / "ab2.m");
  EXPECT_EQ(m2.substr(m2.find("\nA = [")),
            m_file.substr(m_file.find("\nA = [")));
  // An accelerometer that reports the specific force (these columns
  // negated back): PX4's parameters are written, with the level heading
  // error of the rotation they drop.
  std::string specific = "ax,ay,az,bx,by,bz\n";
  for (const ImuPose& p : shots) {
    char buf[240];
    std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  p.a(0), p.a(1), p.a(2), p.b(0), p.b(1), p.b(2));
    specific += buf;
  }
  testing::WriteText(dir / "ab_sf.csv", specific);
  const auto sf = testing::RunMagcal(
      "calibrate '" + (dir / "ab_sf.csv").string() +
      "' --method imu --units uT -q --export px4 --export-file '" +
      (dir / "ab.params").string() + "'");
  ASSERT_EQ(sf.status, 0) << sf.err;
  const std::string params = testing::ReadText(dir / "ab.params");
  EXPECT_NE(params.find("CAL_ACC0_XOFF"), std::string::npos) << params;
  EXPECT_NE(params.find("CAL_MAG0_XOFF"), std::string::npos) << params;
  EXPECT_NE(sf.err.find("level heading error of up to"), std::string::npos)
      << sf.err;
  const auto no_units =
      testing::RunMagcal("calibrate " + file +
                         " --method imu --accel-sign -1 --export px4 "
                         "--json '" +
                         (dir / "none.json").string() + "'");
  EXPECT_EQ(no_units.status, 2) << no_units.err;
  EXPECT_NE(no_units.err.find("--units"), std::string::npos) << no_units.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "none.json"));
  const auto no_axis = testing::RunMagcal("calibrate " + file +
                                          " --method imu --rolls 9-16");
  EXPECT_EQ(no_axis.status, 2) << no_axis.err;
  EXPECT_NE(no_axis.err.find("needs --axis"), std::string::npos)
      << no_axis.err;
}

}  // namespace
}  // namespace magcal

namespace magcal {
namespace {

TEST(CliImu, TheReportShowsTheDipTheHeadingErrorAndTheRolls) {
  // calibrate --method imu --report DIR: a view of the JSON: each pose's
  // dip as recorded and calibrated, the predicted heading error at every
  // degree, each roll's shots about its target; the page says the numbers.
  const auto dir = testing::ScratchDir();
  std::vector<ImuPose> shots;
  testing::WriteText(dir / "ab.csv", SapCsv("ab", &shots));
  const std::string file = "'" + (dir / "ab.csv").string() + "'";
  // gnuplot is not needed for the data, scripts and page.
  const auto run = testing::RunMagcal(
      "calibrate " + file +
      " --method imu --accel-sign -1 --axis +y --rolls 9-16,17-24 -q "
      "--gnuplot '" +
      (dir / "none").string() + "' --report '" + (dir / "rep").string() +
      "' --json '" + (dir / "out.json").string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json j =
      nlohmann::json::parse(testing::ReadText(dir / "out.json"));
  EXPECT_EQ(
      nlohmann::json::parse(testing::ReadText(dir / "rep" / "result.json")), j);
  // dip.dat: pose, as recorded, calibrated, line; the JSON's to 9 digits.
  std::istringstream dip(testing::ReadText(dir / "rep" / "dip.dat"));
  std::string line;
  std::getline(dip, line);  // the header
  int n = 0;
  for (; std::getline(dip, line); ++n) {
    std::istringstream row(line);
    double pose, raw, cal, at;
    ASSERT_TRUE(row >> pose >> raw >> cal >> at) << line;
    EXPECT_EQ(pose, n + 1);
    EXPECT_NEAR(raw, j["dip_per_pose"][n]["raw_deg"].get<double>(), 1e-6);
    EXPECT_NEAR(cal, j["dip_per_pose"][n]["deg"].get<double>(), 1e-6);
    EXPECT_EQ(at, j["dip_per_pose"][n]["line"].get<double>());
  }
  EXPECT_EQ(n, 24);
  // heading_error.dat: 360 headings.
  std::istringstream heading(
      testing::ReadText(dir / "rep" / "heading_error.dat"));
  std::getline(heading, line);
  n = 0;
  for (; std::getline(heading, line); ++n) {
    std::istringstream row(line);
    double psi, e;
    ASSERT_TRUE(row >> psi >> e) << line;
    EXPECT_EQ(psi, n);
    EXPECT_NEAR(e, j["heading"]["error_by_heading_deg"][n].get<double>(), 1e-8);
  }
  EXPECT_EQ(n, 360);
  // rolls.dat: two blocks of eight shots about their targets; each block's
  // circular spread of the azimuths and standard deviation of the
  // inclinations are the JSON's (9 digits in the file).
  const std::string rolls = testing::ReadText(dir / "rep" / "rolls.dat");
  EXPECT_NE(rolls.find("\n\n\n17 "), std::string::npos) << rolls;
  std::istringstream r(rolls);
  std::getline(r, line);
  n = 0;
  std::vector<double> az[2], inc[2];
  while (std::getline(r, line)) {
    if (line.empty()) continue;
    std::istringstream row(line);
    double pose, a, i;
    ASSERT_TRUE(row >> pose >> a >> i) << line;
    az[pose <= 16 ? 0 : 1].push_back(a * kDegToRad);
    inc[pose <= 16 ? 0 : 1].push_back(i);
    ++n;
  }
  EXPECT_EQ(n, 16);
  for (int g = 0; g < 2; ++g) {
    double c = 0.0, s = 0.0, m = 0.0, v = 0.0;
    for (std::size_t k = 0; k < 8; ++k) {
      c += std::cos(az[g][k]) / 8.0;
      s += std::sin(az[g][k]) / 8.0;
      m += inc[g][k] / 8.0;
    }
    for (double x : inc[g]) v += (x - m) * (x - m) / 7.0;
    const nlohmann::json& roll = j["heading"]["rolls"][g];
    EXPECT_NEAR(std::sqrt(-2.0 * std::log(std::hypot(c, s))) * kRadToDeg,
                roll["azimuth_spread_deg"].get<double>(), 1e-6);
    EXPECT_NEAR(std::sqrt(v), roll["inclination_spread_deg"].get<double>(),
                1e-6);
  }
  const std::string html = testing::ReadText(dir / "rep" / "index.html");
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3g +- %.3g deg", j["dip_deg"].get<double>(),
                j["dip_std_deg"].get<double>());
  EXPECT_NE(html.find(buf), std::string::npos) << buf;
  EXPECT_NE(html.find("roll 2 (poses 17-24)"), std::string::npos);
  EXPECT_NE(html.find("were not drawn: gnuplot"), std::string::npos);
  EXPECT_NE(html.find("predicted azimuth error at the poses"),
            std::string::npos);
  for (const char* gp : {"dip.gp", "heading_error.gp", "rolls.gp"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "rep" / gp)) << gp;
  }
  // Without --axis: no rolls figure; a fit that fails (5 poses, exit 3):
  // the page says why, and nothing is said of gnuplot.
  const auto plain = testing::RunMagcal(
      "calibrate " + file + " --method imu --accel-sign -1 -q --gnuplot '" +
      (dir / "none").string() + "' --report '" + (dir / "plain").string() +
      "'");
  ASSERT_EQ(plain.status, 0) << plain.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "plain" / "dip.gp"));
  EXPECT_FALSE(std::filesystem::exists(dir / "plain" / "rolls.gp"));
  std::string five = "ax,ay,az,bx,by,bz\n";
  {
    std::istringstream all(testing::ReadText(dir / "ab.csv"));
    std::getline(all, line);
    for (int k = 0; k < 5 && std::getline(all, line); ++k) five += line + "\n";
  }
  testing::WriteText(dir / "five.csv", five);
  const auto failed =
      testing::RunMagcal("calibrate '" + (dir / "five.csv").string() +
                         "' --method imu --accel-sign -1 -q --report '" +
                         (dir / "failed").string() + "'");
  EXPECT_EQ(failed.status, 3) << failed.err;
  EXPECT_EQ(failed.err.find("gnuplot"), std::string::npos) << failed.err;
  const std::string failed_html =
      testing::ReadText(dir / "failed" / "index.html");
  EXPECT_NE(failed_html.find("too_few_poses"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir / "failed" / "dip.gp"));
  // report --method imu points here.
  const auto report = testing::RunMagcal(
      "report " + file + " --method imu -o '" + (dir / "rep2").string() + "'");
  EXPECT_EQ(report.status, 2);
  EXPECT_NE(report.err.find("calibrate FILE --method imu --report"),
            std::string::npos)
      << report.err;
}

}  // namespace
}  // namespace magcal
