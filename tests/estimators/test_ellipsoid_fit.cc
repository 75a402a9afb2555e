// Tests of the Li-Griffiths ellipsoid fit and its coverage check.
#include "magcal/ellipsoid_fit.h"

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "fit_test_util.h"
#include "diagnostics/coverage.h"
#include "magcal/simulator.h"
#include "test_util.h"

namespace magcal {
namespace {

using testing::EigenNear;

constexpr double kField = 48.5;

void ExpectGaugeFreeNear(const Calibration& c, const SensorModel& truth,
                         double tol) {
  const GaugeFreeParameters got = GaugeFree(c);
  const GaugeFreeParameters want = GaugeFreeFromSensor(truth.w, truth.offset);
  EXPECT_TRUE(EigenNear(got.offset, want.offset, tol));
  EXPECT_TRUE(EigenNear(got.sensitivity, want.sensitivity, tol));
  EXPECT_TRUE(EigenNear(got.nonorthogonality_rad, want.nonorthogonality_rad, tol));
}

class EllipsoidFitSensors : public ::testing::TestWithParam<int> {
 protected:
  SensorModel Sensor() const {
    return GetParam() == 0 ? testing::NonDiagonalSensor() : testing::HardSensor();
  }
};

TEST_P(EllipsoidFitSensors, RecoversNoiseFreeFreeRotation) {
  const SensorModel truth = Sensor();
  const Dataset data = SimulateFreeRotation(truth, kField, 500, 7);
  EllipsoidFitOptions options;
  options.field_magnitude = kField;
  const EllipsoidFitResult r = FitEllipsoid(data, options);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.BriefReport();
  EXPECT_EQ(r.points, 500);
  // Noise-free points lie exactly on the ellipsoid: zero residual.
  EXPECT_LT(r.residual_max, 1e-9 * kField);
  ExpectGaugeFreeNear(r.calibration, truth, 1e-9);
  // The default gauge is upper triangular.
  EXPECT_EQ(r.calibration.matrix(1, 0), 0.0);
  EXPECT_EQ(r.calibration.matrix(2, 0), 0.0);
  EXPECT_EQ(r.calibration.matrix(2, 1), 0.0);
  EXPECT_GT(r.calibration.matrix.diagonal().minCoeff(), 0.0);
}

TEST_P(EllipsoidFitSensors, RecoversNoiseFreeTurntableStepMeans) {
  const SensorModel truth = Sensor();
  const Dataset data = SimulateTurntable(testing::SeedDesign(truth));
  EllipsoidFitOptions options;
  options.field_magnitude = kField;
  const EllipsoidFitResult r = FitEllipsoid(data, options);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.BriefReport();
  EXPECT_EQ(r.points, 1080);
  ExpectGaugeFreeNear(r.calibration, truth, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Sensors, EllipsoidFitSensors, ::testing::Values(0, 1),
                         [](const auto& info) {
                           return info.param == 0 ? "NonDiagonal" : "Hard";
                         });

TEST(EllipsoidFit, GaugesGiveTheSameEllipsoid) {
  const SensorModel truth = testing::HardSensor();
  const Dataset data = SimulateFreeRotation(truth, kField, 300, 11);
  EllipsoidFitOptions tri, sym;
  tri.field_magnitude = sym.field_magnitude = kField;
  sym.gauge = Gauge::kSymmetric;
  const EllipsoidFitResult a = FitEllipsoid(data, tri);
  const EllipsoidFitResult b = FitEllipsoid(data, sym);
  ASSERT_TRUE(a.IsSolutionUsable() && b.IsSolutionUsable());
  const Eigen::Matrix3d& mb = b.calibration.matrix;
  EXPECT_TRUE(EigenNear(mb, mb.transpose(), 1e-15));
  EXPECT_TRUE(EigenNear(a.calibration.matrix.transpose() * a.calibration.matrix,
                        mb.transpose() * mb, 1e-12));
  EXPECT_TRUE(EigenNear(a.calibration.offset, b.calibration.offset, 1e-12));
}

TEST(EllipsoidFit, UnknownFieldScalesToOne) {
  const SensorModel truth = testing::NonDiagonalSensor();
  const Dataset data = SimulateFreeRotation(truth, kField, 200, 3);
  const EllipsoidFitResult r = FitEllipsoid(data);
  ASSERT_TRUE(r.IsSolutionUsable());
  EXPECT_FALSE(r.field_given);
  EXPECT_EQ(r.field_magnitude, 1.0);
  for (const Sample& s : data.samples) {
    EXPECT_NEAR(r.calibration.Apply(s.b).norm(), 1.0, 1e-9);
  }
  // M = F^-1 W^-1 up to rotation: the sensitivities scale by F.
  EXPECT_TRUE(EigenNear(GaugeFree(r.calibration).sensitivity,
                        kField * GaugeFreeFromSensor(truth.w, truth.offset).sensitivity,
                        1e-9));
}

TEST(EllipsoidFit, NoisyFitIsCloseToTheTruth) {
  // sigma = 0.2 per channel, N = 2000 points, field directions uniform.
  // To first order the algebraic residual is 2 F times the norm residual
  // |M (b - o)| - F = u^T M n (u the unit field direction, M = W^-1), so the
  // fit is the norm fit's least squares: the offset's information is
  // sum M^T u u^T M / sigma^2 = N / (3 sigma^2) M^T M (uniform u; its cross
  // terms with M are odd in u and vanish), the covariance
  // 3 sigma^2 / N W W^T, sigma(o_j) = sigma sqrt(3 / N) |row j of W| (about
  // 0.008). The algebraic fit's bias, of order sigma^2 / F relative, is
  // below 1e-3 of that. Two-sided, 4 standard errors per axis.
  constexpr double kSigma = 0.2;
  constexpr int kPoints = 2000;
  SensorModel truth = testing::NonDiagonalSensor();
  truth.noise.setConstant(kSigma);
  const Dataset data = SimulateFreeRotation(truth, kField, kPoints, 5);
  EllipsoidFitOptions options;
  options.field_magnitude = kField;
  const EllipsoidFitResult r = FitEllipsoid(data, options);
  ASSERT_TRUE(r.IsSolutionUsable());
  for (int j = 0; j < 3; ++j) {
    const double se = kSigma * std::sqrt(3.0 / kPoints) * truth.w.row(j).norm();
    EXPECT_NEAR(r.calibration.offset(j), truth.offset(j), 4.0 * se) << j;
    std::printf("[ offset %d: error %.2f standard errors ]\n", j,
                (r.calibration.offset(j) - truth.offset(j)) / se);
  }
  // Residual: u^T M n has the variance sigma^2 |M^T u|^2, mean
  // sigma^2 tr(M M^T) / 3 over uniform u, less the 9 fitted parameters'
  // share (N - 9) / N. The RMS of N such residuals has the relative
  // standard error 1 / sqrt(2 N) = 1.6 % (the spread of |M^T u|^2 over the
  // directions adds a few per cent to that variance); 4 of them: 6.3 %.
  const Eigen::Matrix3d m = truth.w.inverse();
  const double expected = kSigma * std::sqrt((m * m.transpose()).trace() / 3.0 *
                                             (kPoints - 9.0) / kPoints);
  std::printf("[ residual RMS %.5f, expected %.5f: ratio %.4f ]\n", r.residual_rms, expected,
              r.residual_rms / expected);
  EXPECT_NEAR(r.residual_rms / expected, 1.0, 4.0 / std::sqrt(2.0 * kPoints))
      << r.residual_rms << " vs " << expected;
}

TEST(EllipsoidFit, TooFewPoints) {
  const Dataset data = SimulateFreeRotation(testing::NonDiagonalSensor(), kField, 9, 1);
  const EllipsoidFitResult r = FitEllipsoid(data);
  EXPECT_EQ(r.status, EllipsoidFitStatus::kTooFewPoints);
  EXPECT_FALSE(r.IsSolutionUsable());
  EXPECT_NE(r.BriefReport().find("too_few_points"), std::string::npos);
}

TEST(EllipsoidFit, SingleSweepIsCoplanar) {
  SimulatorOptions o = testing::SeedDesign(testing::NonDiagonalSensor());
  o.sweeps = "y";
  const EllipsoidFitResult r = FitEllipsoid(SimulateTurntable(o));
  EXPECT_EQ(r.status, EllipsoidFitStatus::kCoplanar);
  EXPECT_LT(r.coverage_ratio, 1e-9);
}

TEST(EllipsoidFit, NotRunSaysSo) {
  const EllipsoidFitResult r;
  EXPECT_FALSE(r.IsSolutionUsable());
  EXPECT_EQ(r.status, EllipsoidFitStatus::kNotRun);
}

TEST(EllipsoidFit, HyperboloidIsNotAnEllipsoid) {
  // Points on the hyperboloid of one sheet x^2 + y^2 - z^2 / 4 = 1: no
  // ellipsoid passes through them, and the fit must not return one silently.
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 40; ++i) {
    for (int k = -3; k <= 3; ++k) {
      const double z = 0.7 * k, t = 0.157 * i + 0.05 * k;
      const double rho = std::sqrt(1.0 + z * z / 4.0);
      points.emplace_back(rho * std::cos(t), rho * std::sin(t), z);
    }
  }
  const EllipsoidFitResult r = FitEllipsoid(points);
  if (r.IsSolutionUsable()) {
    // The constraint forces an ellipsoid: then it must show that it does
    // not fit.
    EXPECT_GT(r.residual_max, 0.1);
  } else {
    EXPECT_EQ(r.status, EllipsoidFitStatus::kNotPositiveDefinite);
  }
}

TEST(EllipsoidFit, RejectsNonFinitePoints) {
  std::vector<Eigen::Vector3d> points(20, Eigen::Vector3d::Ones());
  points[3](1) = std::nan("");
  EXPECT_THROW(FitEllipsoid(points), std::invalid_argument);
}

// The coverage ratio sqrt(lambda_min / lambda_max) of the centred scatter:
// the 8 corners of a cube have scatter 8 I (ratio 1), its 4 bottom corners
// lie in one plane (ratio 0).
TEST(EllipsoidFit, CoverageRatioOfCubeAndSquare) {
  std::vector<Eigen::Vector3d> cube, square;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d p(i & 1 ? 1.0 : -1.0, i & 2 ? 1.0 : -1.0,
                            i & 4 ? 1.0 : -1.0);
    cube.push_back(p + Eigen::Vector3d(5.0, -3.0, 2.0));
    if (!(i & 4)) square.push_back(p);
  }
  EXPECT_NEAR(internal::CoverageRatio(cube), 1.0, 1e-12);
  EXPECT_NEAR(internal::CoverageRatio(square), 0.0, 1e-7);
  EXPECT_EQ(internal::CoverageRatio({Eigen::Vector3d::Ones()}), 0.0);
}

TEST(EllipsoidFit, StatusNamesRoundTrip) {
  using S = EllipsoidFitStatus;
  for (S s : {S::kNotRun, S::kSuccess, S::kTooFewPoints, S::kCoplanar,
              S::kNotPositiveDefinite}) {
    S parsed = S::kNotRun;
    ASSERT_TRUE(EllipsoidFitStatusFromString(ToString(s), &parsed)) << ToString(s);
    EXPECT_EQ(parsed, s);
  }
  EXPECT_STREQ(ToString(S::kNotPositiveDefinite), "not_positive_definite");
  S untouched = S::kCoplanar;
  EXPECT_FALSE(EllipsoidFitStatusFromString("unknown", &untouched));
  EXPECT_EQ(untouched, S::kCoplanar);
}

}  // namespace
}  // namespace magcal
