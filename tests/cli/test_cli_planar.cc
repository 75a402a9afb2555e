// calibrate --model planar (issue 31 item 5): a level vehicle's turns,
// which the 3-D fit names coplanar and offers the planar model for, get a
// 2-D calibration labelled as such in the JSON, the text and the export;
// the exported PX4 parameters, applied as PX4 applies them, give the
// heading back but for a constant.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <map>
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
  // PX4's Magnetometer::Correct, S (b - offset), on each reading: the
  // heading of the horizontal part (the plane is within 2 deg of x-y, and
  // the file's symmetric S turns the frame by a constant) follows -psi but
  // for a constant, to the file's nine digits (1e-8 relative: 1e-6 deg).
  std::map<std::string, double> v = testing::FirmwareValues(text);
  std::string line;
  Eigen::Matrix3d s;
  s << v["CAL_MAG0_XSCALE"], v["CAL_MAG0_XODIAG"], v["CAL_MAG0_YODIAG"],
      v["CAL_MAG0_XODIAG"], v["CAL_MAG0_YSCALE"], v["CAL_MAG0_ZODIAG"],
      v["CAL_MAG0_YODIAG"], v["CAL_MAG0_ZODIAG"], v["CAL_MAG0_ZSCALE"];
  const Eigen::Vector3d off(v["CAL_MAG0_XOFF"], v["CAL_MAG0_YOFF"],
                            v["CAL_MAG0_ZOFF"]);
  // The plane's normal in the file's frame: S n_sensor, near z.
  const Eigen::Vector3d n(j["planar"]["turning_axis"][0].get<double>(),
                          j["planar"]["turning_axis"][1].get<double>(),
                          j["planar"]["turning_axis"][2].get<double>());
  const Eigen::Vector3d up = (s * n).normalized();
  const Eigen::Vector3d e1 =
      (Eigen::Vector3d::UnitX() - up * up.x()).normalized();
  const Eigen::Vector3d e2 = up.cross(e1);
  std::istringstream rows(testing::ReadText(dir / "rover.csv"));
  std::getline(rows, line);  // the header
  double first = 0.0;
  for (int i = 0; std::getline(rows, line); ++i) {
    Eigen::Vector3d b;
    std::sscanf(line.c_str(), "%lf,%lf,%lf", &b(0), &b(1), &b(2));
    const Eigen::Vector3d c = s * (b - off);
    EXPECT_NEAR(c.norm(), 0.483888, 1e-4);  // the model's F, to its digits
    const double heading =
        std::remainder(std::atan2(c.dot(e2), c.dot(e1)) + psi[i], 2.0 * kPi);
    if (i == 0) first = heading;
    EXPECT_NEAR(std::remainder(heading - first, 2.0 * kPi) * kRadToDeg, 0.0,
                1e-5)
        << "reading " << i;
  }
  // What the planar path does not take: several outputs it has no form for.
  const auto report =
      RunMagcal("calibrate '" + file + "'" + where +
                " --model planar --report '" + (dir / "rep").string() + "'");
  EXPECT_EQ(report.status, 2);
  EXPECT_NE(report.err.find("not built yet"), std::string::npos) << report.err;
}

}  // namespace
}  // namespace magcal
