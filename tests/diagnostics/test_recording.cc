// Rest, motion and the mixed-recording test (recording.h), on simulated
// recordings and on the real ones in the shared data folder.
#include "magcal/recording.h"

#include <cmath>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "magcal/csv.h"
#include "magcal/fit.h"
#include "test_util.h"

namespace magcal {
namespace {

// A sensor that is not round: W (raw = W B + b0) with unequal gains and
// non-orthogonal axes, and an offset.
struct Sensor {
  Eigen::Matrix3d w;
  Eigen::Vector3d b0;
};
Sensor TestSensor() {
  Sensor s;
  s.w << 1.037, 0.021, -0.013,  //
      0.0, 0.962, 0.028,         //
      0.0, 0.0, 1.011;
  s.b0 << 0.137, -0.061, 0.093;
  return s;
}

// A recording that holds `hold` samples at each of `faces` (directions of
// the field in the sensor, unit F), and between two holds turns smoothly to
// the next for `turn` samples, with white noise sigma per channel. During
// the turns, `disturbance` adds a smooth random vector of that RMS to the
// true field (an accelerometer's own acceleration); 0 for a magnetometer.
std::vector<Eigen::Vector3d> HoldAndTurn(const std::vector<Eigen::Vector3d>& faces, int hold,
                                         int turn, double sigma, double disturbance,
                                         unsigned seed) {
  const Sensor s = TestSensor();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01;
  std::vector<Eigen::Vector3d> out;
  auto emit = [&](const Eigen::Vector3d& field) {
    out.push_back(s.w * field + s.b0 + sigma * Eigen::Vector3d(n01(rng), n01(rng), n01(rng)));
  };
  for (std::size_t f = 0; f < faces.size(); ++f) {
    for (int i = 0; i < hold; ++i) emit(faces[f]);
    if (f + 1 == faces.size()) break;
    // Slerp to the next face through a random intermediate direction (so
    // the turns cover more than the great circles between faces).
    const Eigen::Vector3d mid =
        (faces[f] + faces[f + 1] + 0.8 * Eigen::Vector3d(n01(rng), n01(rng), n01(rng)))
            .normalized();
    const Eigen::Vector3d phase(n01(rng), n01(rng), n01(rng));
    for (int i = 0; i < turn; ++i) {
      const double t = (i + 0.5) / turn;
      const Eigen::Quaterniond a = Eigen::Quaterniond::FromTwoVectors(faces[f], mid);
      const Eigen::Quaterniond b = Eigen::Quaterniond::FromTwoVectors(mid, faces[f + 1]);
      const Eigen::Vector3d u =
          t < 0.5 ? Eigen::Quaterniond::Identity().slerp(2 * t, a) * faces[f]
                  : Eigen::Quaterniond::Identity().slerp(2 * t - 1, b) * mid;
      // A smooth disturbance that vanishes at both ends of the turn.
      const double envelope = std::sin(3.14159265358979 * t);
      const Eigen::Vector3d d(std::sin(7.1 * t + phase(0)), std::sin(9.3 * t + phase(1)),
                              std::sin(11.7 * t + phase(2)));
      emit(u + disturbance * std::sqrt(2.0) * envelope * d);
    }
  }
  return out;
}

std::vector<Eigen::Vector3d> SixFaces() {
  return {Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
          -Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitZ()};
}

// The true calibration of TestSensor: raw = W B + b0, so
// B = W^-1 (raw - b0): M = W^-1, o = b0.
Calibration Truth() {
  const Sensor s = TestSensor();
  return Calibration{s.w.inverse(), s.b0};
}

TEST(Recording, SixFacesWithDisturbedTurnsAreMixed) {
  // An accelerometer's six-face test with turns between the faces, the
  // turns disturbed by 0.05 g of motion. At rest the residual is the noise
  // (sigma 0.002 per channel, radial about 0.002); while moving it is the
  // disturbance's radial part, about 0.05 / sqrt(3) = 0.03: ratio near 14.
  const auto samples = HoldAndTurn(SixFaces(), 1000, 600, 0.002, 0.05, 20261215);
  const RecordingStructure r = AnalyzeRecording(samples, Truth());
  ASSERT_TRUE(r.analyzed);
  EXPECT_EQ(r.distinct_positions, 6);
  EXPECT_EQ(r.positions.size(), 6u);
  // 6 x 1000 of 9000 samples rest: 2/3, less the windows the turns' ends
  // share with the holds.
  EXPECT_NEAR(r.rest_fraction, 6000.0 / 9000.0, 0.02);
  EXPECT_GT(r.residual_ratio, 4.0);
  EXPECT_TRUE(r.mixed);
  EXPECT_NE(r.message.find("6 distinct static positions"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("split the recording"), std::string::npos);
  // The noise estimate from consecutive differences: at rest the median of
  // |d| estimates sigma with a relative standard error of about
  // 1.25 / sqrt(n) (~1.3 % for 6,000 samples); the turns (a third of the
  // samples) add their motion to the differences and can only raise it.
  // Between 0.96 sigma (3 standard errors) and 1.2 sigma.
  for (int j = 0; j < 3; ++j) {
    EXPECT_GT(r.sample_noise(j), 0.96 * 0.002) << j;
    EXPECT_LT(r.sample_noise(j), 1.2 * 0.002) << j;
  }
}

TEST(Recording, MagnetometerTurnedByHandIsNotMixed) {
  // The same holds and turns without the disturbance: a magnetometer's
  // field does not depend on motion, so the residual is the noise moving
  // and at rest (ratio 1 within the scatter of two RMS over thousands of
  // samples: a few %).
  const auto samples = HoldAndTurn(SixFaces(), 1000, 600, 0.002, 0.0, 7);
  const RecordingStructure r = AnalyzeRecording(samples, Truth());
  ASSERT_TRUE(r.analyzed);
  EXPECT_EQ(r.distinct_positions, 6);
  EXPECT_NEAR(r.residual_ratio, 1.0, 0.1);
  EXPECT_FALSE(r.mixed);
  EXPECT_TRUE(r.message.empty());
}

TEST(Recording, ContinuousMotionHasNoPositions) {
  // Turns only (hold 0): no window rests, so no positions and not mixed.
  std::vector<Eigen::Vector3d> faces;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n01;
  for (int i = 0; i < 12; ++i) faces.push_back(Eigen::Vector3d(n01(rng), n01(rng), n01(rng)).normalized());
  const auto samples = HoldAndTurn(faces, 0, 400, 0.002, 0.05, 11);
  const RecordingStructure r = AnalyzeRecording(samples, Truth());
  ASSERT_TRUE(r.analyzed);
  EXPECT_EQ(r.distinct_positions, 0);
  EXPECT_FALSE(r.mixed);
}

TEST(Recording, TooShortIsNotAnalyzed) {
  const auto samples = HoldAndTurn(SixFaces(), 20, 10, 0.002, 0.0, 3);  // 170 samples < 250
  const RecordingStructure r = AnalyzeRecording(samples, Truth());
  EXPECT_FALSE(r.analyzed);
  EXPECT_FALSE(r.mixed);
}

std::string SharedData(const std::string& name) {
  return testing::RealDataPath(name);
}

// The recording of `path` with `columns`, fitted by the norm fit, analysed.
RecordingStructure AnalyzeReal(const std::string& path, std::array<std::string, 3> columns,
                               std::size_t skip_lines = 0) {
  ReadOptions read;
  read.field_columns = columns;
  read.skip_lines = skip_lines;
  const Dataset data = ReadCsv(path, read);
  FitOptions fit;
  fit.bias_correction = BiasCorrection::kNone;
  const FitResult f = FitCalibration(data, fit);
  EXPECT_TRUE(f.summary.IsSolutionUsable()) << path << ": " << f.summary.message;
  std::vector<Eigen::Vector3d> samples;
  for (const Sample& s : data.samples) samples.push_back(s.b);
  return AnalyzeRecording(samples, f.calibration);
}

#define SKIP_IF_ABSENT(path)                                                          \
  if (!std::ifstream(path).good()) {                                                  \
    GTEST_SKIP() << "shared data not found: " << (path) << " (MAGCAL_DATA_DIR)"; \
  }

TEST(RecordingRealData, FerrarisSessionIsMixed) {
  // imucal's annotated session: six static faces and three turns of an
  // accelerometer, 9,414 rows. The fit of the whole file has -10.7 deg of
  // non-orthogonality; the test must say why.
  const std::string path = SharedData("imucal-ferraris/annotated_session.csv");
  SKIP_IF_ABSENT(path);
  const RecordingStructure r = AnalyzeReal(path, {"acc_x", "acc_y", "acc_z"});
  ASSERT_TRUE(r.analyzed);
  EXPECT_EQ(r.distinct_positions, 6);
  EXPECT_GT(r.residual_ratio, 8.0);
  EXPECT_TRUE(r.mixed) << r.residual_ratio;
}

TEST(RecordingRealData, HandHeldMagnetometersAreNotMixed) {
  struct Case {
    const char* file;
    std::array<std::string, 3> columns;
    std::size_t skip_lines;
  };
  const Case cases[] = {
      {"hmc5883l-sunsided/full-sphere_mag.csv", {"mx_gauss", "my_gauss", "mz_gauss"}, 0},
      {"qmc5883l-tomisuarez2/filtered_raw_data.csv", {"mx", "my", "mz"}, 2},
      {"qmc5883l-tomisuarez2/noisy_raw_data.csv", {"mx", "my", "mz"}, 2},
      {"accmag-ck-explorer/acc_mag_log.csv", {"mx", "my", "mz"}, 0},
  };
  for (const Case& c : cases) {
    const std::string path = SharedData(c.file);
    if (!std::ifstream(path).good()) continue;
    const RecordingStructure r = AnalyzeReal(path, c.columns, c.skip_lines);
    ASSERT_TRUE(r.analyzed) << c.file;
    EXPECT_LT(r.residual_ratio, 2.0) << c.file;
    EXPECT_FALSE(r.mixed) << c.file << ": " << r.message;
  }
}

}  // namespace
}  // namespace magcal
