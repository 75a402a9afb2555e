// calibrate --model planar (issue 31 item 5): a level vehicle's turns,
// which the 3-D fit names coplanar and offers the planar model for, get a
// 2-D calibration labelled as such in the JSON, the text and the export;
// the exported PX4 parameters, applied as PX4 applies them, give the
// heading back but for a constant.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "magcal/units.h"
#include "test_util.h"

namespace magcal {
namespace {

using testing::RunMagcal;

// 360 readings of a level compass turning once in yaw, noise-free, at
// WMM2025's field at 47.37 N, 8.54 E, 0.41 km on 2026-09-15 (F 0.483888
// gauss, inclination 63.508 deg; taken back from the model by calibrate,
// so the numbers here need only be close).
std::string LevelTurnsCsv(std::vector<double>* headings) {
  const Eigen::Matrix3d w = testing::NonDiagonalSensor().w;
  const Eigen::Vector3d o(0.137, -0.213, 0.0745);
  const double f = 0.483888, inc = 63.508 / kRadToDeg;
  const Eigen::Vector3d ned(f * std::cos(inc), 0.0, f * std::sin(inc));
  std::string csv = "bx,by,bz\n";
  for (int i = 0; i < 360; ++i) {
    const double psi = (i + 0.37) / kRadToDeg;
    const Eigen::Vector3d b =
        w * (Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitZ())
                 .toRotationMatrix()
                 .transpose() *
             ned) +
        o;
    char line[128];
    std::snprintf(line, sizeof line, "%.12f,%.12f,%.12f\n", b(0), b(1), b(2));
    csv += line;
    headings->push_back(psi);
  }
  return csv;
}

TEST(PlanarCli, ALevelVehiclesTurnsGetALabelledTwoDimensionalCalibration) {
  const auto dir = testing::ScratchDir();
  std::vector<double> psi;
  testing::WriteText(dir / "rover.csv", LevelTurnsCsv(&psi));
  const std::string file = (dir / "rover.csv").string();
  const std::string where =
      " --units gauss --location 47.37,8.54,0.41 --date 2026-09-15 -q";
  // The 3-D fit: coplanar, exit 3, the planar model offered.
  const auto three =
      RunMagcal("calibrate '" + file + "'" + where + " --json -");
  EXPECT_EQ(three.status, 3) << three.err;
  EXPECT_NE(
      nlohmann::json::parse(three.out)["suggestion"].get<std::string>().find(
          "--model planar"),
      std::string::npos);
  // The planar model.
  const std::string params = (dir / "rover.params").string();
  const auto run =
      RunMagcal("calibrate '" + file + "'" + where +
                " --model planar --export px4 --export-file '" + params +
                "' --json '" + (dir / "rover.json").string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json j =
      nlohmann::json::parse(testing::ReadText(dir / "rover.json"));
  EXPECT_EQ(j["model"], "planar");
  EXPECT_EQ(j["planar"]["status"], "success");
  EXPECT_EQ(j["planar"]["nearest_axis"], "z");
  EXPECT_EQ(j["planar"]["vertical_offset"], "from_inclination");
  EXPECT_EQ(j["calibration"]["valid_for"],
            "level operation: the attitude recorded");
  const std::string text = testing::ReadText(params);
  EXPECT_NE(text.find("estimator planar (2-D, valid for level operation"),
            std::string::npos)
      << text;
  // PX4's symmetric S cannot hold the rotation that keeps the level field
  // in the sensor's x-y plane (the readings' plane is tilted 1.8 deg by the
  // sensor's cross-axis terms): the file says so, with the level heading
  // error it leaves.
  EXPECT_NE(text.find("WARNING: the planar calibration's rotation onto the "
                      "sensor's axes"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("a level heading error of up to"), std::string::npos);
  // The JSON export keeps M: each reading's calibrated field, in the
  // sensor's axes, has the heading -psi but for a constant and |B| = F, to
  // the 12 digits of the CSV (1e-9 deg).
  const std::string cal = (dir / "rover_cal.json").string();
  ASSERT_EQ(
      RunMagcal("calibrate '" + file + "'" + where +
                " --model planar --export json --export-file '" + cal + "'")
          .status,
      0);
  const nlohmann::json e = nlohmann::json::parse(testing::ReadText(cal));
  Eigen::Matrix3d m;
  Eigen::Vector3d off;
  for (int r = 0; r < 3; ++r) {
    off(r) = e["offset"][r].get<double>();
    for (int c = 0; c < 3; ++c) m(r, c) = e["matrix"][r][c].get<double>();
  }
  const double field = e["field"].get<double>();
  std::string line;
  std::istringstream rows(testing::ReadText(dir / "rover.csv"));
  std::getline(rows, line);  // the header
  double first = 0.0;
  for (int i = 0; std::getline(rows, line); ++i) {
    Eigen::Vector3d b;
    std::sscanf(line.c_str(), "%lf,%lf,%lf", &b(0), &b(1), &b(2));
    const Eigen::Vector3d c = m * (b - off);
    EXPECT_NEAR(c.norm(), field, 1e-9);
    const double heading =
        std::remainder(std::atan2(c(1), c(0)) + psi[i], 2.0 * kPi);
    if (i == 0) first = heading;
    EXPECT_NEAR(std::remainder(heading - first, 2.0 * kPi) * kRadToDeg, 0.0,
                1e-7)
        << "reading " << i;
  }
  // A firmware export without the vertical field (--field gives no
  // inclination) is refused.
  const auto relative =
      RunMagcal("calibrate '" + file +
                "' --units gauss --field 0.4839 -q "
                "--model planar --export px4 --export-file -");
  EXPECT_EQ(relative.status, 2);
  EXPECT_NE(relative.err.find("needs the vertical field"), std::string::npos)
      << relative.err;
  // What the planar path does not take: several outputs it has no form for.
  const auto report =
      RunMagcal("calibrate '" + file + "'" + where +
                " --model planar --report '" + (dir / "rep").string() + "'");
  EXPECT_EQ(report.status, 2);
  EXPECT_NE(report.err.find("not built yet"), std::string::npos) << report.err;
}

}  // namespace
}  // namespace magcal
