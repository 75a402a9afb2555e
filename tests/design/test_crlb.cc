// Tests of the Cramer-Rao bounds: information, inversion, Monte Carlo.
#include "magcal/crlb.h"

#include <cmath>
#include <cstdio>
#include <optional>
#include <random>

#include <Eigen/Geometry>
#include <Eigen/QR>
#include <gtest/gtest.h>

#include "crlb_monte_carlo.h"
#include "magcal/calibration.h"
#include "magcal/simulator.h"
#include "magcal/units.h"
#include "test_util.h"

namespace magcal {
namespace {

using testing::GaugeFreeVectorType;

// The seed design of docs/MATH.md section 5: 3 sweeps x 360 one-degree steps,
// axis east-west, F = 48.5 uT, inclination 64 deg, noise-free.
SimulatorOptions SeedDesign(const SensorModel& sensor) {
  SimulatorOptions sim;
  sim.sensor = sensor;
  sim.sensor.noise.setZero();
  sim.samples_per_step = 1;
  return sim;
}

CramerRaoOptions StepNoise(double sigma) {
  CramerRaoOptions options;
  options.observation_noise = Eigen::Vector3d::Constant(sigma);
  return options;
}

// Rounds to the number of significant digits printed in docs/MATH.md.
double RoundTo(double x, int digits) {
  const double scale =
      std::pow(10.0, digits - 1 - static_cast<int>(std::floor(std::log10(x))));
  return std::round(x * scale) / scale;
}

// docs/MATH.md section 5, the table: sigma(o) per step noise, norm-only and
// known angles, for an ideal sensor (W = I; the offset does not enter).
TEST(CramerRaoBound, ReproducesTheSeedDesignTable) {
  SensorModel sensor;
  sensor.offset = Eigen::Vector3d(3.719, -1.284, 0.4517);
  const SimulatorOptions sim = SeedDesign(sensor);
  const Dataset design = SimulateTurntable(sim);
  struct Row {
    double step_noise_ut, norm_only_nt, known_angle_nt;
    int norm_digits, known_digits;
  };
  // The table prints the MicroMag's step noise as 41 nT; its row is
  // 406 nT / sqrt(100) = 40.6 nT (with 41 nT the norm-only bound is
  // 2.16 nT, which would print as 2.2).
  const Row rows[] = {{0.0042, 0.22, 0.14, 2, 2},
                      {0.0406, 2.1, 1.3, 2, 2},
                      {0.320, 17.0, 10.5, 2, 3}};
  for (const Row& row : rows) {
    const CramerRaoBound norm =
        NormOnlyBound(sensor, design, StepNoise(row.step_noise_ut));
    const CramerRaoBound known =
        KnownAngleBound(sensor, sim.field, design, StepNoise(row.step_noise_ut));
    ASSERT_TRUE(norm.IsSolutionUsable()) << norm.message;
    ASSERT_TRUE(known.IsSolutionUsable()) << known.message;
    std::printf("step noise %.4g uT: sigma(o) norm-only %.4g nT, known angles %.4g nT\n",
                row.step_noise_ut, 1e3 * norm.stddev.offset(0), 1e3 * known.stddev.offset(0));
    for (int j = 0; j < 3; ++j) {
      const double n_nt = 1e3 * norm.stddev.offset(j);
      const double k_nt = 1e3 * known.stddev.offset(j);
      EXPECT_DOUBLE_EQ(RoundTo(n_nt, row.norm_digits), row.norm_only_nt)
          << "axis " << j << " norm-only " << n_nt << " nT";
      EXPECT_DOUBLE_EQ(RoundTo(k_nt, row.known_digits), row.known_angle_nt)
          << "axis " << j << " known angles " << k_nt << " nT";
    }
  }
}

// The bound on a standard deviation is linear in the noise.
TEST(CramerRaoBound, ScalesWithTheNoise) {
  const SensorModel sensor = testing::NonDiagonalSensor();
  const SimulatorOptions sim = SeedDesign(sensor);
  const Dataset design = SimulateTurntable(sim);
  const Dataset free = SimulateFreeRotation(sim.sensor, 48.5, 1080, 7);
  const double sigma = 0.0173;
  const CramerRaoBound n1 = NormOnlyBound(sensor, design, StepNoise(sigma));
  const CramerRaoBound n3 = NormOnlyBound(sensor, design, StepNoise(3 * sigma));
  const CramerRaoBound f1 = NormOnlyBound(sensor, free, StepNoise(sigma));
  const CramerRaoBound f3 = NormOnlyBound(sensor, free, StepNoise(3 * sigma));
  const CramerRaoBound k1 = KnownAngleBound(sensor, sim.field, design, StepNoise(sigma));
  const CramerRaoBound k3 =
      KnownAngleBound(sensor, sim.field, design, StepNoise(3 * sigma));
  for (const auto* pair : {&n1, &f1, &k1}) ASSERT_TRUE(pair->IsSolutionUsable()) << pair->message;
  const int rows = kMisalignmentIndex;  // the norm-only bound has no misalignment
  EXPECT_TRUE(testing::EigenNear(n3.covariance.topLeftCorner(rows, rows),
                                 9.0 * n1.covariance.topLeftCorner(rows, rows),
                                 1e-9));
  EXPECT_TRUE(testing::EigenNear(f3.covariance.topLeftCorner(rows, rows),
                                 9.0 * f1.covariance.topLeftCorner(rows, rows),
                                 1e-9));
  EXPECT_TRUE(testing::EigenNear(k3.covariance, 9.0 * k1.covariance, 1e-9));
  EXPECT_TRUE(std::isnan(n1.misalignment_stddev_rad(0)));
  EXPECT_TRUE((k1.misalignment_stddev_rad.array() > 0.0).all());
}

// sensor.noise / sqrt(count) is the same as giving the step noise.
TEST(CramerRaoBound, TakesTheStepNoiseFromTheSensor) {
  SensorModel sensor = testing::NonDiagonalSensor();
  SimulatorOptions sim = SeedDesign(sensor);
  sim.samples_per_step = 25;
  sim.sweep_deg = 90.0;  // few steps: a short test
  const Dataset design = SimulateTurntable(sim);
  sensor.noise = Eigen::Vector3d(0.05, 0.04, 0.06);
  CramerRaoOptions options;
  options.observation_noise = sensor.noise / 5.0;
  const CramerRaoBound a = KnownAngleBound(sensor, sim.field, design);
  const CramerRaoBound b = KnownAngleBound(sensor, sim.field, design, options);
  ASSERT_TRUE(a.IsSolutionUsable()) << a.message;
  EXPECT_TRUE(testing::EigenNear(a.covariance, b.covariance, 1e-12));
  const CramerRaoBound c = NormOnlyBound(sensor, design);
  const CramerRaoBound d = NormOnlyBound(sensor, design, options);
  ASSERT_TRUE(c.IsSolutionUsable()) << c.message;
  EXPECT_TRUE(testing::EigenNear(c.information, d.information, 1e-12));
}

// The known-angle model written out independently with the simulator's
// pieces: chart = W (row-major), o, field elevation, angle zeros.
Eigen::Vector3d PredictedReading(const Eigen::VectorXd& chart, double f_mag,
                                 double phi, Sweep sweep, double theta_deg) {
  Eigen::Matrix3d w;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) w(r, c) = chart(3 * r + c);
  }
  const double beta = chart(12);
  const Eigen::Vector3d f = f_mag * Eigen::Vector3d(std::sin(beta),
                                                    std::cos(beta) * std::cos(phi),
                                                    std::cos(beta) * std::sin(phi));
  const int k = SweepIndex(sweep);
  const double angle = theta_deg * kDegToRad + chart(13 + k);
  return w * Eigen::AngleAxisd(-angle, Eigen::Vector3d::Unit(k)) *
             MountMatrix(sweep) * f +
         chart.segment<3>(9);
}

// The analytic information equals sum J^T Sigma^-1 J with J by central
// differences of the model above, which at the truth reproduces the
// simulator's readings.
TEST(CramerRaoBound, KnownAngleInformationMatchesNumericJacobian) {
  SensorModel sensor = testing::NonDiagonalSensor();
  SimulatorOptions sim = SeedDesign(sensor);
  sim.field.axis_azimuth_deg = 37.0;  // field along the axis too
  sim.sweep_deg = 360.0;
  sim.step_deg = 15.0;
  sim.angle_zero_deg = {1.3, -0.7, 2.1};
  const Dataset design = SimulateTurntable(sim);
  CramerRaoOptions options = StepNoise(0.02);
  options.angle_zero_deg = sim.angle_zero_deg;
  const CramerRaoBound bound = KnownAngleBound(sensor, sim.field, design, options);
  ASSERT_TRUE(bound.IsSolutionUsable()) << bound.message;
  ASSERT_EQ(bound.chart.size(), 16u);

  const Eigen::Vector3d f = sim.field.InTable();
  const double phi = std::atan2(f(2), f(1));
  Eigen::VectorXd truth(16);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) truth(3 * r + c) = sensor.w(r, c);
  }
  truth.segment<3>(9) = sensor.offset;
  truth(12) = std::asin(f(0) / f.norm());
  for (int k = 0; k < 3; ++k) truth(13 + k) = sim.angle_zero_deg[k] * kDegToRad;

  Eigen::MatrixXd info = Eigen::MatrixXd::Zero(16, 16);
  const double h = 1e-6;
  for (const Step& s : design.steps) {
    EXPECT_TRUE(testing::EigenNear(
        PredictedReading(truth, f.norm(), phi, s.sweep, s.angle_deg), s.mean, 1e-12));
    Eigen::MatrixXd jac(3, 16);
    for (int p = 0; p < 16; ++p) {
      Eigen::VectorXd plus = truth, minus = truth;
      plus(p) += h;
      minus(p) -= h;
      jac.col(p) = (PredictedReading(plus, f.norm(), phi, s.sweep, s.angle_deg) -
                    PredictedReading(minus, f.norm(), phi, s.sweep, s.angle_deg)) /
                   (2 * h);
    }
    info += jac.transpose() * jac / (0.02 * 0.02);
  }
  EXPECT_TRUE(testing::EigenNear(bound.information, info, 1e-6 * info.norm()));
}

// The norm-only information against central differences of
// g = |M (b - o)|^2 - F^2 in the upper-triangular chart.
TEST(CramerRaoBound, NormOnlyInformationMatchesNumericGradient) {
  SensorModel sensor = testing::NonDiagonalSensor();
  const Dataset design = SimulateFreeRotation(sensor, 48.5, 200, 11);
  const Eigen::Vector3d sigma(0.03, 0.02, 0.05);
  CramerRaoOptions options;
  options.observation_noise = sigma;
  const CramerRaoBound bound = NormOnlyBound(sensor, design, options);
  ASSERT_TRUE(bound.IsSolutionUsable()) << bound.message;
  const Eigen::Matrix3d u = ToGauge(sensor.w.inverse(), Gauge::kUpperTriangular);
  const int upper[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
  auto g = [&](const Eigen::VectorXd& chart, const Eigen::Vector3d& b) {
    Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
    for (int k = 0; k < 6; ++k) m(upper[k][0], upper[k][1]) = chart(k);
    return (m * (b - chart.tail<3>())).squaredNorm() - 48.5 * 48.5;
  };
  Eigen::VectorXd truth(9);
  for (int k = 0; k < 6; ++k) truth(k) = u(upper[k][0], upper[k][1]);
  truth.tail<3>() = sensor.offset;
  Eigen::MatrixXd info = Eigen::MatrixXd::Zero(9, 9);
  const double h = 1e-5;
  for (const Sample& s : design.samples) {
    EXPECT_NEAR(g(truth, s.b), 0.0, 1e-9);
    Eigen::VectorXd grad(9);
    for (int p = 0; p < 9; ++p) {
      Eigen::VectorXd plus = truth, minus = truth;
      plus(p) += h;
      minus(p) -= h;
      grad(p) = (g(plus, s.b) - g(minus, s.b)) / (2 * h);
    }
    double var = 0.0;
    for (int j = 0; j < 3; ++j) {
      Eigen::Vector3d plus = s.b, minus = s.b;
      plus(j) += h;
      minus(j) -= h;
      const double dg = (g(truth, plus) - g(truth, minus)) / (2 * h);
      var += dg * dg * sigma(j) * sigma(j);
    }
    info += grad * grad.transpose() / var;
  }
  EXPECT_TRUE(testing::EigenNear(bound.information, info, 1e-6 * info.norm()));
}

// Sweeps about one axis only leave the calibration undetermined: a status,
// not an exception.
TEST(CramerRaoBound, ReportsAnUndeterminedDesign) {
  const SensorModel sensor = testing::NonDiagonalSensor();
  SimulatorOptions sim = SeedDesign(sensor);
  sim.sweeps = "x";
  const Dataset design = SimulateTurntable(sim);
  const CramerRaoBound norm = NormOnlyBound(sensor, design, StepNoise(0.01));
  const CramerRaoBound known = KnownAngleBound(sensor, sim.field, design, StepNoise(0.01));
  EXPECT_FALSE(norm.IsSolutionUsable());
  EXPECT_FALSE(known.IsSolutionUsable());
  EXPECT_NE(known.message.find("singular"), std::string::npos) << known.message;
  EXPECT_THROW(NormOnlyBound(sensor, design), std::invalid_argument);  // no noise
  EXPECT_THROW(KnownAngleBound(sensor, sim.field,
                               SimulateFreeRotation(sensor, 48.5, 10, 1),
                               StepNoise(0.01)),
               std::invalid_argument);
}

// The misalignment of M = R U: zero for an upper-triangular M (and W), the
// rotation vector (to first order) of R for M = R(a) U.
TEST(GaugeFreeVector, MatchesGaugeFreeAndMisalignment) {
  const SensorModel sensor = testing::NonDiagonalSensor();
  const GaugeFreeVectorType q = GaugeFreeVector(sensor.w, sensor.offset);
  const GaugeFreeParameters g = GaugeFreeFromSensor(sensor.w, sensor.offset);
  EXPECT_TRUE(testing::EigenNear(q.segment<3>(kOffsetIndex), g.offset, 1e-15));
  EXPECT_TRUE(testing::EigenNear(q.segment<3>(kSensitivityIndex), g.sensitivity, 1e-15));
  EXPECT_TRUE(testing::EigenNear(q.segment<3>(kNonorthogonalityIndex),
                                 g.nonorthogonality_rad, 1e-15));
  Eigen::Matrix3d u;
  u << 0.9319, -0.0213, 0.0147, 0.0, 1.0618, -0.0311, 0.0, 0.0, 0.8990;
  EXPECT_TRUE(testing::EigenNear(
      GaugeFreeVector(u.inverse(), sensor.offset).segment<3>(kMisalignmentIndex),
      Eigen::Vector3d::Zero(), 1e-14));
  const Eigen::Vector3d a(0.0021, -0.0013, 0.0032);  // rad
  const Eigen::Matrix3d r = Eigen::AngleAxisd(a.norm(), a.normalized()).toRotationMatrix();
  // vee((R - R^T) / 2) = sin|a| a / |a|.
  EXPECT_TRUE(testing::EigenNear(
      GaugeFreeVector((r * u).inverse(), sensor.offset).segment<3>(kMisalignmentIndex),
      std::sin(a.norm()) * a.normalized(), 1e-13));
}

// A simple efficient estimator for the linear special case of the
// known-angle model (field and angle zeros known): each channel regressed on
// [v_x, v_y, v_z, 1] with v = R_k(-theta) C_k f_table, which is b_j = W_j v + o_j.
// Gauss-Markov with Gaussian noise: it attains the bound on (W, o), and by
// the delta method on the gauge-free quantities at small noise.
std::optional<GaugeFreeVectorType> LinearKnownFieldFit(const Dataset& data,
                                                       const FieldModel& field) {
  const Eigen::Index n = static_cast<Eigen::Index>(data.steps.size());
  Eigen::MatrixXd a(n, 4), y(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Step& s = data.steps[static_cast<std::size_t>(i)];
    a.block<1, 3>(i, 0) = FieldInSensor(field, s.sweep, s.angle_deg).transpose();
    a(i, 3) = 1.0;
    y.row(i) = s.mean.transpose();
  }
  const Eigen::MatrixXd x = a.colPivHouseholderQr().solve(y);  // 4 x 3
  const Eigen::Matrix3d w = x.topRows(3).transpose();
  const Eigen::Vector3d o = x.row(3).transpose();
  return GaugeFreeVector(w, o);
}

// Monte Carlo of the linear fit on the seed design against the known-angle
// bound with the field and angle zeros known. 1000 trials: the sample
// standard deviation has a relative standard error of 1 / sqrt(2 (1000 - 1))
// = 2.2 %, so 10 % is 4.5 standard errors; the noise (0.05 uT per step, 0.1 %
// of F) keeps the delta method's second-order terms far below that.
TEST(CramerRaoBound, AgreesWithAMonteCarloOfAnEfficientEstimator) {
  const SensorModel sensor = testing::NonDiagonalSensor();
  SimulatorOptions sim = SeedDesign(sensor);
  const Dataset design = SimulateTurntable(sim);
  const double sigma = 0.05;
  CramerRaoOptions options = StepNoise(sigma);
  options.estimate_field = false;
  options.estimate_angle_zeros = false;
  const CramerRaoBound bound = KnownAngleBound(sensor, sim.field, design, options);
  ASSERT_TRUE(bound.IsSolutionUsable()) << bound.message;
  ASSERT_EQ(bound.chart.size(), 12u);

  SimulatorOptions noisy = sim;
  noisy.sensor.noise = Eigen::Vector3d::Constant(sigma);
  const testing::MonteCarloStats stats = testing::RunGaugeFreeMonteCarlo(
      [&](std::uint64_t seed) {
        SimulatorOptions s = noisy;
        s.seed = seed;
        return SimulateTurntable(s);
      },
      [&](const Dataset& d) { return LinearKnownFieldFit(d, sim.field); },
      GaugeFreeVector(sensor.w, sensor.offset), 1000, 20240601);
  ASSERT_EQ(stats.failures, 0);
  const Eigen::VectorXd bound_sd = bound.covariance.diagonal().cwiseSqrt();
  const int n = kGaugeFreeSize;
  const Eigen::ArrayXd ratio = stats.stddev.head(n).array() / bound_sd.head(n).array();
  std::printf("known angles: Monte Carlo sd / bound in [%.3f, %.3f]\n", ratio.minCoeff(),
              ratio.maxCoeff());
  for (int i = 0; i < n; ++i) EXPECT_NEAR(ratio(i), 1.0, 0.10) << "quantity " << i;
}

// A first-order efficient estimator of the norm-only model: Gauss-Newton on
// the Sampson residuals g_i / sqrt(grad_b g_i^T Sigma grad_b g_i) in the
// upper-triangular chart with F known, weights re-evaluated each iteration,
// started at the truth (the test is of the bound, not of a start).
std::optional<GaugeFreeVectorType> SampsonNormFit(const Dataset& data,
                                                  const SensorModel& truth,
                                                  double field, double sigma) {
  Eigen::Matrix3d u = ToGauge(truth.w.inverse(), Gauge::kUpperTriangular);
  Eigen::Vector3d o = truth.offset;
  const int upper[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
  for (int iteration = 0; iteration < 6; ++iteration) {
    Eigen::Matrix<double, 9, 9> h = Eigen::Matrix<double, 9, 9>::Zero();
    Eigen::Matrix<double, 9, 1> r = Eigen::Matrix<double, 9, 1>::Zero();
    for (const Sample& s : data.samples) {
      const Eigen::Vector3d d = s.b - o;
      const Eigen::Vector3d y = u * d;
      const double g = y.squaredNorm() - field * field;
      const Eigen::Vector3d grad_b = 2.0 * u.transpose() * y;
      Eigen::Matrix<double, 9, 1> grad;
      for (int k = 0; k < 6; ++k) grad(k) = 2.0 * y(upper[k][0]) * d(upper[k][1]);
      grad.tail<3>() = -grad_b;
      const double w = 1.0 / (sigma * sigma * grad_b.squaredNorm());
      h.noalias() += w * grad * grad.transpose();
      r.noalias() += w * g * grad;
    }
    const Eigen::Matrix<double, 9, 1> step = -h.ldlt().solve(r);
    for (int k = 0; k < 6; ++k) u(upper[k][0], upper[k][1]) += step(k);
    o += step.tail<3>();
  }
  GaugeFreeVectorType q = GaugeFreeVector(u.inverse(), o);
  q.segment<3>(kMisalignmentIndex).setConstant(std::nan(""));  // the gauge's
  return q;
}

// Monte Carlo of that estimator on free-rotation data (one fixed design of
// 1080 orientations, fresh noise per trial) against the norm-only bound:
// 500 trials, the sample standard deviation's relative standard error is
// 1 / sqrt(2 * 499) = 3.2 %, 10 % is 3.1 of them; noise 0.05 uT (0.1 % of F).
TEST(CramerRaoBound, NormOnlyAgreesWithAMonteCarloOfAnEfficientEstimator) {
  const SensorModel sensor = testing::NonDiagonalSensor();
  const double field = 48.5, sigma = 0.05;
  const Dataset design = SimulateFreeRotation(sensor, field, 1080, 3);
  const CramerRaoBound bound = NormOnlyBound(sensor, design, StepNoise(sigma));
  ASSERT_TRUE(bound.IsSolutionUsable()) << bound.message;
  const testing::MonteCarloStats stats = testing::RunGaugeFreeMonteCarlo(
      [&](std::uint64_t seed) {
        std::mt19937_64 rng(seed);
        std::normal_distribution<double> normal(0.0, sigma);
        Dataset d = design;
        for (Sample& s : d.samples) {
          for (int j = 0; j < 3; ++j) s.b(j) += normal(rng);
        }
        return d;
      },
      [&](const Dataset& d) { return SampsonNormFit(d, sensor, field, sigma); },
      GaugeFreeVector(sensor.w, sensor.offset), 500, 977);
  ASSERT_EQ(stats.failures, 0);
  const Eigen::VectorXd bound_sd = bound.covariance.diagonal().cwiseSqrt();
  const int n = kMisalignmentIndex;  // the norm-only model has no misalignment
  const Eigen::ArrayXd ratio = stats.stddev.head(n).array() / bound_sd.head(n).array();
  std::printf("norm-only: Monte Carlo sd / bound in [%.3f, %.3f]\n", ratio.minCoeff(),
              ratio.maxCoeff());
  for (int i = 0; i < n; ++i) EXPECT_NEAR(ratio(i), 1.0, 0.10) << "quantity " << i;
}

}  // namespace
}  // namespace magcal
