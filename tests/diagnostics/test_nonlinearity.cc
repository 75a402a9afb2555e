// Tests of the nonlinearity measures: best circle and sphere, harmonics, noise floor.
#include "magcal/nonlinearity.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "magcal/closed_form.h"
#include "magcal/simulator.h"
#include "magcal/units.h"
#include "test_util.h"

namespace magcal {
namespace {

using testing::NonDiagonalSensor;

Calibration TrueCalibration(const SensorModel& s) {
  Calibration c;
  c.matrix = s.w.inverse();
  c.offset = s.offset;
  return c;
}

// The seed design with the turntable axis east-west (f_a = 0, f_p = F):
// every channel of every sweep is then a pure sinusoid of amplitude
// A_jk = F sqrt(W_jp^2 + W_jq^2) about zero before the offset (docs/MATH.md
// section 2), so the nonlinearity's harmonics are exact.
SimulatorOptions EastWest(const SensorModel& sensor) {
  SimulatorOptions sim;
  sim.sensor = sensor;
  sim.field.magnitude = 48.37;
  sim.field.axis_azimuth_deg = 90.0;
  sim.samples_per_step = 1;
  sim.start_deg = 0.0;
  return sim;
}

double RawAmplitude(const Eigen::Matrix3d& w, double fp, Sweep k, int j) {
  int p, q;
  TurningAxes(k, &p, &q);
  return fp * std::hypot(w(j, p), w(j, q));
}

TEST(ExpectedMaxAbsNormal, ClosedFormsForOneAndTwo) {
  // n = 1: E|Z| = sqrt(2 / pi). n = 2: E max(|Z1|, |Z2|) = 2 / sqrt(pi)
  // (max(|Z1|, |Z2|) = (|Z1 + Z2| + |Z1 - Z2|) / 2 and Z1 +- Z2 ~ N(0, 2)).
  // Simpson with h = 0.005 is good to a few 1e-12.
  EXPECT_NEAR(ExpectedMaxAbsNormal(1), std::sqrt(2.0 / kPi), 1e-10);
  EXPECT_NEAR(ExpectedMaxAbsNormal(2), 2.0 / std::sqrt(kPi), 1e-10);
  EXPECT_EQ(ExpectedMaxAbsNormal(0), 0.0);
  // About 3 for the seed design's 360 steps (docs/MATH.md section 6), rising
  // like sqrt(2 ln n).
  EXPECT_GT(ExpectedMaxAbsNormal(360), 3.0);
  EXPECT_LT(ExpectedMaxAbsNormal(360), 3.3);
  EXPECT_GT(ExpectedMaxAbsNormal(1000000), ExpectedMaxAbsNormal(360));
}

// A linear sensor calibrated with its truth lies on circles and the sphere
// exactly, with the axis off east-west too (f_a != 0: the circles are small
// circles of the sphere, radius f_p).
TEST(Nonlinearity, PerfectCircleGivesZero) {
  SimulatorOptions sim = EastWest(NonDiagonalSensor());
  sim.field.axis_azimuth_deg = 61.3;
  const Dataset data = SimulateTurntable(sim);
  const NonlinearityResult r =
      AnalyzeNonlinearity(data, TrueCalibration(sim.sensor));
  const Eigen::Vector3d f = sim.field.InTable();
  const double fp = std::hypot(f(1), f(2));  // t1 is the turntable axis
  ASSERT_EQ(r.sweeps.size(), 3u);
  for (const SweepNonlinearity& k : r.sweeps) {
    SCOPED_TRACE(ToString(k.sweep));
    ASSERT_TRUE(k.circle.IsSolutionUsable()) << ToString(k.circle.status);
    EXPECT_NEAR(k.circle.max_deviation, 0.0, 1e-9);
    EXPECT_NEAR(k.circle.rms_deviation, 0.0, 1e-9);
    EXPECT_NEAR(k.circle.radius, fp, 1e-9);
    EXPECT_NEAR(k.circle.centre(k.p), 0.0, 1e-9);
    EXPECT_NEAR(k.circle.centre(k.q), 0.0, 1e-9);
    EXPECT_NEAR(k.circle.centre(SweepIndex(k.sweep)), f(0), 1e-9);  // f_a
    EXPECT_NEAR(k.axial_stddev, 0.0, 1e-9);
    EXPECT_NEAR(k.circle.radial_harmonics.norm(), 0.0, 1e-9);
    ASSERT_TRUE(k.harmonics.valid);
    EXPECT_NEAR(k.harmonics.relative_h2(k.p), 0.0, 1e-9);
    EXPECT_NEAR(k.harmonics.relative_h3(k.q), 0.0, 1e-9);
    EXPECT_TRUE(std::isnan(k.harmonics.relative_h2(SweepIndex(k.sweep))));
    // One sample per step: no within-step scatter, no noise floor.
    EXPECT_TRUE(std::isnan(k.circle.noise_floor));
  }
  ASSERT_TRUE(r.sphere.IsSolutionUsable());
  EXPECT_NEAR(r.sphere.max_deviation, 0.0, 1e-9);
  EXPECT_NEAR(r.sphere.radius, sim.field.magnitude, 1e-9);
  EXPECT_LT(r.sphere.centre.norm(), 1e-9);
  EXPECT_FALSE(r.warnings.empty());  // says that the noise is unknown
}

// Cubic k3, sensor not diagonal, truth calibration, f_a = 0. The reading
// is odd in B (y + k3 y^3 with y = W B), and the steps theta and
// theta + 180 deg give B and -B, so each calibrated sweep is symmetric
// about the origin: the best circle is centred there (the cost is even in
// c and the Kasa start is 0), R = mean_i |p_i| and d_i = |p_i| - R exactly.
// The 3rd harmonic of raw channel j, y = A cos(phi): k3 A^3 cos^3 =
// k3 A^3 (3 cos(phi) + cos(3 phi)) / 4, so h1 = A + 3 k3 A^3 / 4,
// h3 = k3 A^3 / 4, h3 / h1 = k3 A^2 / (4 + 3 k3 A^2), and h2 = 0.
TEST(Nonlinearity, CubicTermGivesTheAnalyticDeviationAndThirdHarmonic) {
  SensorModel sensor = NonDiagonalSensor();
  sensor.k3 << 2.13e-6, -1.37e-6, 3.41e-6;  // per raw unit^2
  const SimulatorOptions sim = EastWest(sensor);
  const Dataset data = SimulateTurntable(sim);
  const Calibration cal = TrueCalibration(sensor);
  const NonlinearityResult r = AnalyzeNonlinearity(data, cal);
  ASSERT_EQ(r.sweeps.size(), 3u);
  for (const SweepNonlinearity& k : r.sweeps) {
    SCOPED_TRACE(ToString(k.sweep));
    ASSERT_TRUE(k.circle.IsSolutionUsable());
    const std::vector<Step> steps = data.StepsOf(k.sweep);
    std::vector<double> radius;
    for (const Step& s : steps) {
      const Eigen::Vector3d field =
          FieldInSensor(sim.field, k.sweep, s.angle_deg);
      const Eigen::Vector3d p = cal.Apply(sensor.Reading(field));
      radius.push_back(std::hypot(p(k.p), p(k.q)));
    }
    double mean = 0.0;
    for (double x : radius) mean += x;
    mean /= static_cast<double>(radius.size());
    double max_dev = 0.0, sum_sq = 0.0;
    for (double x : radius) {
      max_dev = std::max(max_dev, std::abs(x - mean));
      sum_sq += (x - mean) * (x - mean);
    }
    EXPECT_NEAR(k.circle.radius, mean, 1e-9);
    EXPECT_NEAR(k.circle.max_deviation, max_dev, 1e-9);
    EXPECT_NEAR(k.circle.rms_deviation,
                std::sqrt(sum_sq / static_cast<double>(radius.size())), 1e-9);
    EXPECT_NEAR(k.circle.max_deviation_percent, 100.0 * max_dev / mean, 1e-9);
    EXPECT_GT(k.circle.max_deviation, 1e-3);  // the test has teeth
    const int imax = k.circle.index_at_max;
    EXPECT_NEAR(std::abs(radius[static_cast<std::size_t>(imax)] - mean),
                max_dev, 1e-9);
    EXPECT_EQ(k.circle.angle_deg_at_max,
              steps[static_cast<std::size_t>(imax)].angle_deg);
    ASSERT_TRUE(k.harmonics.valid);
    for (int j : {k.p, k.q}) {
      const double a = RawAmplitude(sensor.w, sim.field.magnitude, k.sweep, j);
      const double ka2 = sensor.k3(j) * a * a;
      EXPECT_NEAR(k.harmonics.h3(j), std::abs(sensor.k3(j)) * a * a * a / 4.0,
                  1e-9);
      EXPECT_NEAR(k.harmonics.h1(j),
                  std::abs(a + 0.75 * sensor.k3(j) * a * a * a), 1e-9);
      EXPECT_NEAR(k.harmonics.relative_h3(j), std::abs(ka2 / (4.0 + 3.0 * ka2)),
                  1e-12);
      EXPECT_NEAR(k.harmonics.relative_h2(j), 0.0, 1e-12);
    }
  }
}

// The first-order analytic deviation of a cubic term. Diagonal W = diag(s)
// with k3_j = kappa / (s_j F)^2, so that every calibrated channel is
// F (cos a + kappa cos^3 a): then |p|^2 = F^2 (1 + 2 kappa (cos^4 + sin^4)
// + O(kappa^2)) with cos^4 + sin^4 = 3/4 + cos(4a) / 4, and
//   d(a) = F kappa cos(4a) / 4 + O(F kappa^2):
// max |d| = F kappa / 4 = (k3 A^3 / 4) / s, the 3rd harmonic in field units,
// at a multiple of 45 deg (cos 4a = +-1; the neglected order picks which).
// Tolerance F kappa^2 for the neglected order.
TEST(Nonlinearity, CubicDeviationToFirstOrder) {
  SensorModel sensor;
  sensor.w = Eigen::Vector3d(1.0731, 0.9418, 1.1123).asDiagonal();
  sensor.offset << 3.719, -1.284, 0.4517;
  SimulatorOptions sim = EastWest(sensor);
  const double f = sim.field.magnitude;
  const double kappa = 1.83e-3;
  for (int j = 0; j < 3; ++j) {
    sim.sensor.k3(j) = kappa / std::pow(sensor.w(j, j) * f, 2);
  }
  const Dataset data = SimulateTurntable(sim);
  const NonlinearityResult r =
      AnalyzeNonlinearity(data, TrueCalibration(sim.sensor));
  for (const SweepNonlinearity& k : r.sweeps) {
    SCOPED_TRACE(ToString(k.sweep));
    // The 1-deg steps include a = 0 (mod 45): the field angle of step theta
    // is 116 - theta deg (inclination 64 deg, axis east-west).
    EXPECT_NEAR(k.circle.max_deviation, f * kappa / 4.0, f * kappa * kappa);
    EXPECT_NEAR(k.circle.rms_deviation, f * kappa / (4.0 * std::sqrt(2.0)),
                f * kappa * kappa);
    // Without the table angle, the 4th harmonic of d against the point's
    // polar angle carries the same F kappa / 4, and orders 1-3 vanish to
    // first order.
    EXPECT_NEAR(k.circle.radial_harmonics(3), f * kappa / 4.0,
                f * kappa * kappa);
    for (int n = 0; n < 3; ++n) {
      EXPECT_NEAR(k.circle.radial_harmonics(n), 0.0, f * kappa * kappa);
    }
    const double polar =
        std::fmod(k.circle.polar_angle_deg_at_max + 360.0, 45.0);
    EXPECT_TRUE(polar < 1e-6 || polar > 45.0 - 1e-6) << polar;
  }
}

// Quadratic k2: k2 A^2 cos^2(phi) = k2 A^2 (1 + cos(2 phi)) / 2, so
// h2 / h1 = k2 A / 2 exactly, no 3rd harmonic, and the mean of the channel
// moves by k2 A^2 / 2 (docs/MATH.md section 6).
TEST(Nonlinearity, QuadraticTermGivesTheSecondHarmonic) {
  SensorModel sensor = NonDiagonalSensor();
  sensor.k2 << 4.71e-4, -2.93e-4, 6.17e-4;
  const SimulatorOptions sim = EastWest(sensor);
  const Dataset data = SimulateTurntable(sim);
  const NonlinearityResult r =
      AnalyzeNonlinearity(data, TrueCalibration(sensor));
  for (const SweepNonlinearity& k : r.sweeps) {
    SCOPED_TRACE(ToString(k.sweep));
    ASSERT_TRUE(k.harmonics.valid);
    for (int j : {k.p, k.q}) {
      const double a = RawAmplitude(sensor.w, sim.field.magnitude, k.sweep, j);
      EXPECT_NEAR(k.harmonics.h2(j), std::abs(sensor.k2(j)) * a * a / 2.0,
                  1e-9);
      EXPECT_NEAR(k.harmonics.h1(j), a, 1e-9);
      EXPECT_NEAR(k.harmonics.relative_h2(j), std::abs(sensor.k2(j)) * a / 2.0,
                  1e-12);
      EXPECT_NEAR(k.harmonics.relative_h3(j), 0.0, 1e-12);
      EXPECT_NEAR(k.harmonics.mean(j),
                  sensor.offset(j) + sensor.k2(j) * a * a / 2.0, 1e-9);
    }
    EXPECT_GT(k.circle.max_deviation, 1e-3);
  }
}

// E[max |Z|^2] by the same survival-function integral as the library's mean:
// E[M^2] = integral_0^inf 2 x (1 - erf(x / sqrt 2)^n) dx (trapezoid, fine
// grid); used only to derive the tolerance below.
double SecondMomentMaxAbsNormal(long n) {
  const double h = 1e-3;
  double sum = 0.0;
  for (double x = h; x < 40.0; x += h) {
    sum +=
        2.0 * x * -std::expm1(n * std::log1p(-std::erfc(x / std::sqrt(2.0))));
  }
  return sum * h;
}

// Noise only: a linear sensor with isotropic noise after calibration
// (W = s R, R a rotation: not diagonal, M W = I, equal sigma per channel),
// truth calibration. Averaged over 20 seeds (60 circles of N = 360 and 20
// spheres of N = 1080), max |d| / noise_floor must be 1 within
// 4 SD(max) / (E[max] sqrt(count)) (the Monte Carlo error, SD(max) from the
// second moment above) plus 4 x 0.4 % for the pooled noise estimate behind
// the floor (3 x 360 x 9 = 9720 degrees of freedom a seed, relative SD of
// sigma 1 / sqrt(2 x 9720) = 0.7 %, over 20 seeds 0.16 %; 0.4 % allows for
// the deviations not being exactly independent Gaussians).
TEST(Nonlinearity, NoiseOnlyMaximumIsNearTheNoiseFloor) {
  SensorModel sensor;
  sensor.w = 1.0731 * Eigen::AngleAxisd(
                          0.0613, Eigen::Vector3d(0.3, -0.5, 0.81).normalized())
                          .toRotationMatrix();
  sensor.offset << 3.719, -1.284, 0.4517;
  sensor.noise = Eigen::Vector3d::Constant(0.213);
  SimulatorOptions sim = EastWest(sensor);
  sim.samples_per_step = 10;
  const int seeds = 20;
  double circle_ratio = 0.0, sphere_ratio = 0.0;
  int circles = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    sim.seed = 7000 + static_cast<std::uint64_t>(seed);
    const Dataset data = SimulateTurntable(sim);
    const NonlinearityResult r =
        AnalyzeNonlinearity(data, TrueCalibration(sensor));
    for (const SweepNonlinearity& k : r.sweeps) {
      ASSERT_TRUE(std::isfinite(k.circle.noise_floor));
      circle_ratio += k.circle.max_deviation / k.circle.noise_floor;
      ++circles;
    }
    sphere_ratio += r.sphere.max_deviation / r.sphere.noise_floor;
    // The radial noise of a step mean: sigma / (s sqrt(10)).
    EXPECT_NEAR(
        r.sweeps[0].circle.radial_noise, 0.213 / (1.0731 * std::sqrt(10.0)),
        0.213 / (1.0731 * std::sqrt(10.0)) * 4.0 / std::sqrt(2.0 * 9720));
  }
  auto tolerance = [](long n, int count) {
    const double mean = ExpectedMaxAbsNormal(n);
    const double sd = std::sqrt(SecondMomentMaxAbsNormal(n) - mean * mean);
    return 4.0 * sd / (mean * std::sqrt(static_cast<double>(count))) +
           4.0 * 0.004;
  };
  EXPECT_NEAR(circle_ratio / circles, 1.0, tolerance(360, circles));
  EXPECT_NEAR(sphere_ratio / seeds, 1.0, tolerance(1080, seeds));
}

// Pooled within-step noise: the pooled variance has nu = sum (n_s - 1)
// degrees of freedom, relative SD of sigma about 1 / sqrt(2 nu); tolerance 4.
TEST(Nonlinearity, PooledNoiseRecoversTheSimulatedSigma) {
  SensorModel sensor = NonDiagonalSensor();
  sensor.noise << 0.0437, 0.0291, 0.0613;
  SimulatorOptions sim = EastWest(sensor);
  sim.samples_per_step = 100;
  sim.seed = 1057;
  const Dataset data = SimulateTurntable(sim);
  const NoiseEstimate e = EstimateStepNoise(data);
  ASSERT_TRUE(e.valid());
  EXPECT_EQ(e.degrees_of_freedom, 3 * 360 * 99);
  EXPECT_EQ(e.steps_used, 3 * 360);
  const double tol =
      4.0 / std::sqrt(2.0 * static_cast<double>(e.degrees_of_freedom));
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(e.per_channel(j) / sensor.noise(j), 1.0, tol)
        << "channel " << j;
  }
}

// Free rotation with sweep labels and no angles (hand turns): circles and
// sphere, no harmonics, no table angle, no noise floor.
TEST(Nonlinearity, SweepsWithoutAnglesGiveCirclesButNoHarmonics) {
  const SensorModel sensor = NonDiagonalSensor();
  SimulatorOptions sim = EastWest(sensor);
  sim.step_deg = 2.5;
  const Dataset turntable = SimulateTurntable(sim);
  Dataset data;
  data.kind = DataKind::kFreeRotation;
  for (const Step& s : turntable.steps) {
    Sample sample;
    sample.sweep = s.sweep;
    sample.b = s.mean;
    data.samples.push_back(sample);
  }
  const NonlinearityResult r =
      AnalyzeNonlinearity(data, TrueCalibration(sensor));
  ASSERT_EQ(r.sweeps.size(), 3u);
  for (const SweepNonlinearity& k : r.sweeps) {
    EXPECT_FALSE(k.has_angles);
    EXPECT_FALSE(k.harmonics.valid);
    EXPECT_TRUE(std::isnan(k.circle.angle_deg_at_max));
    EXPECT_TRUE(std::isfinite(k.circle.polar_angle_deg_at_max));
    EXPECT_NEAR(k.circle.max_deviation, 0.0, 1e-9);
  }
  EXPECT_NEAR(r.sphere.radius, sim.field.magnitude, 1e-9);
}

TEST(Nonlinearity, DegenerateInputIsAStatusNotAnException) {
  Dataset data;
  data.kind = DataKind::kFreeRotation;
  for (int i = 0; i < 5; ++i) {
    Sample s;
    s.sweep = Sweep::kZ;
    s.b = Eigen::Vector3d(1.0 + i, 2.0 + 2.0 * i, 0.5);  // on a line
    data.samples.push_back(s);
  }
  const NonlinearityResult r = AnalyzeNonlinearity(data, Calibration{});
  ASSERT_EQ(r.sweeps.size(), 1u);
  EXPECT_EQ(r.sweeps[0].circle.status, ShapeFitStatus::kDegenerate);
  EXPECT_EQ(r.sphere.status, ShapeFitStatus::kDegenerate);
  NonlinearityOptions bad;
  bad.max_iterations = 0;
  EXPECT_THROW(AnalyzeNonlinearity(data, Calibration{}, bad),
               std::invalid_argument);
}

// With the sine-fit closed form's calibration (diagonal M, offsets from
// eq 8) on a non-diagonal sensor, the non-orthogonality the closed form
// ignores turns each circle into an ellipse: a deviation that the
// harmonics of the raw channels (all zero here) do not show.
TEST(Nonlinearity, ClosedFormCalibrationLeavesTheEllipseOfNonOrthogonality) {
  const SimulatorOptions sim = EastWest(NonDiagonalSensor());
  const Dataset data = SimulateTurntable(sim);
  const ClosedFormResult cf =
      ComputeClosedForm(data, ClosedFormMethod::kSineFit);
  ASSERT_TRUE(cf.IsSolutionUsable());
  const NonlinearityResult r = AnalyzeNonlinearity(data, cf.calibration);
  for (const SweepNonlinearity& k : r.sweeps) {
    // The expected deviation, noise-free: the calibrated (p, q) points lie
    // on an ellipse about its centre c. The 360 steps of 1 deg come in
    // antipodal pairs about c, so c and R = mean |p_i - c| are a stationary
    // point of sum (|p_i - c| - R)^2 (the gradient's terms cancel in pairs):
    // the best circle, and max |d| = max_i ||p_i - c| - R|. To first order
    // in the ellipse's flattening (a - b) / (a + b) (half the cosine of the
    // angle between rows p and q of W restricted to columns p, q: 2.4 %,
    // 1.9 %, 1.5 % for sweeps x, y, z here, measured 2.45, 1.87, 1.47 %)
    // that is 100 (a - b) / (a + b) percent; the exact value below is what
    // the fit must converge to (1e-6 of a percent: noise-free data), and
    // the first-order values put it above 1 %.
    std::vector<Eigen::Vector2d> pts;
    for (const Step& st : data.steps) {
      if (st.sweep != k.sweep) continue;
      const Eigen::Vector3d c = cf.calibration.Apply(st.mean);
      pts.emplace_back(c(k.p), c(k.q));
    }
    ASSERT_EQ(pts.size(), 360u);
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    for (const Eigen::Vector2d& v : pts) centre += v;
    centre /= static_cast<double>(pts.size());
    double radius = 0.0;
    for (const Eigen::Vector2d& v : pts) radius += (v - centre).norm();
    radius /= static_cast<double>(pts.size());
    double worst = 0.0;
    for (const Eigen::Vector2d& v : pts) {
      worst = std::max(worst, std::abs((v - centre).norm() - radius));
    }
    EXPECT_NEAR(k.circle.radius, radius, 1e-7 * radius);
    EXPECT_NEAR(k.circle.max_deviation_percent, 100.0 * worst / radius, 1e-6)
        << ToString(k.sweep);
    std::printf("[ sweep %s: max deviation %.4f %% of R ]\n", ToString(k.sweep),
                k.circle.max_deviation_percent);
    EXPECT_GT(k.circle.max_deviation_percent, 1.0);  // the ellipse is there
    EXPECT_NEAR(k.harmonics.relative_h2(k.p), 0.0, 1e-12);
    EXPECT_NEAR(k.harmonics.relative_h3(k.p), 0.0, 1e-12);
  }
}

// kSuccess keeps the JSON contract's spelling "converged".
TEST(Nonlinearity, StatusNames) {
  EXPECT_STREQ(ToString(ShapeFitStatus::kNotRun), "not_run");
  EXPECT_STREQ(ToString(ShapeFitStatus::kSuccess), "converged");
  EXPECT_STREQ(ToString(ShapeFitStatus::kMaxIterations), "max_iterations");
  EXPECT_STREQ(ToString(ShapeFitStatus::kDegenerate), "degenerate");
}

}  // namespace
}  // namespace magcal
