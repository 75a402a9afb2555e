// Tests of the closed-form constants (eqs 6-11): literal and sine-fit forms.
#include "magcal/closed_form.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cli/views/json_view.h"
#include "magcal/simulator.h"
#include "magcal/units.h"
#include "test_util.h"

namespace magcal {
namespace {

using ::testing::HasSubstr;
using testing::EigenNear;

SimulatorOptions NoiseFreeDiagonal() {
  SimulatorOptions sim;
  sim.sensor.w = Eigen::Vector3d(1.0731, 0.9418, 1.1123).asDiagonal();
  sim.sensor.offset << 3.719, -1.284, 0.4517;
  sim.samples_per_step = 1;
  sim.field.axis_azimuth_deg = 90.0;  // east-west: no axial field
  return sim;
}

TEST(SineFit, RecoversTheDiagonalSensorExactly) {
  const SimulatorOptions sim = NoiseFreeDiagonal();
  const ClosedFormResult r =
      ComputeClosedForm(SimulateTurntable(sim), ClosedFormMethod::kSineFit);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.message;
  EXPECT_TRUE(r.warnings.empty());
  EXPECT_TRUE(EigenNear(r.calibration.offset, sim.sensor.offset, 1e-9));
  EXPECT_TRUE(EigenNear(r.additive, -sim.sensor.offset, 1e-9));
  // Axis east-west: the perpendicular field is all of F, so A_jj = F w_j.
  const Eigen::Vector3d w = sim.sensor.w.diagonal();
  EXPECT_TRUE(EigenNear(r.channel_amplitude, sim.field.magnitude * w, 1e-9));
  // eq 11: m_jj = A_min / A_jj = w_min / w_j.
  EXPECT_TRUE(EigenNear(r.multiplicative, w.cwiseInverse() * w.minCoeff(), 1e-9));
  // The calibration maps onto the field, 1 when none is given: M = diag(m)
  // / (w_min F) = diag(1 / (F w_j)), and b0 = -M o.
  const Eigen::Matrix3d m = (w * sim.field.magnitude).cwiseInverse().asDiagonal();
  EXPECT_TRUE(EigenNear(r.calibration.matrix, m, 1e-9));
  EXPECT_TRUE(EigenNear(r.calibration.Bias(), Eigen::Vector3d(-m * sim.sensor.offset), 1e-9));
  EXPECT_FALSE(r.field_given);
}

// With the field given, every step's calibrated field has that magnitude:
// M = diag(1 / w_j) when it is the simulated one, for both forms.
TEST(ClosedForm, MapsOntoTheGivenField) {
  const SimulatorOptions sim = NoiseFreeDiagonal();
  ClosedFormOptions options;
  options.field_magnitude = sim.field.magnitude;
  const Dataset data = SimulateTurntable(sim);
  for (const ClosedFormMethod method : {ClosedFormMethod::kLiteral, ClosedFormMethod::kSineFit}) {
    const ClosedFormResult r = ComputeClosedForm(data, method, options);
    ASSERT_TRUE(r.IsSolutionUsable()) << r.message;
    EXPECT_TRUE(r.field_given);
    EXPECT_TRUE(EigenNear(r.calibration.matrix,
                          Eigen::Matrix3d(sim.sensor.w.inverse()), 1e-9))
        << ToString(method);
    for (const Step& step : data.steps) {
      EXPECT_NEAR(r.calibration.Apply(step.mean).norm(), sim.field.magnitude, 1e-9);
    }
    // The paper's relative constants stay as eq 11 defines them.
    const Eigen::Vector3d w = sim.sensor.w.diagonal();
    EXPECT_TRUE(EigenNear(r.multiplicative, w.cwiseInverse() * w.minCoeff(), 1e-9));
  }
}

// Sweeps too short for their sinusoid (30 deg: the offset's standard error
// 97 times what whole turns give) make the form weak, with the reason; 120
// deg (5.6 times) does not.
TEST(ClosedForm, SweepTooShortForItsSinusoidIsWeak) {
  SimulatorOptions sim = NoiseFreeDiagonal();
  sim.sweep_deg = 30.0;
  ClosedFormResult r = ComputeClosedForm(SimulateTurntable(sim), ClosedFormMethod::kSineFit);
  EXPECT_EQ(r.status, ClosedFormStatus::kWeak) << r.message;
  EXPECT_THAT(r.message, HasSubstr("too short for its sinusoid"));
  ASSERT_FALSE(r.sweeps.empty());
  EXPECT_NEAR(r.sweeps[0].design_std_ratio, 97.5, 0.5);
  sim.sweep_deg = 120.0;
  r = ComputeClosedForm(SimulateTurntable(sim), ClosedFormMethod::kSineFit);
  EXPECT_TRUE(r.IsSolutionUsable()) << r.message;
  EXPECT_NEAR(r.sweeps[0].design_std_ratio, 5.6, 0.1);
  sim.sweep_deg = 360.0;
  r = ComputeClosedForm(SimulateTurntable(sim), ClosedFormMethod::kSineFit);
  EXPECT_NEAR(r.sweeps[0].design_std_ratio, 1.0, 1e-9);
}

TEST(SineFit, PhasesFollowTheAngleConvention) {
  // Sweep x with the axis east-west: B = R_x(-theta) (0, f2, f3), so
  // B_y = f2 cos + f3 sin, B_z = f3 cos - f2 sin (docs/MATH.md section 2).
  const SimulatorOptions sim = NoiseFreeDiagonal();
  const ClosedFormResult r =
      ComputeClosedForm(SimulateTurntable(sim), ClosedFormMethod::kSineFit);
  const Eigen::Vector3d f = sim.field.InTable();
  const SweepConstants* x = r.Find(Sweep::kX);
  ASSERT_NE(x, nullptr);
  const double wy = sim.sensor.w(1, 1), wz = sim.sensor.w(2, 2);
  EXPECT_NEAR(x->cos_coefficient(1), wy * f(1), 1e-9);
  EXPECT_NEAR(x->sin_coefficient(1), wy * f(2), 1e-9);
  EXPECT_NEAR(x->cos_coefficient(2), wz * f(2), 1e-9);
  EXPECT_NEAR(x->sin_coefficient(2), -wz * f(1), 1e-9);
}

TEST(SineFit, SineFitAtReproducesNoiseFreeStepMeans) {
  // Noise-free steps lie on the fitted sinusoid c + u cos + v sin: at each
  // step's angle SineFitAt gives its mean, in every sweep and channel, and
  // on a 450 deg sweep too (the sine fit does not need whole turns).
  for (const double sweep_deg : {360.0, 450.0}) {
    SimulatorOptions sim = NoiseFreeDiagonal();
    sim.sweep_deg = sweep_deg;
    const Dataset data = SimulateTurntable(sim);
    const ClosedFormResult r =
        ComputeClosedForm(data, ClosedFormMethod::kSineFit);
    for (Sweep k : data.SweepsPresent()) {
      const SweepConstants* c = r.Find(k);
      ASSERT_NE(c, nullptr);
      for (const Step& s : data.StepsOf(k)) {
        EXPECT_TRUE(EigenNear(c->SineFitAt(s.angle_deg), s.mean, 1e-9))
            << s.angle_deg;
      }
    }
  }
}

// eqs 6-11 evaluated by hand, independently of the library's code.
TEST(Literal, EqualsEquations6To11ByHand) {
  SimulatorOptions sim;
  sim.sensor = testing::NonDiagonalSensor();
  sim.sensor.noise = Eigen::Vector3d(0.042, 0.051, 0.037);
  sim.samples_per_step = 10;
  sim.field.axis_azimuth_deg = 71.3;
  sim.seed = 20100930;
  const Dataset data = SimulateTurntable(sim);
  const ClosedFormResult r = ComputeClosedForm(data, ClosedFormMethod::kLiteral);
  // The axis 71.3 deg from north puts f_a = F cos 64 cos 71.3 = 6.8 along it,
  // which the non-diagonal sensor turns into sweep offsets that disagree by
  // f_a (W_jk1 - W_jk2) (up to 0.15, 100 standard errors; closed_form.h): the
  // constants are computed as written, and the assumptions flagged.
  ASSERT_TRUE(r.HasConstants()) << r.message;
  EXPECT_EQ(r.status, ClosedFormStatus::kAssumptionsViolated);
  double mean[3][3], rms[3][3];  // [channel][sweep]
  for (int k = 0; k < 3; ++k) {
    const std::vector<Step> steps = data.StepsOf(kAllSweeps[k]);
    ASSERT_EQ(steps.size(), 360u);
    for (int j = 0; j < 3; ++j) {
      double s = 0;
      for (const Step& st : steps) s += st.mean(j);
      mean[j][k] = s / 360.0;  // eq 6
      double q = 0;
      for (const Step& st : steps) q += (st.mean(j) - mean[j][k]) * (st.mean(j) - mean[j][k]);
      rms[j][k] = std::sqrt(q / 360.0);  // eq 7
    }
  }
  // eq 8: b_x0 = -1/2 (b_xy0 + b_xz0), and likewise for y and z.
  const Eigen::Vector3d b0(-0.5 * (mean[0][1] + mean[0][2]),
                           -0.5 * (mean[1][0] + mean[1][2]),
                           -0.5 * (mean[2][0] + mean[2][1]));
  // eq 9: A_xx = 1/2 (b_xyA + b_xzA)
  const Eigen::Vector3d a(0.5 * (rms[0][1] + rms[0][2]), 0.5 * (rms[1][0] + rms[1][2]),
                          0.5 * (rms[2][0] + rms[2][1]));
  const double a_min = std::min({a(0), a(1), a(2)});  // eq 10
  const Eigen::Vector3d m(a_min / a(0), a_min / a(1), a_min / a(2));  // eq 11
  EXPECT_TRUE(EigenNear(r.additive, b0, 1e-12));
  EXPECT_TRUE(EigenNear(r.channel_amplitude, a, 1e-12));
  EXPECT_TRUE(EigenNear(r.multiplicative, m, 1e-12));
  for (int k = 0; k < 3; ++k) {
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(r.sweeps[k].offset(j), mean[j][k], 1e-12);
      EXPECT_NEAR(r.sweeps[k].amplitude(j), rms[j][k], 1e-12);
    }
  }
  // M = s diag(m) with s mapping the step means onto |B| = 1 in RMS, and
  // b0 = -M o with o = -b0 (eq 8's additive constant).
  double sum2 = 0.0;
  for (const Step& step : data.steps) {
    sum2 += m.cwiseProduct(step.mean + b0).squaredNorm();
  }
  const double s = 1.0 / std::sqrt(sum2 / static_cast<double>(data.steps.size()));
  EXPECT_TRUE(EigenNear(r.calibration.matrix, Eigen::Matrix3d((s * m).asDiagonal()), 1e-12));
  EXPECT_TRUE(EigenNear(r.calibration.Bias(), Eigen::Vector3d(-s * m.cwiseProduct(-b0)), 1e-12));
}

// The paper's own 450 degree sweeps: the literal mean is biased, the sine fit
// is not. For b = c + u cos(theta) + v sin(theta) on theta_i = 0..449 deg the
// first 360 steps average to c; the extra 90 add sum_{i<90} (u cos + v sin), so
//   bias = (u S_c + v S_s) / 450,  S_c = sum_{i=0}^{89} cos(i deg), S_s likewise,
// whose continuous limit is 2 (u + v) / (5 pi), at most 2 sqrt(2) A / (5 pi)
// = 0.18 A (docs/MATH.md section 2).
TEST(Literal, FourHundredFiftyDegreeBiasIsTheAnalyticValue) {
  SimulatorOptions sim = NoiseFreeDiagonal();
  sim.sweep_deg = 450.0;
  const Dataset data = SimulateTurntable(sim);
  const ClosedFormResult lit = ComputeClosedForm(data, ClosedFormMethod::kLiteral);
  const ClosedFormResult sine = ComputeClosedForm(data, ClosedFormMethod::kSineFit);
  double s_c = 0, s_s = 0;
  for (int i = 0; i < 90; ++i) {
    s_c += std::cos(i * kDegToRad);
    s_s += std::sin(i * kDegToRad);
  }
  const Eigen::Vector3d f = sim.field.InTable();  // f(0) = 0: axis east-west
  // Sweep x, channel y: u = w_y f2, v = w_y f3 (PhasesFollowTheAngleConvention).
  const double wy = sim.sensor.w(1, 1);
  const double u = wy * f(1), v = wy * f(2);
  const double expected = (u * s_c + v * s_s) / 450.0;
  const SweepConstants* x = lit.Find(Sweep::kX);
  ASSERT_NE(x, nullptr);
  EXPECT_NEAR(x->offset(1) - sim.sensor.offset(1), expected, 1e-9);
  // The continuous limit plus the Euler-Maclaurin end correction of a 1 deg
  // step: S_c = 180/pi + 1/2, S_s = 180/pi - 1/2, up to O(h/12) = 0.0015.
  const double amplitude = std::hypot(u, v);
  EXPECT_NEAR(expected, 2.0 * (u + v) / (5.0 * kPi) + 0.5 * (u - v) / 450.0,
              0.01 * amplitude / 450.0);
  EXPECT_GT(std::abs(expected), 1.0);  // a bias of uT, larger than the offset
  EXPECT_THAT(magcal::testing::Messages(lit.warnings),
              ::testing::Contains(HasSubstr("not a whole number of turns")));
  EXPECT_THAT(magcal::testing::Codes(lit.warnings),
              ::testing::Each(WarningCode::kLiteralAssumptions));
  // The sine fit shows none.
  ASSERT_TRUE(sine.IsSolutionUsable());
  EXPECT_TRUE(EigenNear(sine.calibration.offset, sim.sensor.offset, 1e-9));
  const Eigen::Vector3d w = sim.sensor.w.diagonal();
  EXPECT_TRUE(EigenNear(sine.multiplicative, w.cwiseInverse() * w.minCoeff(), 1e-9));
}

// Counting 0 and 360 deg both: the mean over 361 steps is (360 c + b(0)) / 361,
// a bias of u / 361 (about 0.13 uT for u = 48.5 uT).
TEST(Literal, RepeatedEndPointBiasAndWarning) {
  SimulatorOptions sim = NoiseFreeDiagonal();
  sim.repeat_end_point = true;
  const Dataset data = SimulateTurntable(sim);
  const ClosedFormResult lit = ComputeClosedForm(data, ClosedFormMethod::kLiteral);
  const Eigen::Vector3d f = sim.field.InTable();
  const double u = sim.sensor.w(1, 1) * f(1);
  EXPECT_NEAR(lit.Find(Sweep::kX)->offset(1) - sim.sensor.offset(1), u / 361.0, 1e-9);
  EXPECT_THAT(magcal::testing::Messages(lit.warnings),
              ::testing::Contains(HasSubstr("end point twice")));
  const ClosedFormResult sine = ComputeClosedForm(data, ClosedFormMethod::kSineFit);
  EXPECT_TRUE(EigenNear(sine.calibration.offset, sim.sensor.offset, 1e-9));
}

// Sweeps whose amplitudes differ (the axis turned between them) are not
// comparable: eq 11's relative scales are off by as much, so the form is
// weak, with the warning, and its constants start the fits only.
TEST(ClosedForm, SweepsThatAreNotComparableMakeItWeak) {
  SimulatorOptions sim = NoiseFreeDiagonal();
  sim.sweeps = "xy";
  Dataset data = SimulateTurntable(sim);
  sim.sweeps = "z";
  sim.field.axis_azimuth_deg = 20.0;  // the z sweep with the axis turned
  for (const Step& s : SimulateTurntable(sim).steps) data.steps.push_back(s);
  for (const ClosedFormMethod method : {ClosedFormMethod::kLiteral, ClosedFormMethod::kSineFit}) {
    const ClosedFormResult r = ComputeClosedForm(data, method);
    EXPECT_EQ(r.status, ClosedFormStatus::kWeak) << r.message;
    EXPECT_TRUE(r.HasConstants());
    EXPECT_THAT(r.message, HasSubstr("amplitude differs"));
    EXPECT_THAT(magcal::testing::Messages(r.warnings),
                ::testing::Contains(HasSubstr("not comparable")));
    EXPECT_THAT(magcal::testing::Codes(r.warnings),
                ::testing::Contains(WarningCode::kSweepsDiffer));
  }
}

TEST(ClosedForm, OneSweepCannotGiveAllChannels) {
  SimulatorOptions sim = NoiseFreeDiagonal();
  sim.sweeps = "x";
  const ClosedFormResult r =
      ComputeClosedForm(SimulateTurntable(sim), ClosedFormMethod::kSineFit);
  EXPECT_FALSE(r.IsSolutionUsable());
  EXPECT_THAT(r.message, HasSubstr("channel x turns in no sweep"));
}

TEST(ClosedForm, TwoSweepsWarnAboutSingleSweepChannels) {
  SimulatorOptions sim = NoiseFreeDiagonal();
  sim.sweeps = "xy";
  const ClosedFormResult r =
      ComputeClosedForm(SimulateTurntable(sim), ClosedFormMethod::kSineFit);
  ASSERT_TRUE(r.IsSolutionUsable());
  EXPECT_TRUE(EigenNear(r.calibration.offset, sim.sensor.offset, 1e-9));
  EXPECT_THAT(
      magcal::testing::Messages(r.warnings),
      ::testing::Contains(HasSubstr("channel x turns only in sweep y")));
}

TEST(ClosedForm, RejectsFreeRotationData) {
  const Dataset d = SimulateFreeRotation(SensorModel{}, 48.5, 100, 3);
  EXPECT_THROW(ComputeClosedForm(d, ClosedFormMethod::kSineFit), std::invalid_argument);
}

// With noise, the sine-fit offset of channel j averages two sweeps of N steps:
// sd(c) = sigma_step / sqrt(N) per sweep, sigma_step / sqrt(2 N) averaged.
TEST(SineFit, NoisyOffsetWithinItsStandardError) {
  SimulatorOptions sim = NoiseFreeDiagonal();
  sim.sensor.noise = Eigen::Vector3d::Constant(0.406);  // MicroMag, per sample
  sim.samples_per_step = 100;
  sim.seed = 77;
  const ClosedFormResult r =
      ComputeClosedForm(SimulateTurntable(sim), ClosedFormMethod::kSineFit);
  const double sigma_step = 0.406 / std::sqrt(100.0);
  const double sd = sigma_step / std::sqrt(2.0 * 360.0);
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(r.calibration.offset(j), sim.sensor.offset(j), 4.0 * sd);  // 4 sigma
  }
}

TEST(ClosedForm, NamesRoundTrip) {
  using S = ClosedFormStatus;
  for (S s : {S::kNotRun, S::kSuccess, S::kTooFewSteps, S::kChannelNotTurning,
              S::kSubnormal, S::kOverflow, S::kAssumptionsViolated, S::kWeak}) {
    S parsed = S::kNotRun;
    ASSERT_TRUE(ClosedFormStatusFromString(ToString(s), &parsed)) << ToString(s);
    EXPECT_EQ(parsed, s);
  }
  EXPECT_STREQ(ToString(S::kChannelNotTurning), "channel_not_turning");
  for (ClosedFormMethod m : {ClosedFormMethod::kLiteral, ClosedFormMethod::kSineFit}) {
    ClosedFormMethod parsed = ClosedFormMethod::kLiteral;
    ASSERT_TRUE(ClosedFormMethodFromString(ToString(m), &parsed)) << ToString(m);
    EXPECT_EQ(parsed, m);
  }
  ClosedFormMethod untouched = ClosedFormMethod::kSineFit;
  EXPECT_FALSE(ClosedFormMethodFromString("literally", &untouched));
  EXPECT_EQ(untouched, ClosedFormMethod::kSineFit);
}

// ---- The closed form's checks of its own assumptions (closed_form.h) ----

// An independent simulator of docs/MATH.md section 2.4, written from the model
// alone: in sweep k the field has f_a along sensor axis k and f_p turning in
// the other two (phase and direction are immaterial to the closed form), the
// reading of one sample is b = W B + o + N(0, sigma^2) per channel, and each
// 1 deg step averages `samples` samples (mean, stddev with divisor n - 1).
Dataset IndependentTurntable(const Eigen::Matrix3d& w, const Eigen::Vector3d& o,
                             double f_a, double f_p, double sigma, int samples,
                             std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  Dataset data;
  data.kind = DataKind::kTurntable;
  for (int k = 0; k < 3; ++k) {
    for (int i = 0; i < 360; ++i) {
      const double t = i * kDegToRad + 0.37 * (k + 1);
      Eigen::Vector3d b;
      b(k) = f_a;
      b((k + 1) % 3) = f_p * std::cos(t);
      b((k + 2) % 3) = f_p * std::sin(t);
      const Eigen::Vector3d clean = w * b + o;
      Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum2 = Eigen::Vector3d::Zero();
      for (int n = 0; n < samples; ++n) {
        const Eigen::Vector3d x = clean + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
        sum += x - clean;
        sum2 += (x - clean).cwiseAbs2();
      }
      Step s;
      s.sweep = kAllSweeps[k];
      s.angle_deg = i;
      s.count = samples;
      s.mean = clean + sum / samples;
      s.stddev = ((sum2 - sum.cwiseAbs2() / samples) / (samples - 1)).cwiseSqrt();
      data.steps.push_back(s);
    }
  }
  return data;
}

// Non-round, non-diagonal truth for the independent simulator.
Eigen::Matrix3d IndependentW() {
  Eigen::Matrix3d w;
  w << 1.0417, 0.0183, -0.0262,
       0.0121, 0.9634, 0.0297,
      -0.0148, 0.0209, 1.0872;
  return w;
}
const Eigen::Vector3d kIndependentOffset(2.731, -1.846, 0.592);

// Sensor axes 2.5 deg off the fixture (a rotation about a skew axis) on the
// issue's sensor: sensitivities 1, 2.08, 1.64.
Eigen::Matrix3d MisalignedW() {
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(2.5 * kDegToRad, Eigen::Vector3d(0.3, -0.7, 0.65).normalized())
          .toRotationMatrix();
  return Eigen::Vector3d(1.0, 2.08, 1.64).asDiagonal() * r;
}
const Eigen::Vector3d kIssueOffset(13.39, 1.92, 1.55);

constexpr double kF = 48.5;
constexpr double kSigma = 0.001 * kF;  // 0.1 % of F per sample

// The sweeps k1 < k2 in which channel j turns.
void TurningSweeps(int j, int* k1, int* k2) {
  *k1 = j == 0 ? 1 : 0;
  *k2 = j == 2 ? 1 : 2;
}

// Whole turns, equal noise: A^T A = diag(N, N/2, N/2), so the sine-fit offset
// has se = sigma_step / sqrt(N) (the mean of N step means) and the amplitude
// se = sigma_step sqrt(2 / N); eq 8 averages two sweeps, se / sqrt(2), and
// amplitude_sigma = A / (se_A / sqrt(2)) = A sqrt(N) / sigma_step.
TEST(ClosedFormChecks, StandardErrorsOnWholeTurns) {
  SimulatorOptions sim = NoiseFreeDiagonal();
  sim.sensor.noise.setConstant(kSigma);
  sim.samples_per_step = 10;
  sim.seed = 4101;
  const ClosedFormResult r =
      ComputeClosedForm(SimulateTurntable(sim), ClosedFormMethod::kSineFit);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.message;
  const double sigma_step = kSigma / std::sqrt(10.0);
  // The within-step sigma has 360 * 9 degrees of freedom: 1.2 % relative.
  for (int j = 0; j < 3; ++j) {
    const ChannelCheck& c = r.checks[j];
    for (int m = 0; m < 2; ++m) {
      EXPECT_NEAR(c.offset_standard_error(m), sigma_step / std::sqrt(360.0),
                  0.05 * sigma_step / std::sqrt(360.0));
    }
    EXPECT_NEAR(c.additive_standard_error, sigma_step / std::sqrt(720.0),
                0.05 * sigma_step / std::sqrt(720.0));
    const double a = kF * sim.sensor.w(j, j);  // axis east-west: f_p = F
    EXPECT_NEAR(c.amplitude_sigma, a * std::sqrt(360.0) / sigma_step,
                0.05 * a * std::sqrt(360.0) / sigma_step);
    // Diagonal sensor: the axial channel is noise only, rms^2 / sigma^2 =
    // (N - 1) / N on average (z about N(0, 1)).
    EXPECT_NEAR(c.axial_wobble_ratio, 1.0, 0.1);
    EXPECT_LT(std::abs(c.axial_wobble_z), 5.0);
  }
}

// 450 deg sweeps (0..449 deg, N = 450): P_00 = [(A^T A)^-1]_00 = 1.0610 / N
// (computed from the angles), se(c) = sqrt(1.0610 / N) sigma_step. Single
// samples per step: sigma from the sine fits' residuals (447 degrees of
// freedom: 3.3 % relative).
TEST(ClosedFormChecks, StandardErrorsOnPartialTurnsFromResiduals) {
  SimulatorOptions sim = NoiseFreeDiagonal();
  sim.sweep_deg = 450.0;
  sim.sensor.noise.setConstant(kSigma);
  sim.samples_per_step = 1;
  sim.seed = 4102;
  const ClosedFormResult r =
      ComputeClosedForm(SimulateTurntable(sim), ClosedFormMethod::kSineFit);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.message;
  double s_c = 0, s_cc = 0, s_s = 0, s_ss = 0, s_cs = 0;
  for (int i = 0; i < 450; ++i) {
    const double c = std::cos(i * kDegToRad), s = std::sin(i * kDegToRad);
    s_c += c, s_s += s, s_cc += c * c, s_ss += s * s, s_cs += c * s;
  }
  Eigen::Matrix3d ata;
  ata << 450, s_c, s_s, s_c, s_cc, s_cs, s_s, s_cs, s_ss;
  const double p00 = ata.inverse()(0, 0);
  EXPECT_NEAR(p00 * 450.0, 1.0610, 1e-3);
  for (int j = 0; j < 3; ++j) {
    for (int m = 0; m < 2; ++m) {
      EXPECT_NEAR(r.checks[j].offset_standard_error(m), std::sqrt(p00) * kSigma,
                  0.15 * std::sqrt(p00) * kSigma);
    }
  }
}

// The paper's design (axis horizontal east-west, field across it) with a
// non-diagonal sensor at sigma = 0.1 % of F: c_jk = o_j exactly (f_a = 0),
// so the disagreement in standard errors is |N(0, 1)|: over 50 seeds and 3
// channels none beyond 5 (probability 5.7e-7 each) and a mean square near 1
// (chi-square with 150 degrees of freedom / 150: 1 +- 0.115). The axial
// channel wobbles, amplitude A_w = F sqrt(W_jk1^2 + W_jk2^2), rms
// sqrt(A_w^2 / 2 + sigma_step^2 (N - 1) / N), but with no field along the
// axis that biases nothing: no warning.
TEST(ClosedFormChecks, PaperDesignPassesOverFiftySeeds) {
  SimulatorOptions sim;
  sim.sensor = testing::NonDiagonalSensor();
  sim.sensor.noise.setConstant(kSigma);
  sim.samples_per_step = 10;
  double sum_sq = 0.0, worst = 0.0;
  int count = 0;
  for (std::uint64_t seed = 1; seed <= 50; ++seed) {
    sim.seed = 9000 + seed;
    const ClosedFormResult r =
        ComputeClosedForm(SimulateTurntable(sim), ClosedFormMethod::kSineFit);
    ASSERT_EQ(r.status, ClosedFormStatus::kSuccess) << "seed " << seed << ": " << r.message;
    EXPECT_TRUE(r.assumption_warnings.empty());
    for (int j = 0; j < 3; ++j) {
      const ChannelCheck& c = r.checks[j];
      sum_sq += c.disagreement_sigma * c.disagreement_sigma;
      worst = std::max(worst, c.disagreement_sigma);
      ++count;
      EXPECT_LT(std::abs(c.axial_field), 5.0 * c.axial_field_standard_error);
      EXPECT_LT(c.implied_offset_error, 5.0 * c.additive_standard_error);
      if (seed == 1) {
        int k1, k2;
        TurningSweeps(j, &k1, &k2);
        const Eigen::Matrix3d& w = sim.sensor.w;
        const double a_w = kF * std::hypot(w(j, k1), w(j, k2));
        const double sigma_step = kSigma / std::sqrt(10.0);
        EXPECT_NEAR(c.axial_wobble_rms,
                    std::sqrt(a_w * a_w / 2 + sigma_step * sigma_step * 359 / 360),
                    0.01 * a_w);
        EXPECT_GT(c.axial_wobble_z, 100.0);  // a wobble, but harmless
      }
    }
  }
  EXPECT_LT(worst, 5.0);
  EXPECT_NEAR(sum_sq / count, 1.0, 0.5);
}

// The same with the test's own simulator (4 samples per step): no check
// fires, and eq 8's offsets are within 5 standard errors of the truth.
TEST(ClosedFormChecks, PaperDesignPassesWithAnIndependentSimulator) {
  double sum_sq = 0.0;
  for (std::uint64_t seed = 1; seed <= 50; ++seed) {
    const Dataset data = IndependentTurntable(IndependentW(), kIndependentOffset,
                                              0.0, kF, kSigma, 4, seed);
    const ClosedFormResult r = ComputeClosedForm(data, ClosedFormMethod::kSineFit);
    ASSERT_EQ(r.status, ClosedFormStatus::kSuccess) << "seed " << seed << ": " << r.message;
    for (int j = 0; j < 3; ++j) {
      const ChannelCheck& c = r.checks[j];
      sum_sq += c.disagreement_sigma * c.disagreement_sigma;
      EXPECT_LT(c.disagreement_sigma, 5.0);
      EXPECT_NEAR(r.additive(j), -kIndependentOffset(j), 5.0 * c.additive_standard_error);
    }
  }
  EXPECT_NEAR(sum_sq / 150.0, 1.0, 0.5);
}

// The issue's case: axis vertical at 70 deg inclination (f_a = F sin 70
// along the axis, f_p = F cos 70 across it), sensor 2.5 deg off its fixture.
// From section 2.4: c_jk = o_j + f_a W_jk, so the two sweeps disagree by
// f_a (W_jk1 - W_jk2) and eq 8 is off by e_j = f_a (W_jk1 + W_jk2) / 2; the
// axial channel reads a_j = f_a (W_jj - (W_jk1 + W_jk2) / 2) above eq 8's
// offset and wobbles with amplitude f_p sqrt(W_jk1^2 + W_jk2^2) against the
// turning amplitude, mean of f_p sqrt(W_jj^2 + W_jk2^2) and
// f_p sqrt(W_jj^2 + W_jk1^2): kappa a and the implied error
// sqrt(2 (kappa a)^2 - d^2) / 2 (closed_form.h).
TEST(ClosedFormChecks, VerticalAxisWithMisalignmentFiresWithTheCause) {
  const double f_a = kF * std::sin(70.0 * kDegToRad), f_p = kF * std::cos(70.0 * kDegToRad);
  const Eigen::Matrix3d w = MisalignedW();
  const Dataset data = IndependentTurntable(w, kIssueOffset, f_a, f_p, kSigma, 4, 7);
  const ClosedFormResult r = ComputeClosedForm(data, ClosedFormMethod::kSineFit);
  EXPECT_EQ(r.status, ClosedFormStatus::kAssumptionsViolated);
  EXPECT_FALSE(r.IsSolutionUsable());
  EXPECT_TRUE(r.HasConstants());
  EXPECT_THAT(r.message, HasSubstr("assumptions fail"));
  ASSERT_FALSE(r.assumption_warnings.empty());
  EXPECT_THAT(r.assumption_warnings[0], HasSubstr("out of the plane across the turntable axis"));
  EXPECT_THAT(r.assumption_warnings[0], HasSubstr("off the fixture"));
  EXPECT_THAT(r.message, HasSubstr(r.assumption_warnings[0]));
  for (int j = 0; j < 3; ++j) {
    const ChannelCheck& c = r.checks[j];
    int k1, k2;
    TurningSweeps(j, &k1, &k2);
    EXPECT_NEAR(c.offset_estimate(0), kIssueOffset(j) + f_a * w(j, k1), 5 * c.offset_standard_error(0));
    EXPECT_NEAR(c.offset_estimate(1), kIssueOffset(j) + f_a * w(j, k2), 5 * c.offset_standard_error(1));
    const double d = f_a * (w(j, k1) - w(j, k2));
    const double se_d = std::hypot(c.offset_standard_error(0), c.offset_standard_error(1));
    EXPECT_NEAR(c.disagreement_sigma, std::abs(d) / se_d, 5.0);
    EXPECT_GT(c.disagreement_sigma, 5.0);
    const double e = f_a * (w(j, k1) + w(j, k2)) / 2;  // eq 8's error
    EXPECT_NEAR(-r.additive(j), kIssueOffset(j) + e, 5 * c.additive_standard_error);
    const double a = f_a * (w(j, j) - (w(j, k1) + w(j, k2)) / 2);
    EXPECT_NEAR(c.axial_field, a, 5 * c.axial_field_standard_error);
    const double turning = f_p * (std::hypot(w(j, j), w(j, k2)) + std::hypot(w(j, j), w(j, k1))) / 2;
    const double kappa_a = f_p * std::hypot(w(j, k1), w(j, k2)) / turning * std::abs(a);
    // The wobble amplitude is known to about sigma_u / A_w = 0.3 %.
    EXPECT_NEAR(c.implied_offset_error_bound, kappa_a / std::sqrt(2.0), 1.5e-2 * kappa_a);
    EXPECT_NEAR(c.implied_offset_error,
                std::sqrt(std::max(2 * kappa_a * kappa_a - d * d, 0.0)) / 2, 1.5e-2 * kappa_a);
    // ... and is eq 8's true error to first order in the cross terms (here
    // about 0.04 of W_jj).
    EXPECT_NEAR(c.implied_offset_error, std::abs(e), 0.05 * c.implied_offset_error_bound);
    EXPECT_GE(c.implied_offset_error_bound, 0.95 * std::abs(e));
    // atan(a / A): 70 deg to first order in the cross terms.
    EXPECT_NEAR(c.field_angle_deg, 70.0, 2.0);
  }
}

// The library's simulator: a vertical axis at inclination 70 deg is the
// field of a horizontal north-south axis under inclination 20 deg
// (FieldModel: t1 = F cos 20 = F sin 70 along the axis, t3 = F sin 20
// across it). Misaligned it fires, with eq 8's errors f_a (W_jk1 + W_jk2) / 2;
// aligned (W diagonal) the same field biases nothing (c_jk = o_j) and passes.
TEST(ClosedFormChecks, LibrarySimulatorVerticalAxis) {
  SimulatorOptions sim;
  sim.field.inclination_deg = 20.0;
  sim.field.axis_azimuth_deg = 0.0;
  sim.sensor.offset = kIssueOffset;
  sim.sensor.noise.setConstant(kSigma);
  sim.samples_per_step = 10;
  sim.seed = 31;
  const double f_a = sim.field.InTable()(0);
  EXPECT_NEAR(f_a, kF * std::sin(70.0 * kDegToRad), 1e-12);
  for (bool misaligned : {true, false}) {
    sim.sensor.w = misaligned ? MisalignedW()
                              : Eigen::Matrix3d(Eigen::Vector3d(1.0, 2.08, 1.64).asDiagonal());
    const ClosedFormResult r =
        ComputeClosedForm(SimulateTurntable(sim), ClosedFormMethod::kLiteral);
    const Eigen::Matrix3d& w = sim.sensor.w;
    if (!misaligned) {
      EXPECT_EQ(r.status, ClosedFormStatus::kSuccess) << r.message;
      for (int j = 0; j < 3; ++j) {
        EXPECT_NEAR(r.additive(j), -kIssueOffset(j), 5 * r.checks[j].additive_standard_error);
      }
      continue;
    }
    EXPECT_EQ(r.status, ClosedFormStatus::kAssumptionsViolated);
    ASSERT_EQ(r.assumption_warnings.size(), 3u);
    EXPECT_THAT(r.assumption_warnings[1], HasSubstr("channel y: sweeps x and z"));
    EXPECT_THAT(r.assumption_warnings[1], HasSubstr("off the fixture"));
    for (int j = 0; j < 3; ++j) {
      int k1, k2;
      TurningSweeps(j, &k1, &k2);
      const double e = f_a * (w(j, k1) + w(j, k2)) / 2;
      EXPECT_NEAR(-r.additive(j), kIssueOffset(j) + e, 5 * r.checks[j].additive_standard_error);
    }
  }
}

// The field along the axis (inclination 0 deg, axis north-south: f = (F, 0, 0)
// in table axes): no channel turns, the amplitudes are noise (about
// 1.25 sigma_step sqrt(2 / N), a Rayleigh mean), far below 5 standard errors:
// kChannelNotTurning, not a calibration.
TEST(ClosedFormChecks, FieldAlongTheAxisDoesNotTurn) {
  SimulatorOptions sim;
  sim.sensor = testing::NonDiagonalSensor();
  sim.field.inclination_deg = 0.0;
  sim.field.axis_azimuth_deg = 0.0;
  sim.sensor.noise.setConstant(kSigma);
  sim.samples_per_step = 10;
  sim.seed = 5;
  const ClosedFormResult r =
      ComputeClosedForm(SimulateTurntable(sim), ClosedFormMethod::kSineFit);
  EXPECT_EQ(r.status, ClosedFormStatus::kChannelNotTurning);
  EXPECT_FALSE(r.IsSolutionUsable());
  EXPECT_THAT(r.message, HasSubstr("does not turn above its noise"));
  EXPECT_THAT(r.message, HasSubstr("along the turntable axis"));
}

// The JSON view carries the checks under the closed form's object.
TEST(ClosedFormChecks, JsonCarriesTheChecks) {
  const double f_a = kF * std::sin(70.0 * kDegToRad), f_p = kF * std::cos(70.0 * kDegToRad);
  const ClosedFormResult r = ComputeClosedForm(
      IndependentTurntable(MisalignedW(), kIssueOffset, f_a, f_p, kSigma, 4, 7),
      ClosedFormMethod::kSineFit);
  const nlohmann::json j = cli::ClosedFormJson(r);
  EXPECT_EQ(j.at("status"), "assumptions_violated");
  EXPECT_EQ(j.at("assumption_warnings").size(), r.assumption_warnings.size());
  const nlohmann::json& y = j.at("checks").at("y");
  EXPECT_EQ(y.at("sweeps"), nlohmann::json::array({"x", "z"}));
  EXPECT_DOUBLE_EQ(y.at("offset_estimates")[0].get<double>(), r.checks[1].offset_estimate(0));
  EXPECT_DOUBLE_EQ(y.at("disagreement_sigma").get<double>(), r.checks[1].disagreement_sigma);
  EXPECT_DOUBLE_EQ(y.at("implied_offset_error").get<double>(), r.checks[1].implied_offset_error);
  EXPECT_FALSE(j.at("failure").is_null());
}

}  // namespace
}  // namespace magcal
