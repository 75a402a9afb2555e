// Tests of the closed-form constants (eqs 6-11): literal and sine-fit forms.
#include "magcal/closed_form.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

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
  EXPECT_TRUE(EigenNear(r.calibration.Bias(),
                        -r.multiplicative.cwiseProduct(sim.sensor.offset), 1e-9));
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
  ASSERT_TRUE(r.IsSolutionUsable());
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
  EXPECT_TRUE(EigenNear(r.calibration.Bias(), -m.cwiseProduct(-b0), 1e-12));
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
  EXPECT_THAT(lit.warnings, ::testing::Contains(HasSubstr("not a whole number of turns")));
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
  EXPECT_THAT(lit.warnings, ::testing::Contains(HasSubstr("end point twice")));
  const ClosedFormResult sine = ComputeClosedForm(data, ClosedFormMethod::kSineFit);
  EXPECT_TRUE(EigenNear(sine.calibration.offset, sim.sensor.offset, 1e-9));
}

TEST(ClosedForm, WarnsWhenSweepsAreNotComparable) {
  SimulatorOptions sim = NoiseFreeDiagonal();
  sim.sweeps = "xy";
  Dataset data = SimulateTurntable(sim);
  sim.sweeps = "z";
  sim.field.axis_azimuth_deg = 20.0;  // the z sweep with the axis turned
  for (const Step& s : SimulateTurntable(sim).steps) data.steps.push_back(s);
  const ClosedFormResult r = ComputeClosedForm(data, ClosedFormMethod::kLiteral);
  ASSERT_TRUE(r.IsSolutionUsable());
  EXPECT_THAT(r.warnings, ::testing::Contains(HasSubstr("not comparable")));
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
  EXPECT_THAT(r.warnings, ::testing::Contains(HasSubstr("channel x turns only in sweep y")));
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
              S::kSubnormal, S::kOverflow}) {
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

}  // namespace
}  // namespace magcal
