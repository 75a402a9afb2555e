// Hand-held multi-position static tests: the static intervals of simulated
// and real recordings, and the fit of their means.
#include "magcal/static_detect.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "magcal/calibration.h"
#include "magcal/fit.h"
#include "magcal/pipeline.h"
#include "magcal/simulator.h"
#include "test_util.h"

namespace magcal {
namespace {

// A sensor with non-round offset and a non-diagonal W (scale,
// non-orthogonality and soft iron).
SensorModel TestSensor(double noise) {
  SensorModel s;
  s.w << 1.0731, 0.0412, -0.0287,
         0.0195, 0.9463, 0.0338,
         -0.0351, 0.0226, 1.0214;
  s.offset = Eigen::Vector3d(7.318, -12.641, 4.277);
  s.noise = Eigen::Vector3d(noise, 1.13 * noise, 0.91 * noise);
  return s;
}

HandHeldOptions TestRecording(double noise) {
  HandHeldOptions o;
  o.sensor = TestSensor(noise);
  o.field_magnitude = 48.37;
  o.positions = 36;
  o.samples_per_position = 180;
  o.initial_samples = 600;
  o.transition_samples = 90;
  o.rate_hz = 100.0;
  o.seed = 20101;
  return o;
}

FitOptions FieldFit(double field) {
  FitOptions o;
  o.field_magnitude = field;
  o.num_threads = 1;
  return o;
}

// M^T M = (W W^T)^-1 of the truth.
Eigen::Matrix3d TrueMtM(const SensorModel& s) {
  return (s.w * s.w.transpose()).inverse();
}

// Noise-free, the still windows are exactly those inside the held samples
// (the smooth-step move changes the reading already at its first sample,
// by 3 / 91^2 of its angle: far above the 1e-18 relative floor), so the
// intervals are the held samples and their means the noise-free readings;
// the fit of the means then recovers the truth to rounding.
TEST(StaticDetectTest, NoiseFreeHandHeldIsExact) {
  const HandHeldOptions o = TestRecording(0.0);
  std::vector<HandHeldPosition> truth;
  const Dataset rec = SimulateHandHeld(o, &truth);
  const StaticDetection d = DetectStaticIntervals(rec.samples, nullptr);
  ASSERT_EQ(d.intervals.size(), truth.size()) << d.summary;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    EXPECT_EQ(d.intervals[k].begin, truth[k].begin) << k;
    EXPECT_EQ(d.intervals[k].end, truth[k].end) << k;
    EXPECT_LT((d.intervals[k].mean - truth[k].reading).norm(), 1e-9 * o.field_magnitude);
    EXPECT_NEAR(d.intervals[k].duration_s, (truth[k].end - truth[k].begin) / o.rate_hz,
                1e-9);
  }
  EXPECT_EQ(d.transitions, o.positions - 1);
  EXPECT_EQ(d.moving_samples, (o.positions - 1) * o.transition_samples);
  EXPECT_EQ(d.dropped_short, 0);

  const Dataset positions = StaticDataset(rec, d);
  ASSERT_EQ(positions.steps.size(), truth.size());
  const FitResult f = FitCalibration(positions, FieldFit(o.field_magnitude));
  ASSERT_TRUE(f.IsSolutionUsable()) << f.summary.message;
  EXPECT_EQ(f.points.count, o.positions);
  EXPECT_LT((f.calibration.offset - o.sensor.offset).norm(), 1e-9);
  const Eigen::Matrix3d mtm = f.calibration.matrix.transpose() * f.calibration.matrix;
  EXPECT_LT((mtm - TrueMtM(o.sensor)).norm(), 1e-9);
}

// With noise: each interval mean is within 5 of its standard errors of the
// noise-free reading, plus the pull of any move samples it took in (a
// sample of the move deviates from the rest by at most its observed
// distance plus 5 sigma of noise; over n samples it moves the mean by that
// over n). The move samples taken in are within the noise of the rest: the
// detector trims the ends of a run down to samples within chi-square 18 of
// the run's core, and the core's mean is itself within a few standard
// errors of the truth, so against the true reading and noise each such
// sample has sum_j ((b_j - r_j) / sigma_j)^2 below 18 (1 + 0.3)^2 = 30.
// The smooth-step move deviates by 3 (j / 91)^2 of its angle after j
// samples: within 4.2 sigma = 0.25 for at most 16 samples of even a
// 0.3 rad move (3 (16 / 91)^2 0.3 48.37 = 1.3), so at most 16 per end.
// The fit uses the means with their standard errors (weighted) and
// recovers offset and sensitivities within 4 of its own standard errors.
TEST(StaticDetectTest, NoisyHandHeldFindsEveryPosition) {
  const double sigma = 0.06;
  const HandHeldOptions o = TestRecording(sigma);
  std::vector<HandHeldPosition> truth;
  const Dataset rec = SimulateHandHeld(o, &truth);
  const StaticDetection d = DetectStaticIntervals(rec.samples, nullptr);
  ASSERT_EQ(d.intervals.size(), truth.size()) << d.summary;
  const Eigen::Vector3d noise = o.sensor.noise;
  int extra_total = 0;
  double worst_chi2 = 0.0;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    const StaticInterval& s = d.intervals[k];
    // Bounded intrusion into the moves, and the whole rest kept but for
    // the trim's rare loss of an end sample.
    EXPECT_GE(s.begin, truth[k].begin - 16) << k;
    EXPECT_LE(s.end, truth[k].end + 16) << k;
    EXPECT_LE(s.begin, truth[k].begin + 2) << k;
    EXPECT_GE(s.end, truth[k].end - 2) << k;
    double pull = 0.0;
    for (int i = s.begin; i < s.end; ++i) {
      if (i >= truth[k].begin && i < truth[k].end) continue;
      ++extra_total;
      const Eigen::Vector3d dev = rec.samples[i].b - truth[k].reading;
      const double chi2 = (dev.array() / noise.array()).square().sum();
      worst_chi2 = std::max(worst_chi2, chi2);
      EXPECT_LT(chi2, 30.0) << k << " sample " << i;
      pull += dev.norm() + 5.0 * noise.norm();
    }
    for (int j = 0; j < 3; ++j) {
      const double tol = 5.0 * noise(j) / std::sqrt(s.count) + pull / s.count;
      EXPECT_NEAR(s.mean(j), truth[k].reading(j), tol) << k << " " << j;
    }
  }
  std::printf("noisy hand-held: %s; %d move samples inside intervals, the farthest at "
              "chi-square %.1f\n",
              d.summary.c_str(), extra_total, worst_chi2);

  const FitResult f = FitCalibration(StaticDataset(rec, d), FieldFit(o.field_magnitude));
  ASSERT_TRUE(f.IsSolutionUsable()) << f.summary.message;
  ASSERT_TRUE(f.uncertainty.covariance_ok);
  EXPECT_TRUE(f.points.weighted);
  const GaugeFreeParameters g = GaugeFreeFromSensor(o.sensor.w, o.sensor.offset);
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(f.calibration.offset(j), o.sensor.offset(j),
                4.0 * f.uncertainty.offset_std(j))
        << j;
    EXPECT_NEAR(f.gauge_free.sensitivity(j), g.sensitivity(j),
                4.0 * f.uncertainty.sensitivity_std(j))
        << j;
    std::printf(
        "  axis %d: offset %.5f (truth %.5f, std %.5f), sensitivity %.6f "
        "(truth %.6f, std %.6f)\n",
        j, f.calibration.offset(j), o.sensor.offset(j),
        f.uncertainty.offset_std(j), f.gauge_free.sensitivity(j),
        g.sensitivity(j), f.uncertainty.sensitivity_std(j));
  }
  // The weights describe the scatter: the reduced chi-square of 36 - 9
  // degrees of freedom is 1 within 4 sqrt(2 / 27) = 1.09.
  EXPECT_NEAR(f.summary.reduced_chi_square, 1.0, 4.0 * std::sqrt(2.0 / 27.0));
}

// The pipeline on the positions: the norm fit runs and is chosen; the
// closed forms and the known-angle fit do not run (no angles).
TEST(StaticDetectTest, CalibrateRunsTheNormFitOnly) {
  const HandHeldOptions o = TestRecording(0.05);
  const Dataset rec = SimulateHandHeld(o);
  const Dataset positions = StaticDataset(rec, DetectStaticIntervals(rec.samples, nullptr));
  CalibrateOptions c;
  c.method = CalibrationMethod::kAll;
  c.field_magnitude = o.field_magnitude;
  c.num_threads = 1;
  const CalibrateResults r = Calibrate(positions, c);
  EXPECT_FALSE(r.literal.has_value());
  EXPECT_FALSE(r.sine_fit.has_value());
  ASSERT_TRUE(r.turntable.has_value());
  EXPECT_EQ(r.turntable->summary.status, TurntableFitStatus::kNotRun);
  ASSERT_TRUE(r.calibration.has_value());
  EXPECT_EQ(r.calibration->method, CalibrationMethod::kFit);
  ASSERT_TRUE(r.fit.has_value());
  EXPECT_EQ(r.fit->points.count, o.positions);
  EXPECT_TRUE(r.fit->points.weighted);
  // Direction cells are for samples: the positions are fitted as steps
  // whatever the binning asks.
  c.fit.binning = Binning::kOn;
  c.method = CalibrationMethod::kFit;
  const CalibrateResults binned = Calibrate(positions, c);
  ASSERT_TRUE(binned.fit.has_value());
  EXPECT_TRUE(binned.fit->IsSolutionUsable()) << binned.fit->summary.message;
  EXPECT_FALSE(binned.fit->points.binned);
  EXPECT_EQ(binned.fit->points.count, o.positions);
  // The pooled within-interval noise is the sensor's, within 5 of its
  // standard errors sigma / sqrt(2 dof).
  ASSERT_TRUE(r.noise.valid());
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(r.noise.per_channel(j), o.sensor.noise(j),
                5.0 * o.sensor.noise(j) / std::sqrt(2.0 * r.noise.degrees_of_freedom) +
                    0.05 * o.sensor.noise(j));
  }
}

// Runs shorter than the minimum are dropped and reported: with
// min_samples 250 only the 600-sample initial rest is kept of the
// noise-free recording, and the 35 positions of 180 samples are dropped.
TEST(StaticDetectTest, ReportsShortRunsAsDropped) {
  const HandHeldOptions o = TestRecording(0.0);
  std::vector<HandHeldPosition> truth;
  const Dataset rec = SimulateHandHeld(o, &truth);
  StaticDetectOptions options;
  options.min_samples = 250;
  const StaticDetection d = DetectStaticIntervals(rec.samples, nullptr, options);
  ASSERT_EQ(d.intervals.size(), 1u) << d.summary;
  EXPECT_EQ(d.intervals[0].count, o.initial_samples);
  EXPECT_EQ(d.dropped_short, o.positions - 1);
  ASSERT_EQ(d.dropped.size(), truth.size() - 1);
  for (std::size_t k = 1; k < truth.size(); ++k) {
    EXPECT_EQ(d.dropped[k - 1].begin, truth[k].begin);
    EXPECT_EQ(d.dropped[k - 1].end, truth[k].end);
    EXPECT_EQ(d.dropped[k - 1].reason, "too short");
  }
  EXPECT_EQ(d.moving_samples, static_cast<int>(rec.samples.size()) - o.initial_samples);
  EXPECT_NE(d.summary.find("35 still run(s) dropped as too short"), std::string::npos)
      << d.summary;
}

TEST(StaticDetectTest, RejectsBadInput) {
  std::vector<Sample> few(10);
  EXPECT_THROW(DetectStaticIntervals(few, nullptr), std::invalid_argument);
  StaticDetectOptions bad;
  bad.threshold_factor = 1.0;
  std::vector<Sample> many(200);
  EXPECT_THROW(DetectStaticIntervals(many, nullptr, bad), std::invalid_argument);
  std::vector<Eigen::Vector3d> accel(199);
  EXPECT_THROW(DetectStaticIntervals(many, &accel), std::invalid_argument);
  HandHeldOptions h;
  h.positions = 0;
  EXPECT_THROW(SimulateHandHeld(h), std::invalid_argument);
}

// The accelerometer gates the intervals too: a constant field with a moving
// accelerometer is not still.
TEST(StaticDetectTest, AccelerometerMustBeStillToo) {
  const HandHeldOptions o = TestRecording(0.0);
  std::vector<HandHeldPosition> truth;
  const Dataset rec = SimulateHandHeld(o, &truth);
  std::vector<Sample> constant = rec.samples;
  std::vector<Eigen::Vector3d> accel;
  for (std::size_t i = 0; i < rec.samples.size(); ++i) {
    constant[i].b = Eigen::Vector3d(21.3, -4.7, 30.2);
    accel.push_back(rec.samples[i].b / 5.0);
  }
  const StaticDetection d = DetectStaticIntervals(constant, &accel);
  ASSERT_EQ(d.intervals.size(), truth.size()) << d.summary;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    EXPECT_EQ(d.intervals[k].begin, truth[k].begin);
    EXPECT_EQ(d.intervals[k].end, truth[k].end);
  }
}


// The program: simulate --hand-held writes t_s,bx,by,bz; calibrate
// --static-detect finds the positions, says so on standard error and in the
// JSON, and (noise-free, 17 digits) recovers the offset to rounding.
TEST(StaticDetectCliTest, SimulateHandHeldThenCalibrate) {
  const auto dir = testing::ScratchDir();
  const auto csv = dir / "hand.csv";
  const auto json_path = dir / "out.json";
  const auto sim = testing::RunMagcal(
      "simulate --hand-held 30 --hold 150 --move 80 --matrix "
      "1.0731,0.0412,-0.0287,0.0195,0.9463,0.0338,-0.0351,0.0226,1.0214 "
      "--offset 7.318,-12.641,4.277 --field 48.37 --seed 77 -o '" + csv.string() + "'");
  ASSERT_EQ(sim.status, 0) << sim.err;
  const auto run = testing::RunMagcal("calibrate '" + csv.string() +
                                      "' --static-detect --field 48.37 --json '" +
                                      json_path.string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_NE(run.err.find("static-detect: "), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("30 static interval(s)"), std::string::npos) << run.err;
  const nlohmann::json j = nlohmann::json::parse(testing::ReadText(json_path));
  const auto& sd = j.at("static_detect");
  EXPECT_EQ(sd.at("intervals").get<int>(), 30);
  EXPECT_EQ(sd.at("samples").size(), 30u);
  EXPECT_EQ(sd.at("transitions").get<int>(), 29);
  EXPECT_EQ(sd.at("moving_samples").get<int>(), 29 * 80);
  EXPECT_EQ(j.at("fit").at("points").get<int>(), 30);
  const double truth[3] = {7.318, -12.641, 4.277};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(j.at("calibration").at("offset")[i].get<double>(), truth[i], 1e-9);
  }
  // Turntable data have no recording to detect in.
  const auto table = dir / "table.csv";
  ASSERT_EQ(testing::RunMagcal("simulate --samples-per-step 1 -o '" + table.string() + "'")
                .status,
            0);
  const auto bad = testing::RunMagcal("calibrate '" + table.string() + "' --static-detect");
  EXPECT_NE(bad.status, 0);
  EXPECT_NE(bad.err.find("turntable"), std::string::npos) << bad.err;
}

std::string SharedData(const std::string& name) {
  return testing::RealDataPath(name);
}

// The Xsens record of imu_tk: "t x y z" per line, raw counts.
std::vector<Sample> ReadXsens(const std::string& path) {
  std::ifstream in(path);
  std::vector<Sample> samples;
  Sample s;
  while (in >> s.t_s >> s.b(0) >> s.b(1) >> s.b(2)) samples.push_back(s);
  return samples;
}

// imu_tk's calibration file: T (3x3), K (3x3), bias (3).
bool ReadImuTkCalib(const std::string& path, Eigen::Matrix3d* t, Eigen::Matrix3d* k,
                    Eigen::Vector3d* bias) {
  std::ifstream in(path);
  for (int i = 0; i < 9; ++i) in >> (*t)(i / 3, i % 3);
  for (int i = 0; i < 9; ++i) in >> (*k)(i / 3, i % 3);
  for (int i = 0; i < 3; ++i) in >> (*bias)(i);
  return static_cast<bool>(in);
}

// imu_tk's own example: an Xsens accelerometer at rest for about 50 s, then
// turned by hand through 37 static poses. Accelerometer multi-position
// calibration is the magnetometer's math with |a| = g. The initial rest is
// a static interval like the others (imu_tk, too, takes it as one of its
// intervals: its detector runs over the whole record, the first 50 s giving
// only the threshold), so 1 + 37 = 38 intervals; 37 transitions between
// them. The fit of the 38 means (g = 9.81744, imu_tk's) is compared with
// imu_tk's a = T K (raw - bias) in gauge-free terms: the offset (imu_tk's
// bias) and the sensitivities s_j = sqrt((W W^T)_jj), W = (T K)^-1. The
// means scatter about the fitted ellipsoid by more than their standard
// errors say (reduced chi-square about 17: a pose's mean is off by more
// than its sample standard deviation / sqrt(n), as where the noise is not
// white or the hand-held pose drifts), and the fit's standard errors,
// computed from the step weights, do not include that; scaled by sqrt(reduced chi-square) (Birge's ratio) they
// do. imu_tk fits the same model to the same poses (a fixed number of
// samples from each, unit weights): the two agree within 4 of those scaled
// standard errors.
TEST(StaticDetectRealTest, XsensAccelerometerPoses) {
  const std::string path = SharedData("imu_tk-xsens-acc/xsens_acc.mat");
  const std::vector<Sample> samples = ReadXsens(path);
  if (samples.empty()) GTEST_SKIP() << "shared data not found: " << path;
  ASSERT_EQ(samples.size(), 51175u);
  Eigen::Matrix3d t, k;
  Eigen::Vector3d bias;
  ASSERT_TRUE(ReadImuTkCalib(SharedData("imu_tk-xsens-acc/reference_test_imu_acc.calib"), &t,
                             &k, &bias));
  StaticDetectOptions o;
  o.init_samples = 5000;  // the first 50 s at 100 Hz: at rest
  o.min_duration_s = 1.0;
  const StaticDetection d = DetectStaticIntervals(samples, nullptr, o);
  std::printf("xsens: %s\n", d.summary.c_str());
  ASSERT_EQ(d.intervals.size(), 38u) << d.summary;
  EXPECT_GT(d.intervals[0].duration_s, 45.0);
  EXPECT_EQ(d.transitions, 37);
  // The quiet level from the 10 % quantile instead of the initial rest
  // finds the same poses.
  const StaticDetection q = DetectStaticIntervals(samples, nullptr);
  EXPECT_EQ(q.intervals.size(), 38u) << q.summary;

  Dataset rec;
  rec.samples = samples;
  const double g = 9.81744;
  const FitResult f = FitCalibration(StaticDataset(rec, d), FieldFit(g));
  ASSERT_TRUE(f.IsSolutionUsable()) << f.summary.message;
  ASSERT_TRUE(f.uncertainty.covariance_ok);
  const Eigen::Matrix3d m_imutk = t * k;
  const GaugeFreeParameters ref = GaugeFree(Calibration{m_imutk, bias});
  const double birge = std::sqrt(std::max(f.summary.reduced_chi_square, 1.0));
  for (int j = 0; j < 3; ++j) {
    const double so = birge * f.uncertainty.offset_std(j);
    const double ss = birge * f.uncertainty.sensitivity_std(j);
    const double d_offset = std::abs(f.calibration.offset(j) - bias(j));
    const double ds = std::abs(f.gauge_free.sensitivity(j) - ref.sensitivity(j));
    std::printf("  axis %d: offset %.3f (imu_tk %.3f; scaled std %.3f, %.2f of them), "
                "sensitivity %.4f counts per m/s^2 (imu_tk %.4f; scaled std %.4f, %.2f of "
                "them)\n",
                j, f.calibration.offset(j), bias(j), so, d_offset / so, f.gauge_free.sensitivity(j),
                ref.sensitivity(j), ss, ds / ss);
    EXPECT_LT(d_offset, 4.0 * so) << j;
    EXPECT_LT(ds, 4.0 * ss) << j;
  }
  const Eigen::Matrix3d mtm = f.calibration.matrix.transpose() * f.calibration.matrix;
  const Eigen::Matrix3d ref_mtm = m_imutk.transpose() * m_imutk;
  std::printf(
      "  |M^T M - imu_tk's| / |imu_tk's| = %.2e; residual rms %.4f m/s^2, "
      "reduced chi-square %.2f\n",
      (mtm - ref_mtm).norm() / ref_mtm.norm(), f.points.residual_rms,
      f.summary.reduced_chi_square);
}

}  // namespace
}  // namespace magcal
