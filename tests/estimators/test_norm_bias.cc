// The analytic second-order bias of the norm fit (src/estimators/norm_fit/bias.h,
// docs/MATH.md section 8.4): the expected score against numerical second
// derivatives of the score itself, and the closed form of the sphere.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "estimators/norm_fit/bias.h"
#include "estimators/norm_fit/cost.h"
#include "magcal/calibration.h"
#include "magcal/fit.h"

namespace magcal {
namespace {

using Vector9 = Eigen::Matrix<double, 9, 1>;

constexpr double kField = 48.5;

// A calibration that is not diagonal, in the gauge: M = the gauge's form
// of a non-diagonal matrix, o not round.
Calibration NonDiagonalCalibration(Gauge gauge) {
  Eigen::Matrix3d m;
  m << 0.9312, -0.0187, 0.0121,
       0.0,     1.0617, -0.0274,
       0.0,     0.0,     0.8991;
  Calibration c;
  c.matrix = ToGauge(m, gauge);
  c.offset << 3.719, -1.284, 0.4517;
  return c;
}

// The point of the ellipsoid |M (b - o)| = F in the calibrated direction u.
Eigen::Vector3d OnSurface(const Calibration& c, const Eigen::Vector3d& u) {
  return c.matrix.inverse() * (kField * u.normalized()) + c.offset;
}

// The residual r(b) of one point and its gradient in the 9 parameters,
// from the block functor with unit weight (an independent code path from
// ExpectedScore's).
Vector9 Gradient(const Eigen::Vector3d& b, const Calibration& c, Gauge gauge, double* r) {
  double p[6];
  internal::GaugedParameters(c.matrix, p);
  const double* parameters[2] = {p, c.offset.data()};
  const double weight = 1.0;
  const internal::NormResidualBlock block(&b, &weight, 1, kField, gauge);
  double jm[6], jo[3];
  double* jacobians[2] = {jm, jo};
  EXPECT_TRUE(block.Evaluate(parameters, r, jacobians));
  Vector9 g;
  for (int a = 0; a < 6; ++a) g(a) = jm[a];
  for (int a = 0; a < 3; ++a) g(6 + a) = jo[a];
  return g;
}

// r(b) grad_theta r(b): the score of one point.
Vector9 Score(const Eigen::Vector3d& b, const Calibration& c, Gauge gauge) {
  double r = 0.0;
  const Vector9 g = Gradient(b, c, gauge, &r);
  return r * g;
}

// The score is zero on the surface, so its expectation under noise of
// per-channel standard deviations s is, to second order,
//   1/2 sum_l s_l^2 d2(score)/db_l^2
// (diagonal covariance). Central second differences with step h have a
// truncation error of order h^2 |d4 score| / 12 and a rounding error of
// order eps |score'| / h^2 per unit of b: h = 1e-3 of F gives about
// 1e-7 relative, and the test allows 1e-6 of the largest entry.
TEST(NormBias, ExpectedScoreIsTheSecondOrderExpectationOfTheScore) {
  for (Gauge gauge : {Gauge::kUpperTriangular, Gauge::kSymmetric}) {
    const Calibration c = NonDiagonalCalibration(gauge);
    const Eigen::Vector3d s(0.83, 1.27, 0.61);
    for (const Eigen::Vector3d& u :
         {Eigen::Vector3d(0.3, -0.8, 0.52), Eigen::Vector3d(-0.9, 0.1, -0.4),
          Eigen::Vector3d(0.05, 0.2, 0.97)}) {
      const Eigen::Vector3d b = OnSurface(c, u);
      Vector9 score, gradient;
      ASSERT_TRUE(internal::ExpectedScore(b, s, c, gauge, &score, &gradient));
      const double r0 = (c.matrix * (b - c.offset)).norm() - kField;
      EXPECT_NEAR(r0, 0.0, 1e-12);
      const double h = 1e-3 * kField;
      Vector9 numeric = Vector9::Zero();
      for (int l = 0; l < 3; ++l) {
        Eigen::Vector3d step = Eigen::Vector3d::Zero();
        step(l) = h;
        const Vector9 second =
            (Score(b + step, c, gauge) - 2.0 * Score(b, c, gauge) + Score(b - step, c, gauge)) /
            (h * h);
        numeric += 0.5 * s(l) * s(l) * second;
      }
      const double scale = numeric.cwiseAbs().maxCoeff();
      ASSERT_GT(scale, 0.0);
      for (int a = 0; a < 9; ++a) {
        EXPECT_NEAR(score(a), numeric(a), 1e-6 * scale)
            << "gauge " << ToString(gauge) << ", entry " << a;
      }
      // The gradient: the block's Jacobian at the same point (to rounding).
      double r = 0.0;
      const Vector9 block_gradient = Gradient(b, c, gauge, &r);
      for (int a = 0; a < 9; ++a) EXPECT_NEAR(gradient(a), block_gradient(a), 1e-12) << a;
    }
  }
}

// The sphere M = s I with isotropic noise sigma: for every point,
// E[r] = 1/2 tr(S d2r/db2) = sigma^2 s^2 / F, dr/ds = F / s and the mixed
// term (d(dr/ds)/db) S dr/db = sigma^2 s, so E[psi_s] = 2 sigma^2 s and
// A = n F^2 / s^2: beta_s = -2 sigma^2 s^3 / F^2, whatever the directions.
// The offset's E[psi_o] = -1/2 tr(S d2r/db2) s u = -sigma^2 s^3 u / F is
// odd in the direction u: its sum is zero over a centrally symmetric set of
// points, and so is the offset's bias.
TEST(NormBias, SphereBiasIsTwoSigmaSquaredOverFSquared) {
  constexpr double kScale = 0.9317, kSigma = 2.71;
  Calibration c;
  c.matrix = kScale * Eigen::Matrix3d::Identity();
  c.offset << 3.719, -1.284, 0.4517;
  std::vector<Eigen::Vector3d> points;
  for (int x : {-1, 1}) {
    for (int y : {-1, 1}) {
      for (int z : {-1, 1}) points.push_back(OnSurface(c, Eigen::Vector3d(x, y, z)));
    }
  }
  for (int a = 0; a < 3; ++a) {
    for (int sign : {-1, 1}) {
      points.push_back(OnSurface(c, sign * Eigen::Vector3d::Unit(a)));
    }
  }
  const double expected = -2.0 * kSigma * kSigma * std::pow(kScale, 3) / (kField * kField);
  Vector9 bias;
  ASSERT_TRUE(internal::NormFitBias(points, {Eigen::Vector3d::Constant(kSigma)}, {}, c,
                                    Gauge::kUpperTriangular, FitModel::kSphere, &bias));
  for (int a : {0, 3, 5}) EXPECT_NEAR(bias(a), expected, 1e-12 * std::abs(expected));
  for (int a : {1, 2, 4}) EXPECT_EQ(bias(a), 0.0);  // outside the model
  for (int a = 6; a < 9; ++a) EXPECT_NEAR(bias(a), 0.0, 1e-12);

  // Directions on one side only: the offset's bias is no longer zero.
  std::vector<Eigen::Vector3d> cap;
  for (const Eigen::Vector3d& b : points) {
    if ((b - c.offset).z() > 0.0) cap.push_back(b);
  }
  ASSERT_TRUE(internal::NormFitBias(cap, {Eigen::Vector3d::Constant(kSigma)}, {}, c,
                                    Gauge::kUpperTriangular, FitModel::kSphere, &bias));
  // Along the cap's axis (z), by more than the sphere's scale bias times
  // the radius would suggest is negligible: at least 1e-3 of it.
  EXPECT_GT(std::abs(bias(8)), 1e-3 * std::abs(expected) * kField);
  EXPECT_NEAR(bias(6), 0.0, 1e-12);
  EXPECT_NEAR(bias(7), 0.0, 1e-12);
}

// The weights scale the information and the score alike: a common factor
// leaves beta unchanged, and unequal weights change it.
TEST(NormBias, CommonWeightLeavesTheBiasUnchanged) {
  const Calibration c = NonDiagonalCalibration(Gauge::kUpperTriangular);
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < 40; ++k) {
    const double t = 0.37 * k, z = -0.9 + 0.045 * k;
    points.push_back(OnSurface(c, Eigen::Vector3d(std::cos(t), std::sin(t), z)));
  }
  const std::vector<Eigen::Vector3d> s = {Eigen::Vector3d(0.83, 1.27, 0.61)};
  Vector9 plain, common, unequal;
  ASSERT_TRUE(internal::NormFitBias(points, s, {}, c, Gauge::kUpperTriangular,
                                    FitModel::kFull, &plain));
  ASSERT_TRUE(internal::NormFitBias(points, s, std::vector<double>(points.size(), 3.7), c,
                                    Gauge::kUpperTriangular, FitModel::kFull, &common));
  std::vector<double> w(points.size());
  for (std::size_t i = 0; i < w.size(); ++i) w[i] = 0.5 + static_cast<double>(i % 3);
  ASSERT_TRUE(internal::NormFitBias(points, s, w, c, Gauge::kUpperTriangular,
                                    FitModel::kFull, &unequal));
  for (int a = 0; a < 9; ++a) {
    EXPECT_NEAR(common(a), plain(a), 1e-12 * plain.cwiseAbs().maxCoeff());
  }
  EXPECT_GT((unequal - plain).cwiseAbs().maxCoeff(), 1e-6 * plain.cwiseAbs().maxCoeff());
  // A point at the offset cannot be evaluated.
  points.push_back(c.offset);
  EXPECT_FALSE(internal::NormFitBias(points, s, {}, c, Gauge::kUpperTriangular,
                                     FitModel::kFull, &plain));
}

}  // namespace
}  // namespace magcal
