// The firmware export (magcal/firmware_export.h): each format read back by
// a parser of its own, written here from the consumer's documented formula
// (not from the exporter), and applied to raw readings:
//   PX4 (Magnetometer::Correct):      B = S (raw - OFF), gauss, S symmetric
//                                     from SCALE (diagonal) and ODIAG
//                                     (S01, S02, S12)
//   ArduPilot (correct_field):        B = D (SCALE (raw + OFS)), mG, D from
//                                     DIA (diagonal) and ODI (D01, D02, D12)
//   MATLAB magcal:                    C = (D - b) A, rows
//   C header:                         compiled by the system's C compiler
//   JSON:                             B = M (b - o), parsed by nlohmann
// The expected field is Calibration::Apply's, turned by the rotation the
// symmetric form drops, which the test computes itself from the SVD
// (M = U S V^T: the polar factor is U V^T), and scaled by the unit factor.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "magcal/firmware_export.h"
#include "test_util.h"

namespace magcal {
namespace {

using ::testing::HasSubstr;

// A calibration M that is neither symmetric nor triangular, det > 0, and an
// offset in uT that is not round.
Calibration GeneralCalibration() {
  Calibration c;
  c.matrix << 0.9317, 0.0412, -0.0233,
              -0.0581, 1.0624, 0.0175,
              0.0306, -0.0129, 0.8893;
  c.offset << 13.719, -21.284, 7.4517;
  return c;
}

// Raw readings around the ellipsoid of `c` at field magnitude f, uT.
std::vector<Eigen::Vector3d> RawReadings(const Calibration& c, double f) {
  std::mt19937_64 rng(20261219);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Eigen::Vector3d> raw;
  const Eigen::Matrix3d w = c.matrix.inverse();
  for (int i = 0; i < 50; ++i) {
    Eigen::Vector3d u(normal(rng), normal(rng), normal(rng));
    raw.push_back(w * (f * u.normalized()) + c.offset);
  }
  return raw;
}

// The polar factor Q of M = Q P from the SVD, independent of ToGauge.
Eigen::Matrix3d PolarRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * svd.matrixV().transpose();
}

double AngleDeg(const Eigen::Matrix3d& r) {
  return std::acos(std::clamp((r.trace() - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / 3.14159265358979323846;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

std::vector<std::string> SplitAt(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(s);
  while (std::getline(in, field, sep)) out.push_back(field);
  return out;
}

// QGroundControl's parameter file: "vehicle component name value type".
std::map<std::string, double> ParsePx4(const std::string& text) {
  std::map<std::string, double> p;
  for (const std::string& line : Lines(text)) {
    if (line.empty() || line[0] == '#') continue;
    const auto f = SplitAt(line, '\t');
    EXPECT_EQ(f.size(), 5u) << line;
    if (f.size() != 5) continue;
    EXPECT_EQ(f[0], "1");
    EXPECT_EQ(f[1], "1");
    EXPECT_EQ(f[4], "9") << "MAV_PARAM_TYPE_REAL32";
    p[f[2]] = std::stod(f[3]);
  }
  return p;
}

// ArduPilot's .parm: NAME,VALUE.
std::map<std::string, double> ParseParm(const std::string& text) {
  std::map<std::string, double> p;
  for (const std::string& line : Lines(text)) {
    if (line.empty() || line[0] == '#') continue;
    const auto f = SplitAt(line, ',');
    EXPECT_EQ(f.size(), 2u) << line;
    if (f.size() == 2) p[f[0]] = std::stod(f[1]);
  }
  return p;
}

Eigen::Matrix3d SymmetricFrom(double d0, double d1, double d2, double o01, double o02,
                              double o12) {
  Eigen::Matrix3d s;
  s << d0, o01, o02, o01, d1, o12, o02, o12, d2;
  return s;
}

using testing::MatlabArray;

ExportInput UtInput(const Calibration& c) {
  ExportInput in;
  in.calibration = c;
  in.units = FieldUnits::kMicrotesla;
  in.field_magnitude = 48.5;
  in.field_given = true;
  in.method = "fit";
  return in;
}

// Each reading, checked against the expected field to `rel` of |B|.
template <typename Consumer>
void ExpectField(const std::vector<Eigen::Vector3d>& raw, const Calibration& c,
                 const Eigen::Matrix3d& rotation, double factor, double rel,
                 Consumer consumer) {
  for (const Eigen::Vector3d& b : raw) {
    const Eigen::Vector3d expected = factor * rotation.transpose() * c.Apply(b);
    const Eigen::Vector3d got = consumer(b);
    EXPECT_LE((got - expected).norm(), rel * expected.norm())
        << "raw " << b.transpose() << ": " << got.transpose() << " vs "
        << expected.transpose();
  }
}

TEST(FirmwareExport, Px4FileAppliedAsPx4DoesGivesTheCalibratedFieldInGauss) {
  const Calibration c = GeneralCalibration();
  const auto raw = RawReadings(c, 48.5);
  ExportOptions o;
  o.format = ExportFormat::kPx4;
  o.instance = 1;
  const ExportResult r = ExportCalibration(UtInput(c), o);
  const auto p = ParsePx4(r.text);
  ASSERT_EQ(p.size(), 9u) << r.text;
  const std::string n = "CAL_MAG1_";
  const Eigen::Matrix3d s =
      SymmetricFrom(p.at(n + "XSCALE"), p.at(n + "YSCALE"), p.at(n + "ZSCALE"),
                    p.at(n + "XODIAG"), p.at(n + "YODIAG"), p.at(n + "ZODIAG"));
  const Eigen::Vector3d off(p.at(n + "XOFF"), p.at(n + "YOFF"), p.at(n + "ZOFF"));
  // 1 uT = 0.01 gauss: raw and field in gauss; the symmetric form drops Q.
  const Eigen::Matrix3d q = PolarRotation(c.matrix);
  ExpectField(raw, c, q, 0.01, 1e-6,
              [&](const Eigen::Vector3d& b) { return Eigen::Vector3d(s * (0.01 * b - off)); });
  EXPECT_NEAR(r.dropped_rotation_deg, AngleDeg(q), 1e-9);
  EXPECT_GT(r.dropped_rotation_deg, 1.0);  // the gauge really changed
  EXPECT_TRUE(r.within_limits);
}

TEST(FirmwareExport, SymmetricCalibrationGoesToPx4Unchanged) {
  // A calibration already symmetric: the PX4 field is Apply's, in gauss.
  Calibration c = GeneralCalibration();
  c.matrix = ToGauge(c.matrix, Gauge::kSymmetric);
  ExportOptions o;
  o.format = ExportFormat::kPx4;
  const ExportResult r = ExportCalibration(UtInput(c), o);
  const auto p = ParsePx4(r.text);
  const Eigen::Matrix3d s = SymmetricFrom(p.at("CAL_MAG0_XSCALE"), p.at("CAL_MAG0_YSCALE"),
                                          p.at("CAL_MAG0_ZSCALE"), p.at("CAL_MAG0_XODIAG"),
                                          p.at("CAL_MAG0_YODIAG"), p.at("CAL_MAG0_ZODIAG"));
  const Eigen::Vector3d off(p.at("CAL_MAG0_XOFF"), p.at("CAL_MAG0_YOFF"), p.at("CAL_MAG0_ZOFF"));
  ExpectField(RawReadings(c, 48.5), c, Eigen::Matrix3d::Identity(), 0.01, 1e-6,
              [&](const Eigen::Vector3d& b) { return Eigen::Vector3d(s * (0.01 * b - off)); });
  EXPECT_EQ(r.dropped_rotation_deg, 0.0);
}

TEST(FirmwareExport, ArduPilotParmAppliedAsCorrectFieldDoesGivesMilligauss) {
  const Calibration c = GeneralCalibration();
  ExportOptions o;
  o.format = ExportFormat::kArduPilot;
  o.instance = 2;  // the third compass: COMPASS_*3
  const ExportResult r = ExportCalibration(UtInput(c), o);
  const auto p = ParseParm(r.text);
  ASSERT_EQ(p.size(), 10u) << r.text;
  const Eigen::Matrix3d d =
      SymmetricFrom(p.at("COMPASS_DIA3_X"), p.at("COMPASS_DIA3_Y"), p.at("COMPASS_DIA3_Z"),
                    p.at("COMPASS_ODI3_X"), p.at("COMPASS_ODI3_Y"), p.at("COMPASS_ODI3_Z"));
  const Eigen::Vector3d ofs(p.at("COMPASS_OFS3_X"), p.at("COMPASS_OFS3_Y"),
                            p.at("COMPASS_OFS3_Z"));
  const double scale = p.at("COMPASS_SCALE3");
  // correct_field: mag += offsets; mag *= scale_factor; mag = mat * mag.
  // 1 uT = 10 mG.
  ExpectField(RawReadings(c, 48.5), c, PolarRotation(c.matrix), 10.0, 1e-6,
              [&](const Eigen::Vector3d& b) {
                Eigen::Vector3d mag = 10.0 * b;
                mag += ofs;
                mag *= scale;
                return Eigen::Vector3d(d * mag);
              });
  EXPECT_TRUE(r.within_limits) << r.text;  // 485 mG, offsets below 1800 mG
}

TEST(FirmwareExport, MatlabAbAppliedToRowsGivesTheCalibratedField) {
  const Calibration c = GeneralCalibration();
  ExportOptions o;
  o.format = ExportFormat::kMatlab;
  const ExportResult r = ExportCalibration(UtInput(c), o);
  const auto a = MatlabArray(r.text, "A");
  const auto bv = MatlabArray(r.text, "b");
  ASSERT_EQ(a.size(), 9u);
  ASSERT_EQ(bv.size(), 3u);
  Eigen::Matrix3d am;
  am << a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8];
  const Eigen::RowVector3d brow(bv[0], bv[1], bv[2]);
  // A norm fit goes out in the symmetric gauge (as MATLAB's A is), in the
  // readings' units: C = (D - b) A.
  ExpectField(RawReadings(c, 48.5), c, PolarRotation(c.matrix), 1.0, 1e-12,
              [&](const Eigen::Vector3d& b) {
                const Eigen::RowVector3d row = (b.transpose() - brow) * am;
                return Eigen::Vector3d(row.transpose());
              });
  EXPECT_TRUE(am.isApprox(am.transpose(), 1e-15));
}

TEST(FirmwareExport, KnownAngleCalibrationKeepsItsRotationWhereTheFormatCan) {
  // The known-angle fit's M holds the fixture rotation: JSON keeps M as it
  // is (B = Apply(b) exactly), PX4 drops it and says by how much.
  ExportInput in = UtInput(GeneralCalibration());
  in.method = "turntable";
  in.keeps_rotation = true;
  ExportOptions o;
  o.format = ExportFormat::kJson;
  const ExportResult json = ExportCalibration(in, o);
  const nlohmann::json j = nlohmann::json::parse(json.text);
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) m(i, k) = j.at("matrix")[i][k].get<double>();
  }
  const Eigen::Vector3d off(j.at("offset")[0].get<double>(), j.at("offset")[1].get<double>(),
                            j.at("offset")[2].get<double>());
  EXPECT_EQ(j.at("apply"), "B = M (b - o)");
  EXPECT_EQ(j.at("units"), "uT");
  ExpectField(RawReadings(in.calibration, 48.5), in.calibration, Eigen::Matrix3d::Identity(),
              1.0, 1e-15, [&](const Eigen::Vector3d& b) { return Eigen::Vector3d(m * (b - off)); });
  o.format = ExportFormat::kPx4;
  const ExportResult px4 = ExportCalibration(in, o);
  EXPECT_NEAR(px4.dropped_rotation_deg, AngleDeg(PolarRotation(in.calibration.matrix)), 1e-9);
  ASSERT_FALSE(px4.warnings.empty());
  EXPECT_THAT(px4.warnings[0].message, HasSubstr("rotation to the fixture"));
  EXPECT_EQ(px4.warnings[0].code, WarningCode::kRotationDropped);
  EXPECT_THAT(px4.text, HasSubstr("WARNING"));
}

TEST(FirmwareExport, CHeaderCompiledAndAppliedInFloatGivesTheCalibratedField) {
  if (std::system("cc --version > /dev/null 2>&1") != 0) GTEST_SKIP() << "no C compiler";
  const Calibration c = GeneralCalibration();
  ExportOptions o;
  o.format = ExportFormat::kC;
  const ExportResult r = ExportCalibration(UtInput(c), o);
  const auto dir = testing::ScratchDir();
  testing::WriteText(dir / "magcal_calibration.h", r.text);
  // The header's own apply formula, in float, on readings from stdin.
  testing::WriteText(dir / "apply.c",
                     "#include <stdio.h>\n#include \"magcal_calibration.h\"\n"
                     "int main(void) {\n  float raw[3];\n"
                     "  while (scanf(\"%f %f %f\", &raw[0], &raw[1], &raw[2]) == 3) {\n"
                     "    for (int i = 0; i < 3; ++i) {\n      float b = 0.0f;\n"
                     "      for (int j = 0; j < 3; ++j) b += magcal_matrix[i][j] * (raw[j] - "
                     "magcal_offset[j]);\n      printf(\"%.9g \", b);\n    }\n"
                     "    printf(\"\\n\");\n  }\n  return 0;\n}\n");
  const std::string exe = (dir / "apply").string();
  ASSERT_EQ(std::system(("cc -std=c99 -Wall -Werror -o '" + exe + "' '" +
                         (dir / "apply.c").string() + "'").c_str()),
            0);
  const auto raw = RawReadings(c, 48.5);
  std::ostringstream input;
  input.precision(9);
  for (const auto& b : raw) input << b(0) << " " << b(1) << " " << b(2) << "\n";
  testing::WriteText(dir / "raw.txt", input.str());
  FILE* pipe = popen(("'" + exe + "' < '" + (dir / "raw.txt").string() + "'").c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::vector<Eigen::Vector3d> out;
  double x, y, z;
  while (std::fscanf(pipe, "%lf %lf %lf", &x, &y, &z) == 3) out.emplace_back(x, y, z);
  pclose(pipe);
  ASSERT_EQ(out.size(), raw.size());
  std::size_t i = 0;
  // float: 2^-24 per operation on values of tens of uT; 1e-5 of |B|.
  ExpectField(raw, c, PolarRotation(c.matrix), 1.0, 1e-5,
              [&](const Eigen::Vector3d&) { return out[i++]; });
}

TEST(FirmwareExport, WithoutAFieldTheMatrixIsScaledToDeterminantOne) {
  // |B| = 1 relative: the exported field keeps the sensor's mean scale,
  // the factor 1 / cbrt(det M).
  ExportInput in = UtInput(GeneralCalibration());
  in.field_given = false;
  in.field_magnitude = 1.0;
  in.calibration.matrix /= 48.5;  // the same sensor calibrated to |B| = 1
  ExportOptions o;
  o.format = ExportFormat::kPx4;
  const ExportResult r = ExportCalibration(in, o);
  const double factor = 1.0 / std::cbrt(in.calibration.matrix.determinant());
  EXPECT_NEAR(r.scale, factor, 1e-12 * factor);
  EXPECT_NEAR(r.calibration.matrix.determinant(), 1.0, 1e-12);
  const auto p = ParsePx4(r.text);
  const Eigen::Matrix3d s = SymmetricFrom(p.at("CAL_MAG0_XSCALE"), p.at("CAL_MAG0_YSCALE"),
                                          p.at("CAL_MAG0_ZSCALE"), p.at("CAL_MAG0_XODIAG"),
                                          p.at("CAL_MAG0_YODIAG"), p.at("CAL_MAG0_ZODIAG"));
  const Eigen::Vector3d off(p.at("CAL_MAG0_XOFF"), p.at("CAL_MAG0_YOFF"), p.at("CAL_MAG0_ZOFF"));
  ExpectField(RawReadings(in.calibration, 1.0), in.calibration, PolarRotation(in.calibration.matrix),
              0.01 * factor, 1e-6,
              [&](const Eigen::Vector3d& b) { return Eigen::Vector3d(s * (0.01 * b - off)); });
}

TEST(FirmwareExport, FirmwareFormatsNeedTheReadingsUnits) {
  ExportInput in = UtInput(GeneralCalibration());
  in.units = FieldUnits::kRaw;
  for (ExportFormat f : {ExportFormat::kPx4, ExportFormat::kArduPilot}) {
    ExportOptions o;
    o.format = f;
    try {
      ExportCalibration(in, o);
      ADD_FAILURE() << ToString(f) << " exported raw units";
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr("--units"));
    }
  }
  ExportOptions matlab;
  matlab.format = ExportFormat::kMatlab;
  EXPECT_NO_THROW(ExportCalibration(in, matlab));  // MATLAB takes any units
  ExportOptions slot;
  slot.format = ExportFormat::kArduPilot;
  slot.instance = 3;
  EXPECT_THROW(ExportCalibration(UtInput(GeneralCalibration()), slot), std::invalid_argument);
}

TEST(FirmwareExport, ValuesOutsideTheFirmwareLimitsAreSaid) {
  // An offset of 150 uT = 1.5 gauss: beyond PX4's 1.3 gauss warning; a
  // field of 48.5 uT read as mG is 48.5 mG, below ArduPilot's 150 mG.
  ExportInput in = UtInput(GeneralCalibration());
  in.calibration.offset << 150.3, -2.1, 4.7;
  ExportOptions o;
  o.format = ExportFormat::kPx4;
  const ExportResult px4 = ExportCalibration(in, o);
  EXPECT_FALSE(px4.within_limits);
  EXPECT_THAT(px4.text, HasSubstr("1.3 gauss"));
  ExportInput mg = UtInput(GeneralCalibration());
  mg.units = FieldUnits::kMilligauss;
  o.format = ExportFormat::kArduPilot;
  const ExportResult ap = ExportCalibration(mg, o);
  EXPECT_FALSE(ap.within_limits);
  EXPECT_THAT(ap.text, HasSubstr("150-950 mG"));
}

}  // namespace
}  // namespace magcal

namespace magcal {
namespace {

// The joint fit's export (imu_fit.h): the magnetometer into the body and the
// accelerometer beside it.
ExportInput JointInput() {
  ExportInput in = UtInput(GeneralCalibration());
  in.method = "imu";
  in.keeps_rotation = true;
  in.rotation_to_accelerometer = true;
  in.dip_deg = 66.6;
  in.has_accelerometer = true;
  in.accelerometer.matrix << 0.9791, -0.0124, 0.0083, 0.0, 1.0131, -0.0151, 0.0,
      0.0, 0.9958;
  in.accelerometer.offset << 0.0213, -0.0137, 0.0311;  // g
  in.accel_ms2_per_unit = 9.80665;
  return in;
}

TEST(FirmwareExport, TheJointFitsAccelerometerGoesBesideTheMagnetometer) {
  const ExportInput in = JointInput();
  const Calibration& acc = in.accelerometer;
  constexpr double k = 9.80665;
  // PX4 Accelerometer::Correct: (raw - OFF) .* SCALE in m/s^2.
  ExportOptions o;
  o.format = ExportFormat::kPx4;
  o.instance = 1;
  const ExportResult px4 = ExportCalibration(in, o);
  std::map<std::string, double> p = ParsePx4(px4.text);
  const char axes[3] = {'X', 'Y', 'Z'};
  for (int j = 0; j < 3; ++j) {
    const std::string a = std::string("CAL_ACC1_") + axes[j];
    ASSERT_EQ(p.count(a + "OFF"), 1u) << px4.text;
    // 9 significant digits: float's round trip.
    EXPECT_NEAR(p[a + "OFF"], k * acc.offset(j), 1e-8 * k);
    EXPECT_NEAR(p[a + "SCALE"], acc.matrix(j, j), 1e-8);
  }
  EXPECT_EQ(p.count("CAL_MAG1_XOFF"), 1u);
  // The cross terms are left out: each reading's direction after PX4's
  // correction within the tilt error said of the full calibration's, and
  // that error not overstated (the worst of 2,000 random directions reaches
  // 0.97 of it: the exporter's 2,000-point sphere and these differ).
  ASSERT_GT(px4.accel_dropped_tilt_deg, 0.0);
  EXPECT_THAT(px4.text, HasSubstr("cross-axis terms"));
  std::mt19937_64 rng(7);
  std::normal_distribution<double> z(0.0, 1.0);
  const Eigen::Matrix3d w = acc.matrix.inverse();
  double worst = 0.0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d g =
        Eigen::Vector3d(z(rng), z(rng), z(rng)).normalized();
    const Eigen::Vector3d raw = k * (w * g + acc.offset);  // m/s^2
    Eigen::Vector3d got;
    for (int j = 0; j < 3; ++j) {
      const std::string a = std::string("CAL_ACC1_") + axes[j];
      got(j) = (raw(j) - p[a + "OFF"]) * p[a + "SCALE"];
    }
    const double angle = std::atan2(got.cross(g).norm(), got.dot(g)) * 180.0 /
                         3.14159265358979323846;
    worst = std::max(worst, angle);
  }
  EXPECT_LE(worst, px4.accel_dropped_tilt_deg * (1.0 + 1e-6));
  EXPECT_GE(worst, 0.97 * px4.accel_dropped_tilt_deg);
  // ArduPilot: accel -= INS_ACCOFFS; accel *= INS_ACCSCAL; the second IMU's
  // names INS_ACC2*.
  o.format = ExportFormat::kArduPilot;
  std::map<std::string, double> a = ParseParm(ExportCalibration(in, o).text);
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(a[std::string("INS_ACC2OFFS_") + axes[j]], k * acc.offset(j),
                1e-8 * k);
    EXPECT_NEAR(a[std::string("INS_ACC2SCAL_") + axes[j]], acc.matrix(j, j),
                1e-8);
  }
  o.instance = 0;
  a = ParseParm(ExportCalibration(in, o).text);
  EXPECT_EQ(a.count("INS_ACCOFFS_X"), 1u);
  // MATLAB keeps the whole accelerometer: G = (D - b_acc) A_acc.
  o.format = ExportFormat::kMatlab;
  const std::string m = ExportCalibration(in, o).text;
  const std::vector<double> aa = MatlabArray(m, "A_acc"),
                            ba = MatlabArray(m, "b_acc");
  ASSERT_EQ(aa.size(), 9u);
  ASSERT_EQ(ba.size(), 3u);
  Eigen::Matrix3d a_acc;
  for (int i = 0; i < 9; ++i) a_acc(i / 3, i % 3) = aa[i];
  const Eigen::RowVector3d d(0.31, -0.82, 0.49);
  const Eigen::RowVector3d g =
      (d - Eigen::RowVector3d(ba[0], ba[1], ba[2])) * a_acc;
  EXPECT_LE((g.transpose() - acc.Apply(d.transpose())).norm(), 1e-14);
  // The C header compiles with both sensors' arrays, and its formula in
  // float gives the accelerometer's calibration (1e-6 of |g|).
  if (std::system("cc --version > /dev/null 2>&1") == 0) {
    o.format = ExportFormat::kC;
    const auto dir = testing::ScratchDir();
    testing::WriteText(dir / "magcal_calibration.h", ExportCalibration(in, o).text);
    testing::WriteText(
        dir / "accel.c",
        "#include <stdio.h>\n#include \"magcal_calibration.h\"\n"
        "int main(void) {\n  const float raw[3] = {0.31f, -0.82f, 0.49f};\n"
        "  for (int i = 0; i < 3; ++i) {\n    float g = 0.0f;\n"
        "    for (int j = 0; j < 3; ++j) g += magcal_accel_matrix[i][j] * "
        "(raw[j] - magcal_accel_offset[j]);\n    printf(\"%.9g \", g);\n  }\n"
        "  (void)magcal_matrix;\n  (void)magcal_offset;\n  return 0;\n}\n");
    const std::string exe = (dir / "accel").string();
    ASSERT_EQ(std::system(("cc -std=c99 -Wall -Werror -o '" + exe + "' '" +
                           (dir / "accel.c").string() + "'").c_str()),
              0);
    FILE* pipe = popen(("'" + exe + "'").c_str(), "r");
    ASSERT_NE(pipe, nullptr);
    Eigen::Vector3d got;
    ASSERT_EQ(std::fscanf(pipe, "%lf %lf %lf", &got(0), &got(1), &got(2)), 3);
    pclose(pipe);
    const Eigen::Vector3d want = acc.Apply(d.transpose());
    EXPECT_LE((got - want).norm(), 1e-6 * want.norm());
  }
  // The JSON too.
  o.format = ExportFormat::kJson;
  const nlohmann::json j = nlohmann::json::parse(ExportCalibration(in, o).text);
  for (int r = 0; r < 3; ++r) {
    EXPECT_EQ(j["accelerometer"]["offset"][r].get<double>(), acc.offset(r));
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(j["accelerometer"]["matrix"][r][c].get<double>(),
                acc.matrix(r, c));
    }
  }
}

TEST(FirmwareExport,
     TheMagnetometersRotationToTheAccelerometerDroppedSaysItsHeadingError) {
  // M = R_z(2 deg) P with P symmetric: the symmetric form drops a rotation
  // about the body's z, which turns a level vehicle's heading by 2 deg at
  // every heading.
  ExportInput in = JointInput();
  Eigen::Matrix3d sym;
  sym << 0.9317, 0.0212, -0.0133, 0.0212, 1.0624, 0.0175, -0.0133, 0.0175,
      0.8893;
  const double t = 2.0 * 3.14159265358979323846 / 180.0;
  Eigen::Matrix3d rz;
  rz << std::cos(t), -std::sin(t), 0.0, std::sin(t), std::cos(t), 0.0, 0.0, 0.0,
      1.0;
  in.calibration.matrix = rz * sym;
  ExportOptions o;
  o.format = ExportFormat::kPx4;
  const ExportResult r = ExportCalibration(in, o);
  EXPECT_NEAR(r.dropped_rotation_deg, 2.0, 1e-9);
  EXPECT_NEAR(r.dropped_heading_error_deg, 2.0, 1e-9);
  EXPECT_THAT(r.text, HasSubstr("rotation into the accelerometer's axes"));
  EXPECT_THAT(r.text, HasSubstr("a level heading error of up to 2 deg"));
  // MATLAB keeps it: no warning, no heading error.
  o.format = ExportFormat::kMatlab;
  const ExportResult m = ExportCalibration(in, o);
  EXPECT_EQ(m.dropped_rotation_deg, 0.0);
  EXPECT_EQ(m.dropped_heading_error_deg, 0.0);
  // A bad accelerometer is refused.
  in.accelerometer.matrix(2, 2) = -1.0;
  EXPECT_THROW(ExportCalibration(in, o), std::invalid_argument);
}

// MATLAB magcal's third output, expmfs: the magnitude of the field that
// C = (D - b) A gives, F where given, else the det-1 scaling's.
TEST(FirmwareExport, MatlabExpmfsIsTheCalibratedFieldsMagnitude) {
  for (bool given : {true, false}) {
    ExportInput in = UtInput(GeneralCalibration());
    if (!given) {
      in.field_given = false;
      in.field_magnitude = 1.0;
      in.calibration.matrix /= 48.5;  // the same sensor, |B| = 1
    }
    ExportOptions o;
    o.format = ExportFormat::kMatlab;
    const ExportResult r = ExportCalibration(in, o);
    const std::vector<double> e = MatlabArray(
        "expmfs = [" + r.text.substr(r.text.find("expmfs = ") + 9), "expmfs");
    ASSERT_EQ(e.size(), 1u) << r.text;
    EXPECT_NEAR(e[0], given ? 48.5 : r.scale, 1e-15 * e[0]) << r.text;
    const auto a = MatlabArray(r.text, "A");
    const auto bv = MatlabArray(r.text, "b");
    Eigen::Matrix3d am;
    am << a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8];
    const Eigen::RowVector3d brow(bv[0], bv[1], bv[2]);
    for (const Eigen::Vector3d& b :
         RawReadings(in.calibration, in.field_magnitude)) {
      EXPECT_NEAR(((b.transpose() - brow) * am).norm(), e[0], 1e-12 * e[0]);
    }
  }
}

// The QGroundControl file's vehicle and component ids: on every line and in
// its header; outside MAVLink's 1-255 refused.
TEST(FirmwareExport, Px4FileCarriesTheSystemAndComponentIds) {
  ExportOptions o;
  o.format = ExportFormat::kPx4;
  o.system_id = 3;
  o.component_id = 190;
  const ExportResult r = ExportCalibration(UtInput(GeneralCalibration()), o);
  EXPECT_NE(r.text.find("# Onboard parameters for Vehicle 3\n"),
            std::string::npos);
  int lines = 0;
  for (const std::string& line : Lines(r.text)) {
    if (line.empty() || line[0] == '#') continue;
    EXPECT_EQ(line.rfind("3\t190\tCAL_MAG0_", 0), 0u) << line;
    ++lines;
  }
  EXPECT_EQ(lines, 9);
  for (int bad : {0, 256}) {
    ExportOptions b = o;
    b.system_id = bad;
    EXPECT_THROW(ExportCalibration(UtInput(GeneralCalibration()), b),
                 std::invalid_argument);
    b = o;
    b.component_id = bad;
    EXPECT_THROW(ExportCalibration(UtInput(GeneralCalibration()), b),
                 std::invalid_argument);
  }
}

}  // namespace
}  // namespace magcal
