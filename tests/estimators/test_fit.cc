#include "magcal/fit.h"

#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include "fit_test_util.h"
#include "estimators/common/information.h"
#include "estimators/norm_fit/cost.h"
#include "problem_eval.h"
#include "magcal/closed_form.h"
#include "magcal/ellipsoid_fit.h"
#include "magcal/simulator.h"
#include "magcal/turntable_fit.h"
#include "test_util.h"

namespace magcal {
namespace {

using testing::EigenNear;

constexpr double kField = 48.5;

void ExpectGaugeFreeNear(const GaugeFreeParameters& got,
                         const GaugeFreeParameters& want, double tol) {
  EXPECT_TRUE(EigenNear(got.offset, want.offset, tol));
  EXPECT_TRUE(EigenNear(got.sensitivity, want.sensitivity, tol));
  EXPECT_TRUE(EigenNear(got.nonorthogonality_rad, want.nonorthogonality_rad, tol));
}

GaugeFreeParameters Truth(const SensorModel& s) {
  return GaugeFreeFromSensor(s.w, s.offset);
}

// ---------------------------------------------------------------------------
// The cost functors.

struct FunctorCase {
  Gauge gauge;
  std::vector<Eigen::Vector3d> points;
  std::vector<double> weights;
  double m[6];
  double o[3];
};

FunctorCase MakeCase(Gauge gauge) {
  FunctorCase c;
  c.gauge = gauge;
  const SensorModel truth = testing::HardSensor();
  c.points = testing::SamplePoints(SimulateFreeRotation(truth, kField, 37, 21));
  for (std::size_t i = 0; i < c.points.size(); ++i) c.weights.push_back(0.8 + 0.01 * i);
  internal::GaugedParameters(ToGauge(truth.w.inverse(), gauge), c.m);
  for (int j = 0; j < 3; ++j) c.o[j] = truth.offset(j);
  return c;
}

class NormCost : public ::testing::TestWithParam<Gauge> {};

TEST_P(NormCost, ZeroResidualAtTheTruth) {
  FunctorCase c = MakeCase(GetParam());
  const int n = static_cast<int>(c.points.size());
  internal::NormResidualBlock block(c.points.data(), c.weights.data(), n, kField,
                                    c.gauge);
  std::vector<double> r(n);
  const double* params[2] = {c.m, c.o};
  ASSERT_TRUE(block.Evaluate(params, r.data(), nullptr));
  for (double v : r) EXPECT_NEAR(v, 0.0, 1e-11);
  std::unique_ptr<ceres::CostFunction> ad(
      internal::NormResidual::Create(c.points[5], kField, 1.3, c.gauge));
  double r1 = 1.0;
  ASSERT_TRUE(ad->Evaluate(params, &r1, nullptr));
  EXPECT_NEAR(r1, 0.0, 1e-11);
}

TEST_P(NormCost, AnalyticJacobianMatchesAutodiff) {
  FunctorCase c = MakeCase(GetParam());
  // Away from the truth, where the residuals are not zero.
  c.m[1] += 0.003;
  c.m[4] -= 0.002;
  c.o[0] += 1.7;
  c.o[2] -= 0.9;
  const int n = static_cast<int>(c.points.size());
  internal::NormResidualBlock block(c.points.data(), c.weights.data(), n, kField,
                                    c.gauge);
  std::vector<double> r(n), jm(6 * n), jo(3 * n);
  double* jac[2] = {jm.data(), jo.data()};
  const double* params[2] = {c.m, c.o};
  ASSERT_TRUE(block.Evaluate(params, r.data(), jac));
  for (int i = 0; i < n; ++i) {
    std::unique_ptr<ceres::CostFunction> ad(
        internal::NormResidual::Create(c.points[i], kField, c.weights[i], c.gauge));
    double ri, am[6], ao[3];
    double* ajac[2] = {am, ao};
    ASSERT_TRUE(ad->Evaluate(params, &ri, ajac));
    EXPECT_NEAR(r[i], ri, 1e-12 * std::max(1.0, std::abs(ri)));
    for (int k = 0; k < 6; ++k) EXPECT_NEAR(jm[6 * i + k], am[k], 1e-12 * std::max(1.0, std::abs(am[k])));
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(jo[3 * i + k], ao[k], 1e-12 * std::max(1.0, std::abs(ao[k])));
  }
}

TEST_P(NormCost, AnalyticJacobianMatchesNumericDifferences) {
  // Central differences, h = 1e-6 max(1, |x|): truncation error ~ h^2 and
  // rounding ~ 1e-16 |r| / h, both far below the 1e-6 tolerance. (By hand
  // rather than ceres::GradientChecker, whose Eigen results cross the
  // library boundary and break under AddressSanitizer: Eigen assumes
  // aligned glibc malloc only without ASan.)
  FunctorCase c = MakeCase(GetParam());
  c.o[1] += 2.3;
  c.m[2] -= 0.003;
  const int n = static_cast<int>(c.points.size());
  internal::NormResidualBlock block(c.points.data(), c.weights.data(), n, kField,
                                    c.gauge);
  std::vector<double> r(n), jm(6 * n), jo(3 * n);
  double* jac[2] = {jm.data(), jo.data()};
  const double* params[2] = {c.m, c.o};
  ASSERT_TRUE(block.Evaluate(params, r.data(), jac));
  double* blocks[2] = {c.m, c.o};
  const int sizes[2] = {6, 3};
  const std::vector<double>* analytic[2] = {&jm, &jo};
  std::vector<double> rp(n), rm(n);
  for (int b = 0; b < 2; ++b) {
    for (int k = 0; k < sizes[b]; ++k) {
      const double x = blocks[b][k];
      const double h = 1e-6 * std::max(1.0, std::abs(x));
      blocks[b][k] = x + h;
      ASSERT_TRUE(block.Evaluate(params, rp.data(), nullptr));
      blocks[b][k] = x - h;
      ASSERT_TRUE(block.Evaluate(params, rm.data(), nullptr));
      blocks[b][k] = x;
      for (int i = 0; i < n; ++i) {
        const double numeric = (rp[i] - rm[i]) / (2 * h);
        const double a = (*analytic[b])[sizes[b] * i + k];
        EXPECT_NEAR(a, numeric, 1e-6 * std::max(1.0, std::abs(a)))
            << "block " << b << " parameter " << k << " point " << i;
      }
    }
  }
}

TEST_P(NormCost, NormalEquationsReductionMatchesAutodiff) {
  // The reduced cost function's cost, gradient K^T rho and Gauss-Newton
  // matrix K^T K equal r^T r, J^T r and J^T J of the per-point autodiff
  // residuals.
  FunctorCase c = MakeCase(GetParam());
  c.m[2] += 0.004;
  c.o[1] -= 1.1;
  const int n = static_cast<int>(c.points.size());
  internal::NormResidualNormalEquations reduced(c.points.data(), c.weights.data(),
                                                n, kField, c.gauge);
  Eigen::Matrix<double, 10, 1> rho;
  Eigen::Matrix<double, 10, 6, Eigen::RowMajor> km;
  Eigen::Matrix<double, 10, 3, Eigen::RowMajor> ko;
  double* kjac[2] = {km.data(), ko.data()};
  const double* params[2] = {c.m, c.o};
  ASSERT_TRUE(reduced.Evaluate(params, rho.data(), kjac));
  Eigen::Matrix<double, 10, 9> k;
  k << km, ko;
  Eigen::Matrix<double, 9, 9> h = Eigen::Matrix<double, 9, 9>::Zero();
  Eigen::Matrix<double, 9, 1> g = Eigen::Matrix<double, 9, 1>::Zero();
  double rr = 0.0;
  for (int i = 0; i < n; ++i) {
    std::unique_ptr<ceres::CostFunction> ad(
        internal::NormResidual::Create(c.points[i], kField, c.weights[i], c.gauge));
    double ri;
    Eigen::Matrix<double, 1, 9> row;
    double am[6], ao[3];
    double* ajac[2] = {am, ao};
    ASSERT_TRUE(ad->Evaluate(params, &ri, ajac));
    for (int j = 0; j < 6; ++j) row(j) = am[j];
    for (int j = 0; j < 3; ++j) row(6 + j) = ao[j];
    h += row.transpose() * row;
    g += ri * row.transpose();
    rr += ri * ri;
  }
  EXPECT_NEAR(rho.squaredNorm(), rr, 1e-12 * rr);
  EXPECT_TRUE(EigenNear(k.transpose() * rho, g, 1e-9 * g.cwiseAbs().maxCoeff()));
  // Relative to each entry's scale sqrt(H_ii H_jj).
  const Eigen::Matrix<double, 9, 9> khk = k.transpose() * k;
  for (int i = 0; i < 9; ++i) {
    for (int j = 0; j < 9; ++j) {
      EXPECT_NEAR(khk(i, j), h(i, j), 1e-10 * std::sqrt(h(i, i) * h(j, j)));
    }
  }
  // The cost alone (no Jacobian) is the same.
  Eigen::Matrix<double, 10, 1> rho_only;
  ASSERT_TRUE(reduced.Evaluate(params, rho_only.data(), nullptr));
  EXPECT_NEAR(rho_only.squaredNorm(), rr, 1e-12 * rr);
}

using testing::EvaluateProblem;
using testing::Evaluated;

TEST_P(NormCost, RobustReductionMatchesCeresPerPointLoss) {
  // With a loss inside, the reduced cost function gives the cost, gradient
  // and Gauss-Newton matrix that Ceres' corrector makes of the per-point
  // autodiff residuals with the same loss, Huber and Cauchy (rho'' <= 0:
  // re-weighting only). The perturbed start puts residuals on both sides of
  // the scales (|r_i| up to about 2). A loss with rho'' > 0 (Ceres'
  // TolerantLoss) is outside the reduction: its evaluation fails.
  FunctorCase c = MakeCase(GetParam());
  c.m[2] += 0.004;
  c.o[1] -= 1.1;
  const int n = static_cast<int>(c.points.size());
  using LossMaker = std::function<ceres::LossFunction*()>;
  const std::vector<std::pair<const char*, LossMaker>> losses = {
      {"huber", [] { return new ceres::HuberLoss(0.37); }},
      {"cauchy", [] { return new ceres::CauchyLoss(0.41); }}};
  for (const auto& [name, make] : losses) {
    SCOPED_TRACE(name);
    double m[6], o[3];
    std::copy(c.m, c.m + 6, m);
    std::copy(c.o, c.o + 3, o);
    ceres::Problem reduced_problem;
    reduced_problem.AddResidualBlock(
        new internal::NormResidualNormalEquations(
            c.points.data(), c.weights.data(), n, kField, c.gauge,
            std::unique_ptr<ceres::LossFunction>(make())),
        nullptr, m, o);
    ceres::Problem per_point;
    ceres::LossFunction* loss = make();  // owned by per_point
    for (int i = 0; i < n; ++i) {
      per_point.AddResidualBlock(
          internal::NormResidual::Create(c.points[i], kField, c.weights[i], c.gauge),
          loss, m, o);
    }
    const Evaluated a = EvaluateProblem(&reduced_problem);
    const Evaluated b = EvaluateProblem(&per_point);
    ASSERT_EQ(a.gradient.size(), 9);
    ASSERT_EQ(b.gradient.size(), 9);
    EXPECT_NEAR(a.cost, b.cost, 1e-12 * b.cost);
    EXPECT_TRUE(EigenNear(a.gradient, b.gradient, 1e-9 * b.gradient.cwiseAbs().maxCoeff()));
    for (int i = 0; i < 9; ++i) {
      for (int j = 0; j < 9; ++j) {
        EXPECT_NEAR(a.jtj(i, j), b.jtj(i, j), 1e-10 * std::sqrt(b.jtj(i, i) * b.jtj(j, j)));
      }
    }
    // The loss changes the problem: the plain least-squares cost differs.
    internal::NormResidualNormalEquations plain(c.points.data(), c.weights.data(), n,
                                                kField, c.gauge);
    Eigen::Matrix<double, 10, 1> rho;
    const double* params[2] = {m, o};
    ASSERT_TRUE(plain.Evaluate(params, rho.data(), nullptr));
    EXPECT_GT(std::abs(0.5 * rho.squaredNorm() - b.cost), 1e-3 * b.cost);
  }
}

TEST_P(NormCost, LossWithPositiveCurvatureIsRefused) {
  // TolerantLoss(0.6, 0.23) has rho'' > 0 for every s: the reduction cannot
  // carry its cost, and both a cost-only and a full evaluation fail.
  FunctorCase c = MakeCase(GetParam());
  const int n = static_cast<int>(c.points.size());
  internal::NormResidualNormalEquations reduced(
      c.points.data(), c.weights.data(), n, kField, c.gauge,
      std::make_unique<ceres::TolerantLoss>(0.6, 0.23));
  double rho[10], jm[60], jo[30];
  const double* params[2] = {c.m, c.o};
  double* jacobians[2] = {jm, jo};
  EXPECT_FALSE(reduced.Evaluate(params, rho, nullptr));
  EXPECT_FALSE(reduced.Evaluate(params, rho, jacobians));
}

INSTANTIATE_TEST_SUITE_P(Gauges, NormCost,
                         ::testing::Values(Gauge::kUpperTriangular, Gauge::kSymmetric),
                         [](const auto& info) {
                           return std::string(ToString(info.param));
                         });

// ---------------------------------------------------------------------------
// Noise-free recovery.

struct RecoveryCase {
  const char* name;
  SensorModel (*sensor)();
  Gauge gauge;
};

void PrintTo(const RecoveryCase& c, std::ostream* os) { *os << c.name; }

class FitRecovery : public ::testing::TestWithParam<RecoveryCase> {};

TEST_P(FitRecovery, TurntableFromBothStarts) {
  const SensorModel truth = GetParam().sensor();
  const Dataset data = SimulateTurntable(testing::SeedDesign(truth));
  FitOptions options;
  options.gauge = GetParam().gauge;
  options.field_magnitude = kField;
  options.start = FitStart::kClosedForm;
  const FitResult a = FitCalibration(data, options);
  ASSERT_TRUE(a.IsSolutionUsable()) << a.summary.BriefReport();
  options.start = FitStart::kEllipsoid;
  const FitResult b = FitCalibration(data, options);
  ASSERT_TRUE(b.IsSolutionUsable()) << b.summary.BriefReport();
  EXPECT_EQ(a.start_used, FitStart::kClosedForm);
  EXPECT_EQ(b.start_used, FitStart::kEllipsoid);
  ExpectGaugeFreeNear(a.gauge_free, Truth(truth), 1e-9);
  ExpectGaugeFreeNear(b.gauge_free, Truth(truth), 1e-9);
  EXPECT_TRUE(EigenNear(a.calibration.matrix, b.calibration.matrix, 1e-9));
  EXPECT_LT(a.points.residual_max, 1e-9 * kField);
  // The diagonal closed form does not fit a non-diagonal sensor.
  EXPECT_GT(a.points.residual_rms_start, 1e3 * a.points.residual_rms);
}

TEST_P(FitRecovery, FreeRotation) {
  const SensorModel truth = GetParam().sensor();
  const Dataset data = SimulateFreeRotation(truth, kField, 400, 17);
  FitOptions options;
  options.gauge = GetParam().gauge;
  options.field_magnitude = kField;
  const FitResult r = FitCalibration(data, options);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.BriefReport();
  EXPECT_EQ(r.start_used, FitStart::kEllipsoid);
  ExpectGaugeFreeNear(r.gauge_free, Truth(truth), 1e-9);
  // From a start far off (identity, zero offset scaled to F), the same.
  options.start = FitStart::kGiven;
  options.initial.matrix = Eigen::Matrix3d::Identity();
  options.initial.offset = truth.offset + Eigen::Vector3d(3.1, -2.2, 4.7);
  const FitResult g = FitCalibration(data, options);
  ASSERT_TRUE(g.IsSolutionUsable()) << g.summary.BriefReport();
  ExpectGaugeFreeNear(g.gauge_free, Truth(truth), 1e-9);
}

TEST_P(FitRecovery, PlainAutodiffFormulationGivesTheSameAnswer) {
  const SensorModel truth = GetParam().sensor();
  SensorModel noisy = truth;
  noisy.noise.setConstant(0.15);
  const Dataset data = SimulateFreeRotation(noisy, kField, 600, 23);
  FitOptions options;
  options.gauge = GetParam().gauge;
  options.field_magnitude = kField;
  const FitResult a = FitCalibration(data, options);
  ASSERT_TRUE(a.IsSolutionUsable());
  for (CostFormulation f : {CostFormulation::kBlocks, CostFormulation::kAutoDiff}) {
    SCOPED_TRACE(ToString(f));
    options.formulation = f;
    options.points_per_block = 97;  // blocks that do not divide 600
    const FitResult b = FitCalibration(data, options);
    ASSERT_TRUE(b.IsSolutionUsable());
    EXPECT_TRUE(EigenNear(a.calibration.matrix, b.calibration.matrix, 1e-9));
    EXPECT_TRUE(EigenNear(a.calibration.offset, b.calibration.offset, 1e-9));
    EXPECT_TRUE(
        EigenNear(a.uncertainty.offset_std, b.uncertainty.offset_std, 1e-7));
    EXPECT_TRUE(EigenNear(a.uncertainty.sensitivity_std,
                          b.uncertainty.sensitivity_std, 1e-7));
    EXPECT_EQ(a.summary.iterations, b.summary.iterations);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Sensors, FitRecovery,
    ::testing::Values(
        RecoveryCase{"NonDiagonalTriangular", &testing::NonDiagonalSensor,
                     Gauge::kUpperTriangular},
        RecoveryCase{"NonDiagonalSymmetric", &testing::NonDiagonalSensor,
                     Gauge::kSymmetric},
        RecoveryCase{"HardTriangular", &testing::HardSensor, Gauge::kUpperTriangular},
        RecoveryCase{"HardSymmetric", &testing::HardSensor, Gauge::kSymmetric}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(Fit, NoisyDataSameAnswerFromEveryStart) {
  // With noise the starts differ from the minimum, and the step weights
  // depend on the calibration: every start must reach the same fixed point.
  // sigma = 0.3 per channel on the hard sensor.
  SensorModel s = testing::HardSensor();
  s.noise.setConstant(0.3);
  const Dataset table = SimulateTurntable(testing::SeedDesign(s, 4));
  FitOptions options;
  options.field_magnitude = kField;
  options.start = FitStart::kClosedForm;
  const FitResult a = FitCalibration(table, options);
  options.start = FitStart::kEllipsoid;
  const FitResult b = FitCalibration(table, options);
  options.start = FitStart::kGiven;
  options.initial.offset = s.offset + Eigen::Vector3d(20.0, -15.0, 9.0);
  const FitResult c = FitCalibration(table, options);
  ASSERT_TRUE(a.IsSolutionUsable() && b.IsSolutionUsable() && c.IsSolutionUsable());
  EXPECT_GT((b.start.offset - b.calibration.offset).norm(), 1e-6);
  ExpectGaugeFreeNear(a.gauge_free, b.gauge_free, 1e-8);
  ExpectGaugeFreeNear(a.gauge_free, c.gauge_free, 1e-8);

  const Dataset free = SimulateFreeRotation(s, kField, 3000, 77);
  options.start = FitStart::kEllipsoid;
  const FitResult d = FitCalibration(free, options);
  options.start = FitStart::kGiven;
  const FitResult e = FitCalibration(free, options);
  ASSERT_TRUE(d.IsSolutionUsable() && e.IsSolutionUsable());

  ExpectGaugeFreeNear(d.gauge_free, e.gauge_free, 1e-8);
  EXPECT_LE(d.summary.final_cost, d.summary.initial_cost);
}

TEST(Fit, SymmetricAndTriangularGiveTheSameGaugeFreeResult) {
  SensorModel s = testing::HardSensor();
  s.noise.setConstant(0.3);
  const Dataset data = SimulateTurntable(testing::SeedDesign(s, 10));
  FitOptions tri, sym;
  tri.field_magnitude = sym.field_magnitude = kField;
  sym.gauge = Gauge::kSymmetric;
  const FitResult a = FitCalibration(data, tri);
  const FitResult b = FitCalibration(data, sym);
  ASSERT_TRUE(a.IsSolutionUsable() && b.IsSolutionUsable());
  EXPECT_EQ(b.gauge, Gauge::kSymmetric);
  EXPECT_TRUE(EigenNear(b.calibration.matrix, b.calibration.matrix.transpose(), 1e-15));
  EXPECT_EQ(a.calibration.matrix(2, 0), 0.0);
  ExpectGaugeFreeNear(a.gauge_free, b.gauge_free, 1e-9);
  EXPECT_TRUE(
      EigenNear(a.uncertainty.offset_std, b.uncertainty.offset_std, 1e-6));
  EXPECT_TRUE(EigenNear(a.uncertainty.sensitivity_std,
                        b.uncertainty.sensitivity_std, 1e-6));
  EXPECT_TRUE(EigenNear(ToGauge(a.calibration.matrix, Gauge::kSymmetric),
                        b.calibration.matrix, 1e-9));
}

TEST(Fit, UnknownFieldFixesFToOne) {
  const SensorModel truth = testing::NonDiagonalSensor();
  const Dataset data = SimulateTurntable(testing::SeedDesign(truth));
  const FitResult r = FitCalibration(data);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.BriefReport();
  EXPECT_FALSE(r.field_given);
  EXPECT_EQ(r.field_magnitude, 1.0);
  // Sensitivities are then raw units per field magnitude: F s_j.
  EXPECT_TRUE(EigenNear(r.gauge_free.sensitivity, kField * Truth(truth).sensitivity, 1e-9));
  EXPECT_TRUE(EigenNear(r.gauge_free.offset, truth.offset, 1e-9));
}

TEST(Fit, StepStandardErrorsWeightTheResiduals) {
  SensorModel s = testing::NonDiagonalSensor();
  s.noise.setConstant(0.4);
  const int per_step = 25;
  const Dataset data = SimulateTurntable(testing::SeedDesign(s, per_step));
  FitOptions options;
  options.field_magnitude = kField;
  const FitResult r = FitCalibration(data, options);
  ASSERT_TRUE(r.IsSolutionUsable());
  EXPECT_TRUE(r.points.weighted);
  // Plain solve, then re-weighting at the solution: at least 2 solves.
  EXPECT_GE(r.summary.solves, 2);
  EXPECT_NE(r.summary.FullReport().find("converged: yes"), std::string::npos);
  // Residuals in units of their own sigma: chi^2 / dof about 1. Its spread
  // is sqrt(2 / dof) = 0.04 for 1071 dof, and the weights from 25 samples
  // each inflate the mean to about (n - 1) / (n - 3) = 1.09.
  EXPECT_NEAR(r.summary.reduced_chi_square, 1.09, 0.15);
  // The standard errors' size is checked against the scatter of the
  // estimates in StandardErrorsMatchTheMonteCarloScatter.
  ASSERT_TRUE(r.uncertainty.covariance_ok);
  EXPECT_GT(r.uncertainty.offset_std.minCoeff(), 0.0);
  EXPECT_GT(r.uncertainty.sensitivity_std.minCoeff(), 0.0);
  EXPECT_GT(r.uncertainty.nonorthogonality_std_rad.minCoeff(), 0.0);
}

// Accumulates, per parameter, z^2 = ((estimate - truth) / reported_std)^2
// over the trials.
struct ZSquares {
  std::vector<double> sum;
  std::vector<std::string> names;
  void Add(int k, const std::string& name, double error, double std) {
    if (sum.size() <= static_cast<std::size_t>(k)) {
      sum.resize(k + 1, 0.0);
      names.resize(k + 1);
    }
    names[k] = name;
    sum[k] += (error / std) * (error / std);
  }
  void AddVectors(int k0, const std::string& name, const Eigen::Vector3d& estimate,
                  const Eigen::Vector3d& truth, const Eigen::Vector3d& std) {
    for (int j = 0; j < 3; ++j) {
      Add(k0 + j, name + "[" + std::to_string(j) + "]", estimate(j) - truth(j), std(j));
    }
  }
};

// The reported standard errors against the scatter of the estimates over K
// trials of independent noise (fixed seeds), per parameter: the norm fit's
// (inverse information), the known-angle turntable fit's, and the bootstrap
// spread (FitResult::bootstrap_std) of the bias-corrected norm fit.
//
// Statistics. For calibrated standard errors z = error / std is N(0, 1), so
// sum_K z^2 is chi-square with K degrees of freedom: mean z^2 is 1 with the
// relative standard deviation sqrt(2 / K). The window is 4 of those either
// side, 1 +- 4 sqrt(2 / K): at K = 60, mean z^2 in [0.27, 1.73], the RMS of
// z in [0.52, 1.32] (chi-square_60 beyond the upper edge has probability
// about 1e-3, below the lower edge < 1e-6). A standard error 0.6x the truth
// gives mean z^2 = 2.8, an estimate moved by 3 of them 10: both fail.
// The bootstrap spread is itself estimated from R = 8 replicates: per trial
// s^2 = sigma^2 chi2_{R-1} / (R-1), and a ratio z = e / s has heavy tails.
// Its check is the pooled ratio sum e^2 / sum s^2 over the trials instead,
// an F(K, K) variable: mean 1, relative standard deviation
// sqrt(2 / K + 2 / (K )) = 0.195 at K = 60, window 1 +- 0.78. The
// bootstrap describes the spread of the uncorrected fit (the corrected one
// less its estimated bias; the corrected estimate has the extra variance
// sigma^2 / R of the replicates' mean), so e is the uncorrected fit's error.
// Noise: 0.4 per sample, 25 samples a step (0.08 a step mean) for the norm
// and turntable fits; 0.1 per observation, one a step, for the bootstrap
// (bias ratio sigma sqrt(N) / F = 0.07: the second-order bias, of order
// 0.07 standard errors, does not move z).
TEST(Fit, StandardErrorsMatchTheMonteCarloScatter) {
  constexpr int kTrials = 60;
  constexpr int kReplicates = 8;
  SensorModel s = testing::NonDiagonalSensor();
  s.noise.setConstant(0.4);
  const GaugeFreeParameters truth = Truth(s);
  FitOptions norm_options;
  norm_options.field_magnitude = kField;
  TurntableFitOptions table_options;
  table_options.field_magnitude = kField;
  FitOptions boot_options;
  boot_options.field_magnitude = kField;
  boot_options.determinacy.compute_covariance = false;
  boot_options.bias_correction = BiasCorrection::kBootstrap;
  boot_options.bias_replicates = kReplicates;
  SensorModel clean_sensor = s;
  clean_sensor.noise.setZero();
  const Dataset clean = SimulateTurntable(testing::SeedDesign(clean_sensor));
  ZSquares norm, table;
  std::vector<double> boot_e2(9, 0.0), boot_s2(9, 0.0);
  for (int t = 0; t < kTrials; ++t) {
    SimulatorOptions o = testing::SeedDesign(s, 25);
    o.seed = 5100 + static_cast<std::uint64_t>(t);
    const Dataset data = SimulateTurntable(o);
    const FitResult r = FitCalibration(data, norm_options);
    ASSERT_TRUE(r.IsSolutionUsable()) << "trial " << t << ": " << r.BriefReport();
    ASSERT_TRUE(r.uncertainty.covariance_ok);
    norm.AddVectors(0, "offset", r.gauge_free.offset, truth.offset,
                    r.uncertainty.offset_std);
    norm.AddVectors(3, "sensitivity", r.gauge_free.sensitivity,
                    truth.sensitivity, r.uncertainty.sensitivity_std);
    norm.AddVectors(6, "nonorthogonality", r.gauge_free.nonorthogonality_rad,
                    truth.nonorthogonality_rad,
                    r.uncertainty.nonorthogonality_std_rad);

    const TurntableFitResult tr = FitTurntable(data, table_options);
    ASSERT_TRUE(tr.IsSolutionUsable()) << "trial " << t << ": " << tr.BriefReport();
    ASSERT_TRUE(tr.uncertainty.covariance_ok);
    table.AddVectors(0, "offset", tr.offset, s.offset,
                     tr.uncertainty.offset_std);
    table.AddVectors(3, "sensitivity", tr.gauge_free.sensitivity,
                     truth.sensitivity, tr.uncertainty.sensitivity_std);
    for (int i = 0; i < 9; ++i) {
      table.Add(
          6 + i,
          "W(" + std::to_string(i / 3) + "," + std::to_string(i % 3) + ")",
          tr.sensor_matrix(i / 3, i % 3) - s.w(i / 3, i % 3),
          tr.uncertainty.sensor_matrix_std(i / 3, i % 3));
    }

    const Dataset one = testing::WithObservationNoise(clean, 0.1, 7300 + t);
    const FitResult b = FitCalibration(one, boot_options);
    ASSERT_TRUE(b.IsSolutionUsable()) << "trial " << t << ": " << b.BriefReport();
    ASSERT_TRUE(b.bias.corrected) << "trial " << t;
    const GaugeFreeParameters& e = b.bias.estimated;
    const GaugeFreeParameters& spread = b.bias.bootstrap_std;
    for (int j = 0; j < 3; ++j) {
      boot_e2[j] += std::pow(b.gauge_free.offset(j) + e.offset(j) - truth.offset(j), 2);
      boot_s2[j] += std::pow(spread.offset(j), 2);
      boot_e2[3 + j] +=
          std::pow(b.gauge_free.sensitivity(j) + e.sensitivity(j) - truth.sensitivity(j), 2);
      boot_s2[3 + j] += std::pow(spread.sensitivity(j), 2);
      boot_e2[6 + j] += std::pow(b.gauge_free.nonorthogonality_rad(j) +
                                     e.nonorthogonality_rad(j) -
                                     truth.nonorthogonality_rad(j),
                                 2);
      boot_s2[6 + j] += std::pow(spread.nonorthogonality_rad(j), 2);
    }
  }
  const double k = kTrials;
  const double half = 4.0 * std::sqrt(2.0 / k);
  const auto check = [&](const char* fit, const ZSquares& z) {
    for (std::size_t i = 0; i < z.sum.size(); ++i) {
      const double mean_z2 = z.sum[i] / k;
      std::printf("[ %s %s: mean z^2 %.3f ]\n", fit, z.names[i].c_str(), mean_z2);
      EXPECT_NEAR(mean_z2, 1.0, half) << fit << " " << z.names[i];
    }
  };
  check("norm", norm);
  check("known-angle", table);
  const double boot_half = 4.0 * std::sqrt(2.0 / k + 2.0 / (k * (kReplicates - 1)));
  for (int i = 0; i < 9; ++i) {
    const double ratio = boot_e2[i] / boot_s2[i];
    std::printf("[ bootstrap parameter %d: sum e^2 / sum s^2 %.3f ]\n", i, ratio);
    EXPECT_NEAR(ratio, 1.0, boot_half) << "bootstrap parameter " << i;
  }
}

// ---------------------------------------------------------------------------
// Named failures.

TEST(FitStatuss, TooFewPoints) {
  const Dataset data = SimulateFreeRotation(testing::NonDiagonalSensor(), kField, 8, 1);
  const FitResult r = FitCalibration(data);
  EXPECT_EQ(r.summary.status, FitStatus::kTooFewPoints);
  EXPECT_FALSE(r.IsSolutionUsable());
  EXPECT_NE(r.summary.BriefReport().find("too_few_points"), std::string::npos);
}

TEST(FitStatuss, SingleSweep) {
  SimulatorOptions o = testing::SeedDesign(testing::NonDiagonalSensor());
  o.sweeps = "z";
  const FitResult r = FitCalibration(SimulateTurntable(o));
  EXPECT_EQ(r.summary.status, FitStatus::kSingleSweep);
}

TEST(FitStatuss, CoplanarFreeRotation) {
  // The steps of one sweep given as free-rotation samples: one ellipse.
  SimulatorOptions o = testing::SeedDesign(testing::NonDiagonalSensor());
  o.sweeps = "x";
  const Dataset sweep = SimulateTurntable(o);
  Dataset data;
  data.kind = DataKind::kFreeRotation;
  for (const Step& s : sweep.steps) data.samples.push_back({Sweep::kNone, 0.0, s.mean});
  const FitResult r = FitCalibration(data);
  EXPECT_EQ(r.summary.status, FitStatus::kCoplanar);
  EXPECT_LT(r.design.coverage_ratio, 1e-9);
  // The same from a given start: checked before solving.
  FitOptions given;
  given.start = FitStart::kGiven;
  EXPECT_EQ(FitCalibration(data, given).summary.status, FitStatus::kCoplanar);
}

TEST(FitStatuss, SingularStartIsNotPositiveDefinite) {
  const Dataset data = SimulateFreeRotation(testing::NonDiagonalSensor(), kField, 100, 2);
  FitOptions options;
  options.start = FitStart::kGiven;
  options.initial.matrix << 1, 0, 0, 0, 1, 0, 0, 0, 0;
  const FitResult r = FitCalibration(data, options);
  EXPECT_EQ(r.summary.status, FitStatus::kNotPositiveDefinite);
}

TEST(FitStatuss, NoConvergence) {
  const SensorModel truth = testing::HardSensor();
  const Dataset data = SimulateFreeRotation(truth, kField, 200, 4);
  FitOptions options;
  options.field_magnitude = kField;
  options.start = FitStart::kGiven;  // identity and zero offset: far off
  options.solver.max_iterations = 1;
  const FitResult r = FitCalibration(data, options);
  EXPECT_EQ(r.summary.status, FitStatus::kNoConvergence);
  EXPECT_FALSE(r.summary.converged);
  EXPECT_NE(r.summary.BriefReport().find("no_convergence"), std::string::npos);
}

TEST(FitStatuss, NotRunSaysSo) {
  const FitResult r;
  EXPECT_FALSE(r.IsSolutionUsable());
  EXPECT_EQ(r.summary.status, FitStatus::kNotRun);
  EXPECT_EQ(r.summary.BriefReport(), "FitCalibration was not called.");
  EXPECT_EQ(r.summary.solves, 0);
}

TEST(FitStatuss, InvalidOptionsAndDataThrow) {
  const Dataset free = SimulateFreeRotation(testing::NonDiagonalSensor(), kField, 50, 2);
  FitOptions bad;
  bad.solver.max_iterations = 0;
  EXPECT_THROW(FitCalibration(free, bad), std::invalid_argument);
  FitOptions cf;
  cf.start = FitStart::kClosedForm;
  EXPECT_THROW(FitCalibration(free, cf), std::invalid_argument);
  const Dataset table = SimulateTurntable(testing::SeedDesign(testing::NonDiagonalSensor()));
  FitOptions samples;
  samples.points = FitPoints::kSamples;
  EXPECT_THROW(FitCalibration(table, samples), std::invalid_argument);
}

// ---------------------------------------------------------------------------
// Robust loss.

TEST(Fit, RobustLossDiscountsDisturbances) {
  SensorModel s = testing::NonDiagonalSensor();
  s.noise.setConstant(0.1);
  Dataset data = SimulateFreeRotation(s, kField, 1000, 31);
  // 5 % of the samples disturbed by 6 uT along a fixed direction (a magnet
  // nearby): 60 sigma.
  const Eigen::Vector3d push(3.4, -4.1, 2.9);
  // A disturbance along the sphere's tangent hardly changes the norm: count
  // those that move the true calibrated norm by more than 10 sigma.
  const Calibration truth{s.w.inverse(), s.offset};
  int disturbed = 0, visible = 0;
  for (std::size_t i = 0; i < data.samples.size(); i += 20, ++disturbed) {
    data.samples[i].b += push;
    if (std::abs(truth.Apply(data.samples[i].b).norm() - kField) > 1.0) ++visible;
  }
  ASSERT_GT(visible, disturbed / 2);
  FitOptions options;
  options.field_magnitude = kField;
  const FitResult plain = FitCalibration(data, options);
  options.loss = RobustLoss::kHuber;
  const FitResult huber = FitCalibration(data, options);
  options.loss = RobustLoss::kCauchy;
  const FitResult cauchy = FitCalibration(data, options);
  ASSERT_TRUE(plain.IsSolutionUsable() && huber.IsSolutionUsable() && cauchy.IsSolutionUsable());
  EXPECT_EQ(plain.points.discounted, 0);
  // Every visible disturbance is discounted, and few clean samples (a clean
  // residual exceeds 2 c = 2.7 sigma with probability 0.7 %, 7 of 950).
  EXPECT_GE(huber.points.discounted, visible);
  EXPECT_LE(huber.points.discounted, disturbed + 20);
  EXPECT_GE(cauchy.points.discounted, visible);
  // Offset error: the robust fits are closer to the truth than the plain
  // one, and within 10 standard errors (sigma / sqrt(N / 3) = 0.0055).
  const double e_plain = (plain.calibration.offset - s.offset).norm();
  const double e_cauchy = (cauchy.calibration.offset - s.offset).norm();
  EXPECT_LT(e_cauchy, 0.5 * e_plain);
  EXPECT_LT(e_cauchy, 10 * 0.0055);
  EXPECT_LT((huber.calibration.offset - s.offset).norm(), e_plain);
}

TEST(Fit, RobustLossReducedFormulationHasThePerPointMinimum) {
  // The robust fit in the default (reduced) formulation against the plain
  // formulation, one autodiff residual block per point with Ceres' loss: the
  // same minimum to 1e-8 and the same standard errors to 1e-6 relative, for
  // both losses and both gauges, on samples of which 5 % are disturbed. Both
  // stop on the same tolerances (function 1e-12 relative): the minima agree
  // to well below the standard errors (about 5e-3 here).
  SensorModel s = testing::NonDiagonalSensor();
  s.noise.setConstant(0.1);
  Dataset data = SimulateFreeRotation(s, kField, 1000, 31);
  const Eigen::Vector3d push(3.4, -4.1, 2.9);
  for (std::size_t i = 0; i < data.samples.size(); i += 20) data.samples[i].b += push;
  for (Gauge gauge : {Gauge::kUpperTriangular, Gauge::kSymmetric}) {
    for (RobustLoss loss : {RobustLoss::kHuber, RobustLoss::kCauchy}) {
      SCOPED_TRACE(std::string(ToString(gauge)) + " " + ToString(loss));
      FitOptions options;
      options.field_magnitude = kField;
      options.gauge = gauge;
      options.loss = loss;
      const FitResult a = FitCalibration(data, options);
      ASSERT_TRUE(a.IsSolutionUsable()) << a.summary.BriefReport();
      for (CostFormulation f : {CostFormulation::kAutoDiff, CostFormulation::kBlocks}) {
        SCOPED_TRACE(ToString(f));
        options.formulation = f;
        const FitResult b = FitCalibration(data, options);
        ASSERT_TRUE(b.IsSolutionUsable()) << b.summary.BriefReport();
        // Each formulation's scale comes from its own first plain fit; the
        // two plain minima agree to the solver's tolerance.
        EXPECT_NEAR(a.points.loss_scale, b.points.loss_scale,
                    1e-8 * b.points.loss_scale);
        EXPECT_TRUE(EigenNear(a.calibration.matrix, b.calibration.matrix, 1e-8));
        EXPECT_TRUE(EigenNear(a.calibration.offset, b.calibration.offset, 1e-8));
        for (int j = 0; j < 3; ++j) {
          EXPECT_NEAR(a.uncertainty.offset_std(j), b.uncertainty.offset_std(j),
                      1e-6 * b.uncertainty.offset_std(j));
          EXPECT_NEAR(a.uncertainty.sensitivity_std(j),
                      b.uncertainty.sensitivity_std(j),
                      1e-6 * b.uncertainty.sensitivity_std(j));
        }
        for (int j = 0; j < 6; ++j) {
          EXPECT_NEAR(a.uncertainty.matrix_std(j), b.uncertainty.matrix_std(j),
                      1e-6 * b.uncertainty.matrix_std(j));
        }
        EXPECT_EQ(a.points.discounted, b.points.discounted);
      }
    }
  }
}

// ---------------------------------------------------------------------------
// Accuracy: a small fixed-seed Monte Carlo against the norm-only Cramer-Rao
// bound of docs/MATH.md section 5.

// I(theta) = sum_i grad g_i grad g_i^T / (grad_b g_i^T Sigma grad_b g_i) for
// g_i = |M (b_i - o)|^2 - F^2, theta = (6 entries of triangular M, o),
// evaluated at the truth on noise-free step means; returns the offset block
// of I^-1.
Eigen::Matrix3d NormOnlyOffsetBound(const SensorModel& truth,
                                    const std::vector<Eigen::Vector3d>& clean,
                                    double sigma_step) {
  const Eigen::Matrix3d m = ToGauge(truth.w.inverse(), Gauge::kUpperTriangular);
  const int entries[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
  Eigen::Matrix<double, 9, 9> info = Eigen::Matrix<double, 9, 9>::Zero();
  for (const Eigen::Vector3d& b : clean) {
    const Eigen::Vector3d e = b - truth.offset;
    const Eigen::Vector3d y = m * e;
    const Eigen::Vector3d grad_b = 2.0 * m.transpose() * y;  // = -dg/do
    Eigen::Matrix<double, 9, 1> grad;
    for (int k = 0; k < 6; ++k) {
      grad(k) = 2.0 * y(entries[k][0]) * e(entries[k][1]);  // dg/dM = 2 y e^T
    }
    grad.tail<3>() = -grad_b;
    const double var = sigma_step * sigma_step * grad_b.squaredNorm();
    info += grad * grad.transpose() / var;
  }
  return info.inverse().bottomRightCorner<3, 3>();
}

TEST(FitAccuracy, OffsetRmseReachesTheNormOnlyBound) {
  // Seed design, NonDiagonalSensor, sigma = 0.5 per sample, 25 samples per
  // step: sigma_step = 0.1 = 0.2 % of F. 48 seeds x 3 channels: the RMSE's
  // relative standard error is about 1 / sqrt(2 * 144) = 6 %, so 1.2x is
  // more than 3 standard errors above an efficient estimator. Weights from
  // each step's own 24-dof variance cost about sqrt((nu - 2) / (nu - 4)) =
  // 1.05x in RMSE.
  SensorModel s = testing::NonDiagonalSensor();
  const double sigma = 0.5;
  const int per_step = 25;
  const double sigma_step = sigma / std::sqrt(per_step);
  const std::vector<Eigen::Vector3d> clean =
      testing::StepPoints(SimulateTurntable(testing::SeedDesign(s)));
  const Eigen::Matrix3d bound = NormOnlyOffsetBound(s, clean, sigma_step);
  s.noise.setConstant(sigma);
  double sum2 = 0.0;
  const int seeds = 48;
  for (int seed = 1; seed <= seeds; ++seed) {
    SimulatorOptions o = testing::SeedDesign(s, per_step);
    o.seed = 1000 + seed;
    FitOptions options;
    options.field_magnitude = kField;
    options.determinacy.compute_covariance = false;
    const FitResult r = FitCalibration(SimulateTurntable(o), options);
    ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.BriefReport();
    sum2 += (r.calibration.offset - s.offset).squaredNorm();
  }
  const double rmse = std::sqrt(sum2 / seeds);
  const double crlb = std::sqrt(bound.trace());
  // The bound per channel relative to sigma_step, against the HMC2003 row of
  // docs/MATH.md section 5's table (0.22 nT for 4.2 nT per step; that sensor is
  // not this one, so within 10 %).
  EXPECT_NEAR(crlb / std::sqrt(3.0) / sigma_step, 0.22 / 4.2, 0.1 * 0.22 / 4.2);
  std::printf("[ offset RMSE %.5g, norm-only bound %.5g, ratio %.3f ]\n", rmse,
              crlb, rmse / crlb);
  EXPECT_LT(rmse, 1.2 * crlb) << "RMSE " << rmse << " bound " << crlb;
  EXPECT_GT(rmse, 0.7 * crlb) << "RMSE " << rmse << " bound " << crlb;
}


// The two forms of the "do not determine" message, built once for the norm
// fit and the known-angle fit (estimators/common/information.h), word for word as the
// estimators wrote them before: scripts and tests match them.
TEST(FitMessages, UndeterminedMessageKeepsItsTwoForms) {
  const std::vector<std::string> names = {"M(0,0)", "M(0,1)", "x offset"};
  EXPECT_EQ(internal::UndeterminedMessage(names, {0, 2}, 0.75, 0.5, "Do this."),
            "the data do not determine every parameter: the standard error of "
            "M(0,0), x offset is up to 0.75 times its scale (at most 0.5). Do this.");
  internal::Information info;
  info.evaluated = true;
  info.ratio = 1.234e-12;
  info.eigenvectors = Eigen::MatrixXd::Identity(3, 3);
  info.eigenvectors.col(0) << 0.8, -0.3, 0.29;
  EXPECT_EQ(internal::UndeterminedMessage(names, info, 1e-10, "Do that."),
            "the data do not determine every parameter: the unit-free "
            "information's smallest eigenvalue is 1.2e-12 of its largest (at least "
            "1e-10 is needed); the undetermined direction is mostly M(0,0), M(0,1). "
            "Do that.");
}

}  // namespace
}  // namespace magcal
