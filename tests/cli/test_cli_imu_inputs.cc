// The joint fit's inputs beyond one row a pose (cli/commands/imu_input.h):
// a hand-held recording's still intervals (--static-detect), a PX4 log's
// magnetometer and accelerometer matched in time on them, a turntable's
// steps with both sensors, and an accelerometer mounted with its axes
// permuted (--accel-axes); and the errors that name what was expected.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "imu_test_util.h"
#include "magcal/calibration.h"
#include "magcal/flight_log.h"
#include "magcal/geomagnetic.h"
#include "magcal/imu_fit.h"
#include "magcal/simulator.h"
#include "magcal/units.h"
#include "test_util.h"

namespace magcal {
namespace {

using testing::ImuTestTruth;
using testing::SapLike;

// A hand-held recording of the SAP-like pair: each of `n` attitudes held
// for `hold` samples, then a smooth turn of `move` samples to the next
// (slerp with a smooth-step profile); per-sample white noise sa (g) and sm
// (uT).
struct Recording {
  std::vector<Eigen::Vector3d> a, b;
};

Recording Record(const ImuTestTruth& t, int n, int hold, int move, double sa,
                 double sm, std::uint64_t seed) {
  std::vector<Eigen::Matrix3d> attitudes;
  testing::ImuPoses(t, n, 0.0, 0.0, seed, &attitudes);
  std::mt19937_64 rng(seed + 1);
  std::normal_distribution<double> z(0.0, 1.0);
  Recording rec;
  const auto add = [&](const Eigen::Matrix3d& r) {
    rec.a.push_back(t.Accel(r) + sa * Eigen::Vector3d(z(rng), z(rng), z(rng)));
    rec.b.push_back(t.Mag(r) + sm * Eigen::Vector3d(z(rng), z(rng), z(rng)));
  };
  for (int k = 0; k < n; ++k) {
    for (int i = 0; i < hold; ++i) add(attitudes[k]);
    if (k + 1 == n) break;
    const Eigen::Quaterniond q0(attitudes[k]), q1(attitudes[k + 1]);
    for (int i = 1; i <= move; ++i) {
      const double s = static_cast<double>(i) / (move + 1);
      add(q0.slerp(s * s * (3.0 - 2.0 * s), q1).toRotationMatrix());
    }
  }
  return rec;
}

std::string RecordingCsv(const Recording& rec) {
  std::string csv = "bx,by,bz,ax,ay,az\n";
  char buf[200];
  for (std::size_t i = 0; i < rec.a.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  rec.b[i](0), rec.b[i](1), rec.b[i](2), rec.a[i](0),
                  rec.a[i](1), rec.a[i](2));
    csv += buf;
  }
  return csv;
}

// The rotation vector's error over its standard error, the dip's likewise.
void ExpectWithinTheStandardErrors(const nlohmann::json& j,
                                   const ImuTestTruth& t) {
  // Four ratios, each about N(0, 1) (t with 3N - 22 = 50 degrees of
  // freedom): beyond 4 with probability 2.5e-4 together.
  const Eigen::Vector3d truth = RotationVectorDeg(t.rotation);
  for (int k = 0; k < 3; ++k) {
    const double e =
        j["alignment"]["rotation_vector_deg"][k].get<double>() - truth(k);
    EXPECT_LT(
        std::abs(e /
                 j["alignment"]["rotation_vector_std_deg"][k].get<double>()),
        4.0)
        << k;
  }
  EXPECT_LT(std::abs((j["dip_deg"].get<double>() - t.dip_deg) /
                     j["dip_std_deg"].get<double>()),
            4.0);
}

TEST(CliImuInputs, AHandHeldRecordingsStillIntervalsAreThePoses) {
  const auto dir = testing::ScratchDir();
  const ImuTestTruth t = SapLike();
  // 24 positions of 300 samples, turns of 120: per-sample noise 5 mg and
  // 0.3 uT, so that an interval's mean has about 0.3 mg and 0.02 uT.
  const Recording rec = Record(t, 24, 300, 120, 0.005, 0.3, 7);
  testing::WriteText(dir / "rec.csv", RecordingCsv(rec));
  const auto run = testing::RunMagcal(
      "calibrate '" + (dir / "rec.csv").string() +
      "' --method imu --static-detect --field 48.5 --json '" +
      (dir / "out.json").string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_NE(run.out.find("each a still interval's means"), std::string::npos)
      << run.out;
  const nlohmann::json j =
      nlohmann::json::parse(testing::ReadText(dir / "out.json"));
  EXPECT_EQ(j["poses_from"], "intervals");
  EXPECT_EQ(j["poses"], 24);
  EXPECT_EQ(j["static_detect"]["intervals"], 24);
  ExpectWithinTheStandardErrors(j, t);
  // The noise is of one sample (a pose of weight 1): the intervals' means
  // weighted by their counts give back the per-sample noise, within the
  // estimate's scatter (about 1 / sqrt(2 * 50) = 10 %, so 40 % is 4 of it).
  EXPECT_NEAR(j["calibration"]["noise"].get<double>(), 0.3, 0.12);
  EXPECT_NEAR(j["accelerometer"]["noise"].get<double>(), 0.005, 0.002);
  // Without --static-detect every row is a pose: too many for the fit,
  // which says what to do (exit 3, no calibration).
  const auto rows = testing::RunMagcal(
      "calibrate '" + (dir / "rec.csv").string() + "' --method imu");
  EXPECT_EQ(rows.status, 3) << rows.err;
  EXPECT_NE(rows.out.find("too_many_poses"), std::string::npos) << rows.out;
  EXPECT_NE(rows.out.find("--static-detect"), std::string::npos) << rows.out;
}

TEST(CliImuInputs, APx4LogsMagnetometerAndAccelerometerAreMatchedInTime) {
  const auto dir = testing::ScratchDir();
  const ImuTestTruth t = SapLike();
  const Recording rec = Record(t, 24, 300, 120, 0.005, 0.3, 7);
  testing::WriteText(dir / "rec.csv", RecordingCsv(rec));
  {
    // PX4's units: gauss and m/s^2, at 100 Hz.
    std::ofstream out(dir / "rec.ulg", std::ios::binary);
    ULogWriter w(out, {}, 100.0, true);
    for (std::size_t i = 0; i < rec.a.size(); ++i) {
      Sample s;
      s.b = rec.b[i] / 100.0;
      w.Write(s, kStandardGravity * rec.a[i]);
    }
  }
  const auto log =
      testing::RunMagcal("calibrate '" + (dir / "rec.ulg").string() +
                         "' --method imu --field 0.485 -q "
                         "--json -");
  ASSERT_EQ(log.status, 0) << log.err;
  const auto csv = testing::RunMagcal(
      "calibrate '" + (dir / "rec.csv").string() +
      "' --method imu --static-detect --field 48.5 -q --json -");
  ASSERT_EQ(csv.status, 0) << csv.err;
  const nlohmann::json j = nlohmann::json::parse(log.out);
  const nlohmann::json c = nlohmann::json::parse(csv.out);
  EXPECT_EQ(j["poses_from"], "log_intervals");
  EXPECT_EQ(j["series"]["magnetometer"], "sensor_mag instance 0");
  EXPECT_EQ(j["series"]["accelerometer"], "sensor_accel instance 0");
  EXPECT_EQ(j["calibration"]["units"], "gauss");
  EXPECT_DOUBLE_EQ(j["accelerometer"]["gravity"].get<double>(),
                   kStandardGravity);
  EXPECT_DOUBLE_EQ(j["accelerometer"]["ms2_per_unit"].get<double>(), 1.0);
  // The same intervals as the CSV's (the log's floats differ from the CSV's
  // doubles by 1e-7 relative, far inside the noise).
  EXPECT_EQ(j["static_detect"]["intervals"], 24);
  EXPECT_EQ(j["static_detect"]["begin"], c["static_detect"]["begin"]);
  EXPECT_EQ(j["static_detect"]["samples"], c["static_detect"]["samples"]);
  // Hence the same calibration: M is unit-free (F and the readings scale
  // together), the offsets scale with the units; float rounding moves them
  // by about 1e-7 relative, the fit's answer by as little (1e-5 is 100x).
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(j["calibration"]["matrix"][r][k].get<double>(),
                  c["calibration"]["matrix"][r][k].get<double>(), 1e-5);
      EXPECT_NEAR(j["accelerometer"]["matrix"][r][k].get<double>(),
                  c["accelerometer"]["matrix"][r][k].get<double>(), 1e-5);
    }
    EXPECT_NEAR(100.0 * j["calibration"]["offset"][r].get<double>(),
                c["calibration"]["offset"][r].get<double>(), 1e-3);
    EXPECT_NEAR(
        j["accelerometer"]["offset"][r].get<double>() / kStandardGravity,
        c["accelerometer"]["offset"][r].get<double>(), 1e-5);
  }
  EXPECT_NEAR(j["dip_deg"].get<double>(), c["dip_deg"].get<double>(), 1e-4);
  ExpectWithinTheStandardErrors(j, t);
  // A log's accelerometer is in m/s^2: --accel-units g is refused.
  const auto g = testing::RunMagcal("calibrate '" + (dir / "rec.ulg").string() +
                                    "' --method imu --accel-units g -q");
  EXPECT_EQ(g.status, 1);
  EXPECT_NE(g.err.find("m/s^2, not g"), std::string::npos) << g.err;
  // --list shows the log's series, as the pipeline's does, in both
  // commands.
  for (const std::string command :
       {"calibrate '" + (dir / "rec.ulg").string() + "' --method imu --list",
        "imu '" + (dir / "rec.ulg").string() + "' --list"}) {
    const auto list = testing::RunMagcal(command);
    ASSERT_EQ(list.status, 0) << command << ": " << list.err;
    EXPECT_NE(list.out.find("sensor_accel"), std::string::npos) << list.out;
  }
  // A log's series are chosen by index, not named by columns; an
  // accelerometer series it does not have is named.
  const auto columns =
      testing::RunMagcal("calibrate '" + (dir / "rec.ulg").string() +
                         "' --method imu --accel-columns p,q,r -q");
  EXPECT_EQ(columns.status, 2);
  EXPECT_NE(columns.err.find("--accel-columns"), std::string::npos)
      << columns.err;
  const auto missing =
      testing::RunMagcal("calibrate '" + (dir / "rec.ulg").string() +
                         "' --method imu --accel-instance 3 -q");
  EXPECT_EQ(missing.status, 1);
  EXPECT_NE(missing.err.find("no accelerometer series 3"), std::string::npos)
      << missing.err;
}

TEST(CliImuInputs, ALogWithoutAnAccelerometerIsAnInputError) {
  const auto dir = testing::ScratchDir();
  {
    std::ofstream out(dir / "mag.ulg", std::ios::binary);
    ULogWriter w(out);
    for (int i = 0; i < 500; ++i) {
      Sample s;
      s.b = Eigen::Vector3d(0.2, -0.1, 0.4 + 1e-3 * i);
      w.Write(s);
    }
  }
  const auto run = testing::RunMagcal(
      "calibrate '" + (dir / "mag.ulg").string() + "' --method imu -q");
  EXPECT_EQ(run.status, 1);
  EXPECT_NE(run.err.find("mag.ulg"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("no accelerometer series"), std::string::npos)
      << run.err;
  EXPECT_NE(run.err.find("--list"), std::string::npos) << run.err;
}

TEST(CliImuInputs, ATurntablesStepsWithBothSensorsAreThePoses) {
  const auto dir = testing::ScratchDir();
  const ImuTestTruth t = SapLike();
  // The fixture tilted (an axis not along a principal direction of the
  // world: east-west alone leaves the dip undetermined, docs/MATH.md
  // 10.6), turned about each of its axes in 30 deg steps, 5 rows a step.
  const Eigen::Matrix3d tilt =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, 0.8, -0.5).normalized())
          .toRotationMatrix();
  std::mt19937_64 rng(23);
  std::normal_distribution<double> z(0.0, 1.0);
  std::string csv = "sweep,angle_deg,bx,by,bz,ax,ay,az\n";
  std::vector<ImuPose> means;
  char buf[240];
  for (int axis = 0; axis < 3; ++axis) {
    for (int step = 0; step < 12; ++step) {
      const double angle = 30.0 * step;
      const Eigen::Matrix3d r =
          (tilt *
           Eigen::AngleAxisd(angle * kDegToRad, Eigen::Vector3d::Unit(axis)))
              .transpose();
      ImuPose mean;
      mean.weight = 5.0;
      for (int row = 0; row < 5; ++row) {
        const Eigen::Vector3d a =
            t.Accel(r) + 0.003 * Eigen::Vector3d(z(rng), z(rng), z(rng));
        const Eigen::Vector3d b =
            t.Mag(r) + 0.2 * Eigen::Vector3d(z(rng), z(rng), z(rng));
        std::snprintf(buf, sizeof buf,
                      "%c,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                      "xyz"[axis], angle, b(0), b(1), b(2), a(0), a(1), a(2));
        csv += buf;
        mean.a += a / 5.0;
        mean.b += b / 5.0;
      }
      means.push_back(mean);
    }
  }
  testing::WriteText(dir / "turntable.csv", csv);
  const auto run =
      testing::RunMagcal("calibrate '" + (dir / "turntable.csv").string() +
                         "' --method imu --field 48.5 -q "
                         "--json -");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  EXPECT_EQ(j["poses_from"], "steps");
  EXPECT_EQ(j["poses"], 36);
  // The library's fit of the steps' means, each of weight 5: the same to
  // the rounding of the means (Welford's against a sum: 1e-15 relative).
  ImuFitOptions o;
  o.field_magnitude = 48.5;
  const ImuFitResult r = FitImu(means, o);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.message;
  for (int row = 0; row < 3; ++row) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(j["calibration"]["matrix"][row][k].get<double>(),
                  r.magnetometer.matrix(row, k), 1e-9);
      EXPECT_NEAR(j["accelerometer"]["matrix"][row][k].get<double>(),
                  r.accelerometer.matrix(row, k), 1e-9);
    }
  }
  EXPECT_NEAR(j["calibration"]["noise"].get<double>(), r.mag_noise, 1e-9);
  ExpectWithinTheStandardErrors(j, t);
  // A step whose accelerometer rows differ from the field's (an empty
  // accelerometer field) is named by its line.
  testing::WriteText(dir / "short.csv", csv.substr(0, csv.find('\n') + 1) +
                                            "x,0,1,2,3,0.1,0.2,0.9\n"
                                            "x,0,1,2,3,0.1,0.2,\n");
  const auto mismatch = testing::RunMagcal(
      "calibrate '" + (dir / "short.csv").string() + "' --method imu -q");
  EXPECT_EQ(mismatch.status, 1);
  EXPECT_NE(mismatch.err.find("short.csv:3"), std::string::npos)
      << mismatch.err;
  // Steps are the positions already.
  const auto detect =
      testing::RunMagcal("calibrate '" + (dir / "turntable.csv").string() +
                         "' --method imu --static-detect -q");
  EXPECT_EQ(detect.status, 2);
  EXPECT_NE(detect.err.find("--static-detect"), std::string::npos)
      << detect.err;
}

TEST(CliImuInputs, TheAccelerometersUnitsAreReadFromItsColumnsNames) {
  // The same poses with the accelerometer in m/s^2, its columns named so:
  // |g| 9.80665 without --accel-units, the same magnetometer calibration
  // (the accelerometer's M is unit-free, its offset scaled).
  const auto dir = testing::ScratchDir();
  const std::vector<ImuPose> poses =
      testing::ImuPoses(SapLike(), 24, 0.001, 0.05, 41);
  std::string g = "bx,by,bz,ax_g,ay_g,az_g\n",
              ms2 =
                  "bx,by,bz,Accel X (m/s^2),Accel Y (m/s^2),Accel Z (m/s^2)\n";
  char buf[200];
  for (const ImuPose& p : poses) {
    std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  p.b(0), p.b(1), p.b(2), p.a(0), p.a(1), p.a(2));
    g += buf;
    const Eigen::Vector3d a = kStandardGravity * p.a;
    std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  p.b(0), p.b(1), p.b(2), a(0), a(1), a(2));
    ms2 += buf;
  }
  testing::WriteText(dir / "g.csv", g);
  testing::WriteText(dir / "ms2.csv", ms2);
  const auto in_g = testing::RunMagcal(
      "calibrate '" + (dir / "g.csv").string() +
      "' --method imu --accel-columns ax_g,ay_g,az_g -q --json -");
  const auto in_ms2 = testing::RunMagcal(
      "calibrate '" + (dir / "ms2.csv").string() +
      "' --method imu --accel-columns 'Accel X (m/s^2),Accel Y (m/s^2),Accel Z "
      "(m/s^2)' -q --json -");
  ASSERT_EQ(in_g.status, 0) << in_g.err;
  ASSERT_EQ(in_ms2.status, 0) << in_ms2.err;
  const nlohmann::json a = nlohmann::json::parse(in_g.out),
                       b = nlohmann::json::parse(in_ms2.out);
  EXPECT_EQ(a["accelerometer"]["units"], "g");
  EXPECT_EQ(b["accelerometer"]["units"], "m/s2");
  EXPECT_EQ(b["accelerometer"]["gravity"], kStandardGravity);
  EXPECT_EQ(b["accelerometer"]["ms2_per_unit"], 1.0);
  // The same fit: its residuals scale with the units (1e-9 relative is
  // the solver's tolerance, 1e-7 a hundred of it).
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(b["calibration"]["matrix"][r][k].get<double>(),
                  a["calibration"]["matrix"][r][k].get<double>(), 1e-7);
    }
    EXPECT_NEAR(
        b["accelerometer"]["offset"][r].get<double>() / kStandardGravity,
        a["accelerometer"]["offset"][r].get<double>(), 1e-7);
  }
}

TEST(CliImuInputs, ColumnNamesThatDoNotSayGOrMs2AreNotTakenForThem) {
  // A name whose last token is not a unit says nothing (g, the CSV
  // default); a unit of acceleration other than g and m/s^2 is a usage
  // error naming --accel-units; --gravity overrides the names.
  const auto dir = testing::ScratchDir();
  std::string rows;
  char buf[200];
  for (const ImuPose& p : testing::ImuPoses(SapLike(), 24, 0.001, 0.05, 41)) {
    std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  p.b(0), p.b(1), p.b(2), p.a(0), p.a(1), p.a(2));
    rows += buf;
  }
  const auto run = [&](const std::string& names, const std::string& extra) {
    testing::WriteText(dir / "n.csv", "bx,by,bz," + names + "\n" + rows);
    return testing::RunMagcal("calibrate '" + (dir / "n.csv").string() +
                              "' --method imu --accel-columns '" + names +
                              "' -q --json -" + extra);
  };
  for (const char* names : {"ax_rms2,ay_rms2,az_rms2", "amag_x,amag_y,amag_z",
                            "ax_avg,ay_avg,az_avg"}) {
    const auto r = run(names, "");
    ASSERT_EQ(r.status, 0) << names << ": " << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["accelerometer"]["units"], "g") << names;
    EXPECT_EQ(j["accelerometer"]["gravity"], 1.0) << names;
  }
  for (const char* names :
       {"ax (mg),ay (mg),az (mg)", "ax (cm/s^2),ay (cm/s^2),az (cm/s^2)"}) {
    const auto r = run(names, "");
    EXPECT_EQ(r.status, 2) << names << ": " << r.out;
    EXPECT_NE(r.err.find("--accel-units"), std::string::npos) << r.err;
  }
  const auto given = run("ax (mg),ay (mg),az (mg)", " --gravity 1000");
  ASSERT_EQ(given.status, 0) << given.err;
  EXPECT_EQ(nlohmann::json::parse(given.out)["accelerometer"]["gravity"],
            1000.0);
}

TEST(CliImuInputs, AnAccelerometerMountedRotatedIsNamedByAccelAxes) {
  const auto dir = testing::ScratchDir();
  const std::vector<ImuPose> poses =
      testing::ImuPoses(SapLike(), 24, 0.001, 0.05, 41);
  // The accelerometer's columns as recorded: its x is the body's y, its y
  // the body's x, its z the body's -z; --accel-axes +y+x-z maps them back.
  std::string csv = "bx,by,bz,ax,ay,az\n";
  char buf[200];
  for (const ImuPose& p : poses) {
    std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  p.b(0), p.b(1), p.b(2), p.a(1), p.a(0), -p.a(2));
    csv += buf;
  }
  testing::WriteText(dir / "rotated.csv", csv);
  const std::string base = "calibrate '" + (dir / "rotated.csv").string() +
                           "' --method imu --accel-axes +y+x-z --units uT";
  const auto run = testing::RunMagcal(base + " -q --json -");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  const ImuFitResult r = FitImu(poses);
  ASSERT_TRUE(r.IsSolutionUsable());
  for (int row = 0; row < 3; ++row) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(j["calibration"]["matrix"][row][k].get<double>(),
                  r.magnetometer.matrix(row, k), 1e-9);
    }
  }
  EXPECT_EQ(j["accelerometer"]["axes"], "+y+x-z");
  // MATLAB's A_acc and b_acc calibrate the readings as recorded,
  // G = (D - b_acc) A_acc with D = P^T a the row of the file.
  const auto matlab = testing::RunMagcal(base + " -q --export matlab");
  ASSERT_EQ(matlab.status, 0) << matlab.err;
  const std::vector<double> aa = testing::MatlabArray(matlab.out, "A_acc"),
                            ba = testing::MatlabArray(matlab.out, "b_acc");
  ASSERT_EQ(aa.size(), 9u) << matlab.out;
  ASSERT_EQ(ba.size(), 3u) << matlab.out;
  Eigen::Matrix3d a_acc;
  for (int k = 0; k < 9; ++k) a_acc(k / 3, k % 3) = aa[k];
  const Eigen::RowVector3d d(poses[4].a(1), poses[4].a(0), -poses[4].a(2));
  const Eigen::RowVector3d g =
      (d - Eigen::RowVector3d(ba[0], ba[1], ba[2])) * a_acc;
  // 17 digits in the file: 1e-12 of |g| = 1.
  EXPECT_LE((g.transpose() - r.accelerometer.Apply(poses[4].a)).norm(), 1e-12);
  // PX4 calibrates its accelerometer in the axes of its own rotation
  // parameters: refused, naming the option.
  const auto px4 = testing::RunMagcal(base + " -q --export px4");
  EXPECT_EQ(px4.status, 2);
  EXPECT_NE(px4.err.find("--accel-axes"), std::string::npos) << px4.err;
  // The export's JSON says the readings' axes (recorded_axes): read back,
  // it gives the same MATLAB file, and PX4 is refused from it too.
  const auto json =
      testing::RunMagcal(base + " -q --export json --export-file '" +
                         (dir / "e.json").string() + "'");
  ASSERT_EQ(json.status, 0) << json.err;
  EXPECT_EQ(nlohmann::json::parse(testing::ReadText(
                dir / "e.json"))["accelerometer"]["recorded_axes"],
            "+y+x-z");
  const auto again = testing::RunMagcal("export '" + (dir / "e.json").string() +
                                        "' --format matlab");
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_EQ(again.out.substr(again.out.find("A_acc")),
            matlab.out.substr(matlab.out.find("A_acc")));
  const auto px4_again = testing::RunMagcal(
      "export '" + (dir / "e.json").string() + "' --format px4");
  EXPECT_EQ(px4_again.status, 2) << px4_again.out;
  EXPECT_NE(px4_again.err.find("--accel-axes"), std::string::npos)
      << px4_again.err;
  // A CSV file's columns are named; a log's --instance is not its option.
  const auto instance = testing::RunMagcal(base + " -q --instance 1");
  EXPECT_EQ(instance.status, 2);
  EXPECT_NE(instance.err.find("--instance"), std::string::npos) << instance.err;
  // Each axis once.
  const auto bad =
      testing::RunMagcal("calibrate '" + (dir / "rotated.csv").string() +
                         "' --method imu --accel-axes +x+x-z -q");
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("--accel-axes"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("+x+x-z"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace magcal

// The field from the World Magnetic Model at the log's GPS ------------------

namespace magcal {
namespace {

// Trondheim on 2026-04-20, as a PX4 log's receiver reports it.
GpsFix TrondheimFix(double t_s) {
  GpsFix f;
  f.t_s = t_s;
  f.latitude_deg = 63.4170506;
  f.longitude_deg = 10.4082199;
  f.height_km = 0.1038885;
  f.utc_year = DecimalYear(2026, 4, 20);
  f.fix_type = 3;
  return f;
}

// The joint fit of a log with GPS: F from the model in the log's gauss, and
// the fitted dip against the model's inclination. The poses are simulated
// in the model's own field there, so the two agree within the dip's
// standard error (3 sigma).
TEST(CliImuInputs, ALogsGpsGivesTheFieldAndTheInclinationToCompare) {
  const auto dir = testing::ScratchDir();
  const GpsFix fix = TrondheimFix(0.5);
  const EarthField earth = WorldMagneticModel(
      {fix.latitude_deg, fix.longitude_deg, fix.height_km}, fix.utc_year);
  ImuTestTruth t = SapLike();
  t.field = earth.total_nt / 1e3;  // uT
  t.dip_deg = earth.inclination_deg;
  const Recording rec = Record(t, 24, 300, 120, 0.005, 0.3, 11);
  {
    std::ofstream out(dir / "gps.ulg", std::ios::binary);
    ULogWriter w(out, {}, 100.0, true, true);
    w.WriteGps(fix);
    for (std::size_t i = 0; i < rec.a.size(); ++i) {
      Sample s;
      s.b = rec.b[i] / 100.0;  // gauss
      w.Write(s, kStandardGravity * rec.a[i]);
    }
  }
  const auto run = testing::RunMagcal(
      "calibrate '" + (dir / "gps.ulg").string() + "' --method imu --json -");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  const nlohmann::json& s = j["field_source"];
  EXPECT_EQ(s["from"], "world_magnetic_model");
  EXPECT_EQ(s["position_from"], "gps");
  EXPECT_EQ(s["date_from"], "gps");
  EXPECT_EQ(s["fixes"], 1);
  EXPECT_NEAR(s["year"].get<double>(), fix.utc_year, 1e-12);
  // The position as logged: 1e-7 deg, the height to the mm.
  EXPECT_NEAR(s["latitude_deg"].get<double>(), fix.latitude_deg, 0.5e-7);
  EXPECT_NEAR(s["longitude_deg"].get<double>(), fix.longitude_deg, 0.5e-7);
  EXPECT_NEAR(s["height_km"].get<double>(), fix.height_km, 1e-6);
  const EarthField logged = WorldMagneticModel(
      {s["latitude_deg"].get<double>(), s["longitude_deg"].get<double>(),
       s["height_km"].get<double>()},
      s["year"].get<double>());
  EXPECT_EQ(s["total_nt"].get<double>(), logged.total_nt);
  EXPECT_DOUBLE_EQ(j["calibration"]["field"].get<double>(),
                   logged.total_nt * 1e-5);
  EXPECT_EQ(j["calibration"]["field_given"], true);
  EXPECT_LT(std::abs(s["dip_minus_inclination_deg"].get<double>()),
            3.0 * j["dip_std_deg"].get<double>());
  EXPECT_NE(run.err.find("from the World Magnetic Model"), std::string::npos)
      << run.err;
  EXPECT_NE(run.err.find("the fitted dip"), std::string::npos) << run.err;
  // --field overrides the model: no field_source.
  const auto given =
      testing::RunMagcal("calibrate '" + (dir / "gps.ulg").string() +
                         "' --method imu --field 0.5 -q --json -");
  ASSERT_EQ(given.status, 0) << given.err;
  const nlohmann::json g = nlohmann::json::parse(given.out);
  EXPECT_FALSE(g.contains("field_source"));
  EXPECT_EQ(g["calibration"]["field"], 0.5);
}

// The norm fit of a log with GPS takes F from the model; one whose GPS date
// lies outside the model gets a warning and F = 1, not a field from a model
// that does not hold then.
TEST(CliFieldSource, TheNormFitTakesFFromTheLogsGpsWhenTheModelHolds) {
  const auto dir = testing::ScratchDir();
  SensorModel sensor = testing::NonDiagonalSensor();
  sensor.noise = Eigen::Vector3d::Constant(0.002);
  for (double year : {DecimalYear(2026, 4, 20), 2021.302}) {
    GpsFix fix = TrondheimFix(0.25);
    fix.utc_year = year;
    const double f_gauss =
        year >= 2025.0
            ? WorldMagneticModel(
                  {fix.latitude_deg, fix.longitude_deg, fix.height_km}, year)
                      .total_nt *
                  1e-5
            : 0.52;
    const Dataset data = SimulateFreeRotation(sensor, f_gauss, 2000, 5);
    const std::string path = (dir / "mag.ulg").string();
    {
      std::ofstream out(path, std::ios::binary);
      ULogWriter w(out, {}, 100.0, false, true);
      w.WriteGps(fix);
      for (const Sample& s : data.samples) w.Write(s);
    }
    const auto run = testing::RunMagcal("calibrate '" + path + "' --json -");
    ASSERT_EQ(run.status, 0) << run.err;
    const nlohmann::json j = nlohmann::json::parse(run.out);
    const nlohmann::json& s = j["field_source"];
    if (year >= 2025.0) {
      EXPECT_EQ(s["from"], "world_magnetic_model");
      // The model at the position as logged (1e-7 deg, mm) moves F by
      // less than 1e-9 of it.
      EXPECT_NEAR(j["calibration"]["field"].get<double>(), f_gauss,
                  1e-9 * f_gauss);
      EXPECT_EQ(s["units"], "gauss");
    } else {
      EXPECT_TRUE(s["from"].is_null());
      EXPECT_NE(s["reason"].get<std::string>().find("[2025.0, 2030.0)"),
                std::string::npos);
      bool warned = false;
      for (const auto& c : j["warning_codes"])
        warned |= c == "field_not_from_model";
      EXPECT_TRUE(warned) << j["warning_codes"].dump();
      EXPECT_TRUE(j["calibration"]["field"].is_null());  // F = 1, relative
      EXPECT_NE(run.err.find("--date"), std::string::npos) << run.err;
    }
  }
  // --date puts the model on another day, for a log out of its years.
  const auto dated =
      testing::RunMagcal("calibrate '" + (dir / "mag.ulg").string() +
                         "' --date 2025-06-01 -q --json -");
  ASSERT_EQ(dated.status, 0) << dated.err;
  const nlohmann::json d = nlohmann::json::parse(dated.out);
  EXPECT_EQ(d["field_source"]["date_from"], "--date");
  EXPECT_NEAR(d["field_source"]["year"].get<double>(), DecimalYear(2025, 6, 1),
              1e-12);
}

TEST(CliFieldSource, LocationOnACsvNeedsItsUnitsAndIsCheckedLikeFields) {
  const auto dir = testing::ScratchDir();
  const EarthField earth = WorldMagneticModel({-37.8, 144.9, 0.03}, 2026.5);
  const Dataset data = SimulateFreeRotation(testing::NonDiagonalSensor(),
                                            earth.total_nt / 1e3, 500, 9);
  std::string csv = "bx,by,bz\n";
  char buf[128];
  for (const Sample& s : data.samples) {
    std::snprintf(buf, sizeof buf, "%.12g,%.12g,%.12g\n", s.b(0), s.b(1),
                  s.b(2));
    csv += buf;
  }
  testing::WriteText(dir / "m.csv", csv);
  const std::string file = "'" + (dir / "m.csv").string() + "'";
  const auto run = testing::RunMagcal(
      "calibrate " + file +
      " --units uT --location=-37.8,144.9,0.03 --date 2026.5 -q --json -");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  EXPECT_EQ(j["field_source"]["position_from"], "--location");
  EXPECT_NEAR(j["calibration"]["field"].get<double>(), earth.total_nt / 1e3,
              1e-9);
  struct Case {
    std::string args, says;
  } cases[] = {
      {" --location=-37.8,144.9 -q", "needs --units"},
      {" --units uT --location 91,0 -q", "latitude 91"},
      {" --units uT --location 48,11 --date 2031.0 -q", "[2025.0, 2030.0)"},
      {" --units uT --location 48 -q", "LAT,LON[,HEIGHT_KM]"},
  };
  for (const Case& c : cases) {
    const auto bad = testing::RunMagcal("calibrate " + file + c.args);
    EXPECT_EQ(bad.status, 2) << c.args << "\n" << bad.err;
    EXPECT_NE(bad.err.find(c.says), std::string::npos) << c.args << "\n"
                                                       << bad.err;
  }
}

}  // namespace
}  // namespace magcal
