// The joint magnetometer-accelerometer fit on real instruments: the nine
// SAP5 cave-survey devices of tests/data/sap5-survey-instruments (24 paired
// shots each; shots 8-15 and 16-23 two rolls about the laser axis +Y). A
// good calibration of both sensors and their rotation keeps the dip the
// same over all 24 shots and the azimuth of +Y the same within each roll;
// each device's own stored calibration is the reference to meet.
// Measured (this test prints the table): the dip's spread is smaller than
// with the stored calibration on all nine; the laser's azimuth spread is
// smaller in the second roll on seven, larger in the first on eight (see
// below).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <vector>

#include "magcal/csv.h"
#include "magcal/fit.h"
#include "magcal/imu_fit.h"
#include "magcal/units.h"
#include "test_util.h"

namespace magcal {
namespace {

struct Device {
  std::vector<ImuPose> shots;
  Calibration mag, accel;  // the device's own: calibrated = A (raw + b)
};

// The first 3 n finite values of `flat` as n vectors.
std::vector<Eigen::Vector3d> Vectors(const nlohmann::json& flat,
                                     std::size_t n) {
  std::vector<double> v;
  for (const nlohmann::json& x : flat) {
    if (x.is_number()) v.push_back(x.get<double>());
  }
  std::vector<Eigen::Vector3d> out;
  for (std::size_t i = 0; i < n && 3 * i + 2 < v.size(); ++i) {
    out.emplace_back(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
  }
  return out;
}

// calibrated = A (raw + b) as M (raw - o): M = A, o = -b.
Calibration Stored(const nlohmann::json& c) {
  Calibration cal;
  for (int k = 0; k < 9; ++k) cal.matrix(k / 3, k % 3) = c[k].get<double>();
  for (int j = 0; j < 3; ++j) cal.offset(j) = -c[9 + j].get<double>();
  return cal;
}

Device ReadDevice(const std::string& path) {
  // The files write NaN, which JSON does not have: read as null.
  const std::string text = std::regex_replace(testing::ReadText(path),
                                              std::regex("\\bNaN\\b"), "null");
  const nlohmann::json j = nlohmann::json::parse(text);
  Device d;
  const std::vector<Eigen::Vector3d> b = Vectors(j["shots"]["mag"], 24);
  const std::vector<Eigen::Vector3d> a = Vectors(j["shots"]["grav"], 24);
  for (std::size_t i = 0; i < b.size() && i < a.size(); ++i) {
    ImuPose p;
    p.b = b[i];
    // shots.grav is the gravity vector (+1 g pointing down: the dip comes
    // out at -66.7 deg as read, +66.7 negated, as at the devices' northern
    // sites); the fit wants the specific force, +1 g up.
    p.a = -a[i];
    d.shots.push_back(p);
  }
  d.mag = Stored(j["conf"]["calib"]["mag"]);
  // The stored calibration of the readings as they are, for the negated
  // ones: A (raw + b) = (-A) (-raw - b).
  d.accel = Stored(j["conf"]["calib"]["accel"]);
  d.accel.matrix = -d.accel.matrix;
  d.accel.offset = -d.accel.offset;
  return d;
}

// The dip's spread over the shots and the circular spread of the +Y axis'
// azimuth within each roll, deg, under the two calibrations.
struct Spreads {
  double dip = 0.0, roll1 = 0.0, roll2 = 0.0;
};

double Std(const std::vector<double>& x) {
  double m = 0.0, s = 0.0;
  for (double v : x) m += v / static_cast<double>(x.size());
  for (double v : x) s += (v - m) * (v - m);
  return std::sqrt(s / static_cast<double>(x.size() - 1));
}

// Circular standard deviation sqrt(-2 ln R) of angles (rad), in deg.
double CircularStd(const std::vector<double>& angles) {
  double c = 0.0, s = 0.0;
  for (double t : angles) {
    c += std::cos(t) / static_cast<double>(angles.size());
    s += std::sin(t) / static_cast<double>(angles.size());
  }
  return std::sqrt(-2.0 * std::log(std::hypot(c, s))) * kRadToDeg;
}

Spreads SpreadsOf(const Device& d, const Calibration& mag,
                  const Calibration& accel) {
  std::vector<double> dips, az1, az2;
  for (std::size_t i = 0; i < d.shots.size(); ++i) {
    const Eigen::Vector3d g = accel.Apply(d.shots[i].a).normalized();
    const Eigen::Vector3d b = mag.Apply(d.shots[i].b).normalized();
    dips.push_back(std::asin(std::abs(g.dot(b))) * kRadToDeg);
    // Horizontal east and north in the body frame; the azimuth of +Y.
    const Eigen::Vector3d east = b.cross(g).normalized();
    const Eigen::Vector3d north = g.cross(east).normalized();
    const Eigen::Vector3d y = Eigen::Vector3d::UnitY();
    const double az = std::atan2(y.dot(east), y.dot(north));
    if (i >= 8 && i < 16) az1.push_back(az);
    if (i >= 16 && i < 24) az2.push_back(az);
  }
  return {Std(dips), CircularStd(az1), CircularStd(az2)};
}

TEST(ImuRealData, SapInstrumentsKeepTheDipAndTheLaserAzimuth) {
  const char* devices[] = {"ab", "ai", "bh",  "bi", "ee",
                           "fb", "hj", "hj2", "jd"};
  std::printf(
      "device | dip std: stored, magcal | laser azimuth spread roll 1: stored "
      "(its +Y), "
      "magcal (fitted laser) | "
      "roll 2: stored, magcal | magcal rotation to the accelerometer (deg) | "
      "predicted level "
      "heading error RMS (deg)\n");
  for (const char* name : devices) {
    const Device d = ReadDevice(testing::RealDataPath(
        std::string("sap5-survey-instruments/") + name + ".json"));
    ASSERT_EQ(d.shots.size(), 24u) << name;
    // Shots 8-15 and 16-23 point the laser (+Y, nominally) at one target
    // each: the fit holds its direction within each roll.
    std::vector<std::vector<std::size_t>> rolls(2);
    for (std::size_t i = 8; i < 24; ++i) rolls[i < 16 ? 0 : 1].push_back(i);
    ImuFitOptions o;
    o.gravity = 1.0;  // g
    o.pointing_groups = rolls;
    o.pointing_axis = Eigen::Vector3d::UnitY();
    const ImuFitResult r = FitImu(d.shots, o);
    ASSERT_TRUE(r.IsSolutionUsable())
        << name << ": " << ToString(r.status) << ": " << r.message;
    const Spreads stored = SpreadsOf(d, d.mag, d.accel);
    Spreads ours = SpreadsOf(d, r.magnetometer, r.accelerometer);
    // The fitted laser's azimuth in each roll, from each shot's own
    // readings (what the device computes), as the stored calibration's.
    auto roll_spreads = [&](const ImuFitResult& fit,
                            const Eigen::Vector3d& laser, double* s1,
                            double* s2) {
      std::vector<double> az[2];
      for (int g = 0; g < 2; ++g) {
        for (std::size_t i : rolls[g]) {
          const AxisDirection dir =
              AxisDirectionOf(fit.accelerometer, fit.magnetometer, d.shots[i].a,
                              d.shots[i].b, laser);
          az[g].push_back(dir.azimuth_deg * kDegToRad);
        }
      }
      *s1 = CircularStd(az[0]);
      *s2 = CircularStd(az[1]);
    };
    roll_spreads(r, r.pointing_axis, &ours.roll1, &ours.roll2);
    // The same without the constraint: the free fit, its laser from its
    // attitudes afterwards.
    ImuFitOptions free_options = o;
    free_options.pointing_groups.clear();
    const ImuFitResult free_fit = FitImu(d.shots, free_options);
    ASSERT_TRUE(free_fit.IsSolutionUsable()) << name;
    Spreads free = SpreadsOf(d, free_fit.magnetometer, free_fit.accelerometer);
    roll_spreads(free_fit,
                 FitPointingAxis(free_fit, rolls, Eigen::Vector3d::UnitY()),
                 &free.roll1, &free.roll2);
    std::printf(
        "%s | %.2f, %.2f | %.2f, %.2f | %.2f, %.2f | %.2f +- %.2f | %.2f | "
        "laser %.2f +- %.2f deg off +Y | noise %.3f uT, %.2f mg | free fit: "
        "dip %.2f, rolls %.2f, %.2f\n",
        name, stored.dip, ours.dip, stored.roll1, ours.roll1, stored.roll2,
        ours.roll2, r.alignment_angle_deg, r.alignment_std_deg.norm(),
        r.heading_error_rms_deg, r.pointing_axis_angle_deg,
        r.pointing_axis_std_deg, r.mag_noise, 1e3 * r.accel_noise, free.dip,
        free.roll1, free.roll2);
    // Measured (deg): the dip's spread 0.17-0.29 against the stored
    // calibration's 0.26-1.10, smaller on all nine. The fitted laser's
    // azimuth spread in the first roll 0.15-0.31 against the stored
    // 0.08-0.35: larger on eight of nine, so the target is not met
    // there (the stored calibration aligns its laser on that roll: for it
    // roll 1 is in-sample; held out below). In the second roll 0.24-0.59
    // against 0.23-0.75: smaller on seven. Holding the rolls' target in the
    // fit lowers the two rolls' spreads summed on all nine against the free
    // fit's (0.14-0.45 and 0.27-0.66), at the same dip spread.
    EXPECT_LT(ours.roll1 + ours.roll2, free.roll1 + free.roll2) << name;
    EXPECT_LE(ours.dip, stored.dip) << name;
    // Held out: fitted on the 8 spread shots and one roll (held), the other
    // roll's azimuth spread under that fit's laser. The device's own
    // calibration aligns its laser on roll 1's shots (the SAP5 firmware's
    // align_laser), so its roll 1 is in-sample and only its roll 2 compares
    // with these.
    double held_out[2] = {0.0, 0.0};
    for (int a = 0; a < 2; ++a) {
      std::vector<ImuPose> shots(d.shots.begin(), d.shots.begin() + 8);
      ImuFitOptions h = o;
      h.pointing_groups = {{}};
      for (std::size_t i : rolls[a]) {
        h.pointing_groups[0].push_back(shots.size());
        shots.push_back(d.shots[i]);
      }
      const ImuFitResult fit = FitImu(shots, h);
      ASSERT_TRUE(fit.IsSolutionUsable()) << name << ": " << fit.message;
      std::vector<double> az;
      for (std::size_t i : rolls[1 - a]) {
        az.push_back(AxisDirectionOf(fit.accelerometer, fit.magnetometer,
                                     d.shots[i].a, d.shots[i].b,
                                     fit.pointing_axis)
                         .azimuth_deg *
                     kDegToRad);
      }
      held_out[1 - a] = CircularStd(az);
    }
    // Measured: roll 1 0.16-0.38, roll 2 0.28-0.83; the stored roll 2
    // (held out for its alignment) is below the latter on six of nine
    // (bench/README.md).
    std::printf(
        "%s held out: roll 1 %.2f (fit on spread + roll 2), roll 2 "
        "%.2f (fit on spread + roll 1)\n",
        name, held_out[0], held_out[1]);
  }
}

// The dip of each row: the angle of the field below the plane normal to up.
std::vector<double> Dips(const std::vector<Eigen::Vector3d>& up,
                         const std::vector<Eigen::Vector3d>& field) {
  std::vector<double> d;
  for (std::size_t i = 0; i < up.size(); ++i) {
    d.push_back(
        std::asin(std::max(
            -1.0, std::min(1.0, -up[i].dot(field[i]) /
                                    (up[i].norm() * field[i].norm())))) *
        kRadToDeg);
  }
  return d;
}

// One sensor's columns of a CSV file, every row.
std::vector<Eigen::Vector3d> Columns(const std::string& path,
                                     const std::array<std::string, 3>& names) {
  ReadOptions o;
  o.field_columns = names;
  o.binning = Binning::kOff;
  const Dataset d = ReadCsv(path, o);
  std::vector<Eigen::Vector3d> out;
  for (const Sample& s : d.samples) out.push_back(s.b);
  return out;
}

TEST(ImuRealData, ATumbledImuKeepsItsDipAfterTheJointFit) {
  // accmag-ck-explorer: an IMU tumbled by hand, 12,000 rows of ax..az (g,
  // the gravity vector: negated to the specific force) and mx..mz, sampled
  // together. The fit takes every 60th row as a pose (200; the rows are
  // not static, so each holds some motion); the dip of all 12,000 rows
  // before (raw readings) and after (both sensors calibrated by the joint
  // fit), against each sensor's own norm fit without their rotation.
  // Measured: 31.1 deg raw, 3.05 with the norm fits, 2.89 after the joint
  // fit (the tumbling's acceleration, 4.4
  // % of g in the calibrated accelerometer's norm, is what is left).
  const std::string path =
      testing::RealDataPath("accmag-ck-explorer/acc_mag_log.csv");
  std::vector<Eigen::Vector3d> a = Columns(path, {"ax", "ay", "az"});
  const std::vector<Eigen::Vector3d> m = Columns(path, {"mx", "my", "mz"});
  ASSERT_EQ(a.size(), 12000u);
  ASSERT_EQ(m.size(), a.size());
  for (Eigen::Vector3d& v : a) v = -v;
  std::vector<ImuPose> poses;
  for (std::size_t i = 0; i < a.size(); i += 60) {
    ImuPose p;
    p.a = a[i];
    p.b = m[i];
    poses.push_back(p);
  }
  const ImuFitResult r = FitImu(poses);
  ASSERT_TRUE(r.IsSolutionUsable()) << ToString(r.status) << ": " << r.message;
  std::vector<Eigen::Vector3d> up, field;
  for (std::size_t i = 0; i < a.size(); ++i) {
    up.push_back(r.accelerometer.Apply(a[i]));
    field.push_back(r.magnetometer.Apply(m[i]));
  }
  const double raw = Std(Dips(a, m)), after = Std(Dips(up, field));
  // Each sensor's own norm fit, no rotation between them.
  auto norm_fit = [](const std::vector<Eigen::Vector3d>& v) {
    Dataset d;
    for (const Eigen::Vector3d& x : v) {
      Sample s;
      s.b = x;
      d.samples.push_back(s);
    }
    d.kind = DataKind::kFreeRotation;
    FitOptions o;
    o.bias_correction = BiasCorrection::kNone;
    return FitCalibration(d, o);
  };
  const FitResult fa = norm_fit(a), fm = norm_fit(m);
  ASSERT_TRUE(fa.IsSolutionUsable() && fm.IsSolutionUsable());
  std::vector<Eigen::Vector3d> up0, field0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    up0.push_back(fa.calibration.Apply(a[i]));
    field0.push_back(fm.calibration.Apply(m[i]));
  }
  const double norm_only = Std(Dips(up0, field0));
  std::printf(
      "accmag-ck-explorer: dip std raw %.2f deg, norm fits %.3f, joint fit "
      "%.3f (dip %.2f +- %.3f deg, rotation %.2f deg)\n",
      raw, norm_only, after, r.dip_deg, r.dip_std_deg, r.alignment_angle_deg);
  EXPECT_LT(after, 0.15 * raw);
  EXPECT_LT(after, norm_only);
}

}  // namespace
}  // namespace magcal
