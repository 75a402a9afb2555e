// Tests of the known-angle turntable fit: model, start, fit, named failures.
#include <ceres/gradient_checker.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "estimators/turntable/cost.h"
#include "magcal/step_noise.h"
#include "magcal/simulator.h"
#include "magcal/turntable_fit.h"
#include "magcal/units.h"
#include "problem_eval.h"
#include "test_util.h"

namespace magcal {
namespace {

using testing::EigenNear;

// A sensor with scale differences, non-orthogonality and a misalignment of
// about 1.5 deg to the fixture: W = U R^T (the header's convention), U upper
// triangular and not round, R a rotation of 1.5 deg about a skew axis.
Eigen::Matrix3d MisalignedRotation() {
  return Eigen::AngleAxisd(1.5 * kDegToRad,
                           Eigen::Vector3d(0.31, -0.78, 0.55).normalized())
      .toRotationMatrix();
}
SensorModel MisalignedSensor() {
  SensorModel s = testing::NonDiagonalSensor();
  Eigen::Matrix3d u;
  // clang-format off
  u << 1.0731, 0.0213, -0.0147,
       0.0,    0.9418,  0.0311,
       0.0,    0.0,     1.1123;
  // clang-format on
  s.w = u * MisalignedRotation().transpose();
  return s;
}

// The truth in the fit's gauge (header): e from f_a = F sin e, phi from the
// perpendicular part, zero_k = angle_zero_deg[k] - phi.
struct Truth {
  double elevation_rad = 0.0;
  double phi_rad = 0.0;
};
Truth TruthOf(const FieldModel& field) {
  const Eigen::Vector3d f = field.InTable();
  Truth t;
  t.elevation_rad = std::asin(f(0) / field.magnitude);
  t.phi_rad = std::atan2(f(2), f(1));
  return t;
}

struct Case {
  double axis_azimuth_deg;
  double sweep_deg;
};

SimulatorOptions Experiment(const Case& c, const SensorModel& sensor) {
  SimulatorOptions sim;
  sim.sensor = sensor;
  sim.field.magnitude = 48.37;
  sim.field.inclination_deg = 63.71;
  sim.field.axis_azimuth_deg = c.axis_azimuth_deg;
  sim.sweep_deg = c.sweep_deg;
  sim.samples_per_step = 1;
  sim.angle_zero_deg = {7.3, -21.9, 133.4};
  return sim;
}

TurntableFitOptions Known(double magnitude) {
  TurntableFitOptions o;
  o.field_magnitude = magnitude;
  return o;
}

// --- The model ---------------------------------------------------------------

TEST(TurntableModel, ZeroResidualAtTheTruth) {
  const SensorModel sensor = MisalignedSensor();
  const SimulatorOptions sim = Experiment({31.0, 360.0}, sensor);
  const Dataset data = SimulateTurntable(sim);
  const Truth t = TruthOf(sim.field);
  std::array<double, 9> w;
  Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(w.data()) = sensor.w;
  const double drift[3] = {0.0, 0.0, 0.0};
  double elevation = t.elevation_rad;
  double max_residual = 0.0;
  for (const Step& s : data.steps) {
    const int k = SweepIndex(s.sweep);
    double zero = sim.angle_zero_deg[k] * kDegToRad - t.phi_rad;
    const internal::TurntableStepCost cost(k, s.angle_deg * kDegToRad, 0.3,
                                           s.mean, Eigen::Vector3d::Ones(),
                                           sim.field.magnitude);
    double r[3];
    ASSERT_TRUE(
        cost(w.data(), sensor.offset.data(), &elevation, &zero, drift, r));
    for (double x : r) max_residual = std::max(max_residual, std::abs(x));
  }
  EXPECT_LT(max_residual, 1e-12);
}

TEST(TurntableModel, AutodiffJacobianMatchesNumeric) {
  const Eigen::Vector3d mean(12.3, -40.1, 7.7), sigma(0.011, 0.013, 0.009);
  for (int k = 0; k < 3; ++k) {
    std::unique_ptr<ceres::CostFunction> cost(
        internal::TurntableStepCost::Create(k, 1.234 + k, -0.217, mean, sigma,
                                            48.37));
    const Eigen::Matrix3d w = MisalignedSensor().w;
    std::array<double, 9> wp;
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(wp.data()) = w;
    double o[3] = {3.7, -1.3, 0.45};
    double elevation = 0.41, zero = -0.77;
    double drift[3] = {0.02, -0.013, 0.007};
    const double* params[5] = {wp.data(), o, &elevation, &zero, drift};
    const std::vector<const ceres::Manifold*> manifolds(5, nullptr);
    ceres::NumericDiffOptions nd;
    ceres::GradientChecker checker(cost.get(), &manifolds, nd);
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(params, 1e-7, &results)) << results.error_log;
  }
}

// --- The per-sweep reduction -------------------------------------------------

// One sweep's steps for the reduction tests: recorded angles, turns from the
// sweep's middle, means from the simulator and standard errors that change
// from step to step (so that the weights are not one common factor).
struct SweepSteps {
  std::vector<double> theta_rad, turns;
  std::vector<Eigen::Vector3d> mean, sigma;
};
SweepSteps StepsOf(const Dataset& data, int k) {
  SweepSteps s;
  double mid = 0.0;
  int n = 0;
  for (const Step& step : data.steps) {
    if (SweepIndex(step.sweep) != k) continue;
    mid += step.angle_deg;
    ++n;
  }
  mid /= n;
  for (const Step& step : data.steps) {
    if (SweepIndex(step.sweep) != k) continue;
    const double i = static_cast<double>(s.theta_rad.size());
    s.theta_rad.push_back(step.angle_deg * kDegToRad);
    s.turns.push_back((step.angle_deg - mid) / 360.0);
    s.mean.push_back(step.mean);
    s.sigma.push_back(Eigen::Vector3d(0.011 * (1.0 + 0.31 * std::sin(0.7 * i)),
                                      0.013 * (1.0 + 0.23 * std::cos(1.3 * i)),
                                      0.0093 * (1.0 + 0.17 * std::sin(2.9 * i))));
  }
  return s;
}

// A point of parameter space away from the truth: the residuals are not
// zero, so that the cost and gradient are not trivially equal.
struct SweepParameters {
  std::array<double, 9> w;
  double o[3] = {3.71, -1.33, 0.457};
  double elevation = 0.413;
  double zero[3] = {-0.771, 0.219, 2.03};
  double drift[3][3] = {{0.021, -0.013, 0.0071},
                        {-0.017, 0.0093, 0.031},
                        {0.0057, -0.027, 0.012}};
  SweepParameters() {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(w.data()) =
        MisalignedSensor().w + 0.013 * Eigen::Matrix3d::Ones();
  }
};

TEST(TurntableModel, SweepReductionJacobianMatchesNumeric) {
  // The analytic Jacobian of the reduced residuals is their derivative.
  SimulatorOptions sim = Experiment({31.0, 40.0}, MisalignedSensor());
  sim.step_deg = 6.0;  // 7 steps a sweep
  const Dataset data = SimulateTurntable(sim);
  for (int k = 0; k < 3; ++k) {
    SCOPED_TRACE(k);
    const SweepSteps s = StepsOf(data, k);
    internal::TurntableSweepCost cost(k, s.theta_rad, s.turns, s.mean, s.sigma,
                                      sim.field.magnitude);
    SweepParameters p;
    const double* params[5] = {p.w.data(), p.o, &p.elevation, &p.zero[k],
                               p.drift[k]};
    const std::vector<const ceres::Manifold*> manifolds(5, nullptr);
    ceres::NumericDiffOptions nd;
    ceres::GradientChecker checker(&cost, &manifolds, nd);
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(params, 1e-7, &results)) << results.error_log;
  }
}

TEST(TurntableModel, SweepReductionMatchesTheStepResiduals) {
  // Per sweep, the 13 reduced residuals have the cost, gradient and
  // Gauss-Newton matrix J^T J of the 3 n step residuals: an identity
  // (Pythagoras at each channel's linear least-squares solution), so the
  // tolerances are rounding: 1e-12 of the cost, 1e-9 of the largest gradient
  // entry, 1e-10 of sqrt(J^T J_ii J^T J_jj). Full 450 deg sweeps (451 steps),
  // partial 36 deg ones (7 steps, an ill-conditioned sinusoid design) and 3
  // steps a sweep (fewer steps than the 4 coefficients a channel: X_j is
  // rank-deficient and the channel's least-squares residual is zero).
  struct Design {
    double sweep_deg, step_deg;
  };
  for (const Design& design : {Design{450.0, 1.0}, Design{40.0, 6.0},
                               Design{15.0, 6.0}}) {
    SCOPED_TRACE(design.sweep_deg);
    SimulatorOptions sim = Experiment({31.0, design.sweep_deg}, MisalignedSensor());
    sim.step_deg = design.step_deg;
    const Dataset data = SimulateTurntable(sim);
    SweepParameters p, q;  // one copy of the parameters per problem
    ceres::Problem steps, reduced;
    for (int k = 0; k < 3; ++k) {
      const SweepSteps s = StepsOf(data, k);
      for (std::size_t i = 0; i < s.theta_rad.size(); ++i) {
        steps.AddResidualBlock(
            internal::TurntableStepCost::Create(k, s.theta_rad[i], s.turns[i],
                                                s.mean[i], s.sigma[i],
                                                sim.field.magnitude),
            nullptr, p.w.data(), p.o, &p.elevation, &p.zero[k], p.drift[k]);
      }
      reduced.AddResidualBlock(
          new internal::TurntableSweepCost(k, s.theta_rad, s.turns, s.mean,
                                           s.sigma, sim.field.magnitude),
          nullptr, q.w.data(), q.o, &q.elevation, &q.zero[k], q.drift[k]);
    }
    const testing::Evaluated a = testing::EvaluateProblem(&reduced);
    const testing::Evaluated b = testing::EvaluateProblem(&steps);
    ASSERT_EQ(a.gradient.size(), 9 + 3 + 1 + 3 + 9);
    ASSERT_EQ(b.gradient.size(), a.gradient.size());
    EXPECT_GT(b.cost, 1.0);
    EXPECT_NEAR(a.cost, b.cost, 1e-12 * b.cost);
    EXPECT_TRUE(EigenNear(a.gradient, b.gradient,
                          1e-9 * b.gradient.cwiseAbs().maxCoeff()));
    for (Eigen::Index i = 0; i < a.jtj.rows(); ++i) {
      for (Eigen::Index j = 0; j < a.jtj.cols(); ++j) {
        EXPECT_NEAR(a.jtj(i, j), b.jtj(i, j),
                    1e-10 * std::sqrt(b.jtj(i, i) * b.jtj(j, j)))
            << i << ", " << j;
      }
    }
  }
}

TEST(TurntableModel, MisalignmentIsTheRotationOfTheRqDecomposition) {
  const SensorModel s = MisalignedSensor();
  Eigen::Matrix3d upper;
  const Eigen::Matrix3d r = MisalignmentRotation(s.w.inverse(), &upper);
  EXPECT_TRUE(EigenNear(r, MisalignedRotation(), 1e-13));
  EXPECT_NEAR(upper(1, 0), 0.0, 0.0);
  EXPECT_TRUE(EigenNear(r * upper, s.w.inverse(), 1e-13));
  const Eigen::Vector3d v = RotationVectorDeg(r);
  EXPECT_NEAR(v.norm(), 1.5, 1e-12);
}

// --- Noise-free recovery
// -------------------------------------------------------

class NoiseFree : public ::testing::TestWithParam<Case> {};

void ExpectTruth(const SimulatorOptions& sim, const Eigen::Matrix3d& w,
                 const Eigen::Vector3d& o, double elevation_rad,
                 const Eigen::Vector3d& zero_rad, double tol) {
  const Truth t = TruthOf(sim.field);
  EXPECT_TRUE(EigenNear(w, sim.sensor.w, tol));
  EXPECT_TRUE(EigenNear(o, sim.sensor.offset, tol));
  EXPECT_NEAR(elevation_rad, t.elevation_rad, tol);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(
        std::remainder(
            zero_rad(k) - (sim.angle_zero_deg[k] * kDegToRad - t.phi_rad),
            2 * kPi),
        0.0, tol)
        << "sweep " << k;
  }
}

TEST_P(NoiseFree, ClosedFormStartIsExact) {
  const SimulatorOptions sim = Experiment(GetParam(), MisalignedSensor());
  const Dataset data = SimulateTurntable(sim);
  std::vector<SweepConstants> c;
  for (Sweep k : kAllSweeps)
    c.push_back(SineFitSweepConstants(k, data.StepsOf(k)));
  const TurntableStart s = ComputeTurntableStart(c, sim.field.magnitude);
  ASSERT_TRUE(s.IsSolutionUsable()) << s.message;
  ExpectTruth(sim, s.w, s.offset, s.elevation_rad, s.zero_rad, 1e-9);
  EXPECT_LT(s.phase_residual, 1e-12);
}

TEST_P(NoiseFree, FitRecoversAllTwelveParameters) {
  const SimulatorOptions sim = Experiment(GetParam(), MisalignedSensor());
  const Dataset data = SimulateTurntable(sim);
  const TurntableFitResult r = FitTurntable(data, Known(sim.field.magnitude));
  ASSERT_TRUE(r.summary.IsSolutionUsable()) << r.summary.BriefReport();
  ExpectTruth(sim, r.sensor_matrix, r.offset, r.field_elevation_deg * kDegToRad,
              r.angle_zero_deg * kDegToRad, 1e-9);
  const Eigen::Vector3d misalignment_deg =
      RotationVectorDeg(MisalignedRotation());
  EXPECT_TRUE(EigenNear(r.misalignment_deg, misalignment_deg, 1e-9));
  EXPECT_TRUE(EigenNear(r.calibration.matrix, sim.sensor.w.inverse(), 1e-9));
  for (int k = 0; k < 3; ++k) EXPECT_LT(r.points.residual_rms(k), 1e-9);
}

INSTANTIATE_TEST_SUITE_P(
    AxisAndSweepLength, NoiseFree,
    ::testing::Values(Case{90.0, 360.0}, Case{45.0, 360.0}, Case{0.0, 360.0},
                      Case{90.0, 450.0}, Case{45.0, 450.0}, Case{0.0, 450.0}),
    [](const ::testing::TestParamInfo<Case>& info) {
      return "azimuth" +
             std::to_string(static_cast<int>(info.param.axis_azimuth_deg)) +
             "_sweep" + std::to_string(static_cast<int>(info.param.sweep_deg));
    });

// The field along the turntable axis (axis north-south, inclination 0):
// no sweep's reading turns, so the data fix neither the offsets nor the
// sensitivities. The information is singular: a named status, not a
// "converged" fit with zero standard errors. 25 degrees off the axis the
// same design is determined. Noise 0.05 per sample (the bundled sample's order).
TEST(TurntableFit, FieldAlongTheAxisIsUnobservable) {
  for (const double inclination_deg : {0.0, 25.0}) {
    SimulatorOptions sim = Experiment({0.0, 360.0}, MisalignedSensor());
    sim.field.inclination_deg = inclination_deg;
    sim.step_deg = 5.0;
    sim.sensor.noise = Eigen::Vector3d::Constant(0.05);
    sim.seed = 11;
    const TurntableFitResult r =
        FitTurntable(SimulateTurntable(sim), Known(sim.field.magnitude));
    if (inclination_deg == 0.0) {
      EXPECT_EQ(r.summary.status, TurntableFitStatus::kUnobservable)
          << r.summary.BriefReport();
      EXPECT_FALSE(r.summary.IsSolutionUsable());
      // Jacobi scaling makes vanishing columns (the entries of W that
      // multiply the field across the axis) unit-sized, so the second test
      // names what is undetermined: standard errors above the scale (here the
      // angle zeros: nothing turns).
      EXPECT_THAT(r.summary.message, ::testing::HasSubstr("do not determine"));
      EXPECT_THAT(r.summary.message, ::testing::HasSubstr("standard error"));
      EXPECT_FALSE(r.uncertainty.covariance_ok);
    } else {
      EXPECT_TRUE(r.summary.IsSolutionUsable()) << r.summary.BriefReport();
      EXPECT_GT(r.summary.information_ratio, Known(0.0).determinacy.min_information_ratio);
      EXPECT_TRUE(r.uncertainty.covariance_ok);
    }
  }
}

// A design with the field close to the turntable axis: with the axis
// vertical at an inclination I, or horizontal north-south at 90 deg - I as
// here, the field stands I out of the plane in which the table turns, and
// the rotating part F cos(I) shrinks to nothing at 90 deg. 5 deg steps.
TurntableFitResult FitNearTheAxis(double elevation_deg, double noise,
                                  std::uint64_t seed, SimulatorOptions* sim) {
  *sim = Experiment({0.0, 360.0}, MisalignedSensor());
  sim->field.inclination_deg = 90.0 - elevation_deg;
  sim->step_deg = 5.0;
  sim->sensor.noise = Eigen::Vector3d::Constant(noise);
  sim->seed = seed;
  return FitTurntable(SimulateTurntable(*sim), Known(sim->field.magnitude));
}

// On the way to the axis the fit must stay honest: either its status is not
// usable (kUnobservable, kNoConvergence, ...), or W, o and e are within 5 of
// their own standard errors of the truth; up to 85 deg it must deliver.
// Noise 0.05 and 1 per sample. The sensitivities s_j = |row j of W| are
// checked the same way up to 89 deg; beyond, the fit is weak
// (SensitivityStandardErrorsHoldNearTheAxis).
TEST(TurntableFit, FieldNearTheAxisIsDeterminedOrNamed) {
  const double elevations_deg[] = {60.0, 70.0, 80.0, 85.0, 87.0,
                                   88.0, 89.0, 89.5, 89.9, 90.0};
  for (const double noise : {0.05, 1.0}) {
    for (const double elevation_deg : elevations_deg) {
      for (std::uint64_t seed = 1; seed <= 3; ++seed) {
        SimulatorOptions sim;
        const TurntableFitResult r =
            FitNearTheAxis(elevation_deg, noise, seed, &sim);
        const std::string where = "elevation " + std::to_string(elevation_deg) +
                                  " deg, noise " + std::to_string(noise) +
                                  ", seed " + std::to_string(seed) + ": " +
                                  r.summary.BriefReport();
        if (elevation_deg <= 85.0) {
          EXPECT_TRUE(r.summary.IsSolutionUsable()) << where;
        }
        if (elevation_deg == 90.0) {
          EXPECT_FALSE(r.summary.IsSolutionUsable()) << where;
        }
        if (!r.summary.IsSolutionUsable()) continue;
        ASSERT_TRUE(r.uncertainty.covariance_ok) << where;
        for (int j = 0; j < 3; ++j) {
          EXPECT_NEAR(r.offset(j), sim.sensor.offset(j),
                      5 * r.uncertainty.offset_std(j))
              << where;
        }
        for (int i = 0; i < 9; ++i) {
          EXPECT_NEAR(r.sensor_matrix(i / 3, i % 3), sim.sensor.w(i / 3, i % 3),
                      5 * r.uncertainty.sensor_matrix_std(i / 3, i % 3))
              << where << ", W(" << i / 3 << "," << i % 3 << ")";
        }
        EXPECT_NEAR(r.field_elevation_deg,
                    TruthOf(sim.field).elevation_rad * kRadToDeg,
                    5 * r.uncertainty.field_elevation_std_deg)
            << where;
        if (elevation_deg > 89.0) continue;
        const GaugeFreeParameters g =
            GaugeFreeFromSensor(sim.sensor.w, sim.sensor.offset);
        for (int j = 0; j < 3; ++j) {
          EXPECT_NEAR(r.gauge_free.sensitivity(j), g.sensitivity(j),
                      5 * r.uncertainty.sensitivity_std(j))
              << where << ", sensitivity " << j;
        }
      }
    }
  }
}

// At 89.5 deg with noise 1 per sample (the rotating part 0.42; standard
// errors of 0.22-0.33 on W's entries, 16-24 % of their scale) the fit used
// to report success with a sensitivity s_y = 0.757 against the true 0.942,
// 12 of its standard errors of 0.0154: row y of W lies nearly across the
// direction the data hardly fix (about (1, 1, 1)), so |row| is at its
// minimum along it, biased low, and its first-order standard error nearly
// vanishes. The design test now names it: W's standard errors are about 80x
// those of the paper's design (TurntableFitOptions::max_design_std_ratio).
TEST(TurntableFit, SensitivityStandardErrorsHoldNearTheAxis) {
  SimulatorOptions sim;
  const TurntableFitResult r = FitNearTheAxis(89.5, 1.0, 3, &sim);
  if (!r.summary.IsSolutionUsable()) {
    EXPECT_EQ(r.summary.status, TurntableFitStatus::kWeak) << r.summary.BriefReport();
    return;
  }
  const GaugeFreeParameters g =
      GaugeFreeFromSensor(sim.sensor.w, sim.sensor.offset);
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(r.gauge_free.sensitivity(j), g.sensitivity(j),
                5 * r.uncertainty.sensitivity_std(j))
        << "sensitivity " << j << ": " << r.summary.BriefReport();
  }
}

// The design test. W's rows are fixed by sum_i f_i f_i^T / sigma^2; with the
// field across the axis in each of 3 sweeps of N / 3 steps that is
// N F^2 / (3 sigma^2) I, so every entry's standard error is at least about
// sigma sqrt(3) / (F sqrt(N)): the ratio is near 1 on the paper's design
// (1.2-1.3: W's off-diagonal entries share information with the angle zeros
// and the elevation) and grows as 0.7 / cos(I) with the field I out of the
// turning plane, at any noise. The threshold 30 is crossed near 89 deg.
TEST(TurntableFit, WeakDesignIsNamedWithTheFieldsAngle) {
  for (const double noise : {0.05, 1.0}) {
    SimulatorOptions sim;
    const TurntableFitResult across = FitNearTheAxis(0.0, noise, 5, &sim);
    ASSERT_TRUE(across.summary.IsSolutionUsable()) << across.summary.BriefReport();
    EXPECT_GT(across.summary.design_std_ratio, 1.0);
    EXPECT_LT(across.summary.design_std_ratio, 1.6);
    const TurntableFitResult at85 = FitNearTheAxis(85.0, noise, 5, &sim);
    ASSERT_TRUE(at85.summary.IsSolutionUsable()) << at85.summary.BriefReport();
    // 0.7 / cos(85 deg) = 8.0.
    EXPECT_NEAR(at85.summary.design_std_ratio, 8.0, 1.0);
    const TurntableFitResult at89 = FitNearTheAxis(89.5, noise, 5, &sim);
    EXPECT_EQ(at89.summary.status, TurntableFitStatus::kWeak) << at89.summary.BriefReport();
    EXPECT_GT(at89.summary.design_std_ratio, 30.0);
    EXPECT_NE(at89.summary.message.find("deg out of the plane"), std::string::npos)
        << at89.summary.message;
  }
  TurntableFitStatus parsed = TurntableFitStatus::kNotRun;
  ASSERT_TRUE(TurntableFitStatusFromString("weak", &parsed));
  EXPECT_EQ(parsed, TurntableFitStatus::kWeak);
}

TEST(TurntableFit, TwoSweepsSuffice) {
  SimulatorOptions sim = Experiment({45.0, 360.0}, MisalignedSensor());
  sim.sweeps = "xz";
  const TurntableFitResult r =
      FitTurntable(SimulateTurntable(sim), Known(sim.field.magnitude));
  ASSERT_TRUE(r.summary.IsSolutionUsable()) << r.summary.BriefReport();
  EXPECT_TRUE(EigenNear(r.sensor_matrix, sim.sensor.w, 1e-9));
  EXPECT_TRUE(EigenNear(r.offset, sim.sensor.offset, 1e-9));
}

TEST(TurntableFit, UnknownMagnitudeFixesTheFieldToOne) {
  const SimulatorOptions sim = Experiment({0.0, 360.0}, MisalignedSensor());
  const TurntableFitResult r = FitTurntable(SimulateTurntable(sim), Known(0.0));
  ASSERT_TRUE(r.summary.IsSolutionUsable()) << r.summary.BriefReport();
  EXPECT_EQ(r.field_magnitude, 1.0);
  // The scale of W trades with F: W F is what the data fix.
  EXPECT_TRUE(
      EigenNear(r.sensor_matrix, sim.sensor.w * sim.field.magnitude, 1e-9));
  EXPECT_TRUE(EigenNear(r.offset, sim.sensor.offset, 1e-9));
}

TEST(TurntableFit, RecoversALinearDriftPerSweep) {
  const SimulatorOptions sim = Experiment({45.0, 450.0}, MisalignedSensor());
  Dataset data = SimulateTurntable(sim);
  const Eigen::Matrix3d drift = (Eigen::Matrix3d() << 0.031, -0.017, 0.009,
                                 -0.012, 0.027, -0.021, 0.006, 0.014, -0.033)
                                    .finished();
  for (Step& s : data.steps) {
    // tau = (theta - mid) / 360 turns, mid = middle of the sweep's angles.
    const double mid = 0.5 * (sim.sweep_deg - sim.step_deg);
    s.mean += drift.col(SweepIndex(s.sweep)) * (s.angle_deg - mid) / 360.0;
  }
  TurntableFitOptions o = Known(sim.field.magnitude);
  o.fit_drift = true;
  const TurntableFitResult r = FitTurntable(data, o);
  ASSERT_TRUE(r.summary.IsSolutionUsable()) << r.summary.BriefReport();
  EXPECT_TRUE(EigenNear(r.sensor_matrix, sim.sensor.w, 1e-9));
  EXPECT_TRUE(EigenNear(r.offset, sim.sensor.offset, 1e-9));
  EXPECT_TRUE(EigenNear(r.drift_per_turn, drift, 1e-9));
}

// --- Named failures ----------------------------------------------------------

// Step noise of 41 nT (MicroMag, 406 nT per sample, 100 averaged).
Dataset Noisy(Dataset data, double sigma_step, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, sigma_step);
  for (Step& s : data.steps) {
    for (int j = 0; j < 3; ++j) s.mean(j) += normal(rng);
    s.count = 100;
    s.stddev.setConstant(sigma_step * 10.0);  // standard error = sigma_step
  }
  return data;
}

TEST(TurntableFit, ReversedAnglesAreNamedAndTheOptionFixesThem) {
  const SimulatorOptions sim = Experiment({45.0, 360.0}, MisalignedSensor());
  Dataset data = Noisy(SimulateTurntable(sim), 0.041, 11);
  for (Step& s : data.steps) s.angle_deg = -s.angle_deg;
  const TurntableFitResult r = FitTurntable(data, Known(sim.field.magnitude));
  EXPECT_EQ(r.summary.status, TurntableFitStatus::kAnglesReversed);
  EXPECT_FALSE(r.summary.IsSolutionUsable());
  EXPECT_NE(r.summary.message.find("the table turns the other way"),
            std::string::npos)
      << r.summary.message;
  EXPECT_NE(r.summary.message.find("wrong mount or reversed angles?"),
            std::string::npos)
      << r.summary.message;

  TurntableFitOptions o = Known(sim.field.magnitude);
  o.reverse_angles = true;
  const TurntableFitResult fixed = FitTurntable(data, o);
  EXPECT_TRUE(fixed.summary.IsSolutionUsable()) << fixed.summary.BriefReport();
  // With the option the fit sees the recorded angles again: it is the fit
  // of the unreversed data, to the solver's tolerance (1e-6 of a standard
  // error). That fit's error over its standard error is N(0, 1) per
  // channel (calibrated: Fit.StandardErrorsMatchTheMonteCarloScatter), so
  // 4 standard errors either side (a false alarm of 6e-5 per channel).
  Dataset unreversed = data;
  for (Step& s : unreversed.steps) s.angle_deg = -s.angle_deg;
  const TurntableFitResult plain =
      FitTurntable(unreversed, Known(sim.field.magnitude));
  ASSERT_TRUE(plain.summary.IsSolutionUsable()) << plain.summary.BriefReport();
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(fixed.offset(j), plain.offset(j),
                1e-6 * plain.uncertainty.offset_std(j));
    EXPECT_NEAR(fixed.offset(j), sim.sensor.offset(j),
                4 * fixed.uncertainty.offset_std(j));
  }
}

// The known-angle fit's per-step residuals are each step mean minus the
// fitted model's reading (eq 1 at the step's angle, the sweep's zero and
// drift), in raw units and Dataset::StepsOf order: recomputed here from the
// public result to rounding (1e-9 of F), and their RMS per sweep is
// points.residual_rms. With --reverse-angles on reversed data they are those
// of the unreversed fit (to the solver's 1e-6 of the 0.041 noise).
TEST(TurntableFit, StepResidualsAreTheStepsMinusTheFittedModel) {
  const SimulatorOptions sim = Experiment({45.0, 360.0}, MisalignedSensor());
  const Dataset data = Noisy(SimulateTurntable(sim), 0.041, 23);
  const TurntableFitResult r = FitTurntable(data, Known(sim.field.magnitude));
  ASSERT_TRUE(r.summary.IsSolutionUsable()) << r.summary.BriefReport();
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> w = r.sensor_matrix;
  for (Sweep k : kAllSweeps) {
    const int ki = SweepIndex(k);
    const std::vector<Step> steps = data.StepsOf(k);
    const std::vector<Eigen::Vector3d>& res = r.points.step_residuals[ki];
    ASSERT_EQ(res.size(), steps.size());
    double lo = steps.front().angle_deg, hi = lo, sum = 0.0;
    for (const Step& s : steps) {
      lo = std::min(lo, s.angle_deg);
      hi = std::max(hi, s.angle_deg);
    }
    const Eigen::Vector3d drift = r.drift_per_turn.col(ki);
    for (std::size_t i = 0; i < steps.size(); ++i) {
      const Eigen::Vector3d b = TurntableReading<double>(
          ki, w.data(), r.offset.data(), r.field_magnitude,
          r.field_elevation_deg * kDegToRad,
          (steps[i].angle_deg + r.angle_zero_deg(ki)) * kDegToRad, drift.data(),
          (steps[i].angle_deg - 0.5 * (lo + hi)) / 360.0);
      EXPECT_TRUE(
          EigenNear(res[i], steps[i].mean - b, 1e-9 * sim.field.magnitude))
          << i;
      sum += res[i].squaredNorm();
    }
    EXPECT_NEAR(std::sqrt(sum / (3.0 * static_cast<double>(steps.size()))),
                r.points.residual_rms(ki), 1e-12 * r.points.residual_rms(ki));
  }

  Dataset reversed = data;
  for (Step& s : reversed.steps) s.angle_deg = -s.angle_deg;
  TurntableFitOptions o = Known(sim.field.magnitude);
  o.reverse_angles = true;
  const TurntableFitResult fixed = FitTurntable(reversed, o);
  ASSERT_TRUE(fixed.summary.IsSolutionUsable()) << fixed.summary.BriefReport();
  for (int ki = 0; ki < 3; ++ki) {
    ASSERT_EQ(fixed.points.step_residuals[ki].size(),
              r.points.step_residuals[ki].size());
    for (std::size_t i = 0; i < r.points.step_residuals[ki].size(); ++i) {
      EXPECT_TRUE(EigenNear(fixed.points.step_residuals[ki][i],
                            r.points.step_residuals[ki][i], 1e-6 * 0.041));
    }
  }
}

TEST(TurntableFit, SweepMountedUpsideDownIsNamed) {
  // Sweep y with the sensor turned 180 deg about its x axis on the fixture
  // (axis y against the turntable axis): B' = R_x(pi) B. Since
  // R_x(pi) R_y(-a) = R_y(a) R_x(pi), that is sweep y turned the other way,
  // with the axial field reversed too (absorbed by the sign of column y of
  // W in the reversed fit), whatever the axis direction.
  for (double azimuth_deg : {90.0, 45.0}) {
    const SimulatorOptions sim =
        Experiment({azimuth_deg, 360.0}, MisalignedSensor());
    Dataset data = Noisy(SimulateTurntable(sim), 0.041, 12);
    const Eigen::Matrix3d flip = Eigen::Vector3d(1, -1, -1).asDiagonal();
    for (Step& s : data.steps) {
      if (s.sweep != Sweep::kY) continue;
      const Eigen::Vector3d b = FieldInSensor(
          sim.field, Sweep::kY, s.angle_deg + sim.angle_zero_deg[1]);
      s.mean += sim.sensor.w * (flip * b - b);
    }
    const TurntableFitResult r = FitTurntable(data, Known(sim.field.magnitude));
    EXPECT_EQ(r.summary.status, TurntableFitStatus::kAnglesReversed)
        << azimuth_deg;
    EXPECT_NE(r.summary.message.find("wrong mount or reversed angles?"),
              std::string::npos);
    EXPECT_NE(r.summary.message.find("sweep y turned the other way"),
              std::string::npos)
        << r.summary.message;
    EXPECT_NE(r.summary.message.find("fitted to sweeps x and z"),
              std::string::npos)
        << r.summary.message;
  }
}

TEST(TurntableFit, WrongFaceMountedIsNamed) {
  // Sweep y recorded with the z axis along the turntable axis.
  const SimulatorOptions sim = Experiment({45.0, 360.0}, MisalignedSensor());
  Dataset data = Noisy(SimulateTurntable(sim), 0.041, 13);
  for (Step& s : data.steps) {
    if (s.sweep != Sweep::kY) continue;
    s.mean +=
        sim.sensor.w * (FieldInSensor(sim.field, Sweep::kZ, s.angle_deg) -
                        FieldInSensor(sim.field, Sweep::kY,
                                      s.angle_deg + sim.angle_zero_deg[1]));
  }
  const TurntableFitResult r = FitTurntable(data, Known(sim.field.magnitude));
  EXPECT_FALSE(r.summary.IsSolutionUsable());
  EXPECT_NE(r.summary.message.find("wrong mount or reversed angles?"),
            std::string::npos)
      << r.summary.message;
  // The least-squares misfit is spread over all sweeps; leaving each out
  // names the one without which the others fit.
  EXPECT_NE(r.summary.message.find("sweep y residual RMS"), std::string::npos)
      << r.summary.message;
  EXPECT_NE(r.summary.message.find("fitted to sweeps x and z"),
            std::string::npos)
      << r.summary.message;
}

TEST(TurntableFit, TooFewSweepsIsAStatus) {
  SimulatorOptions sim = Experiment({90.0, 360.0}, MisalignedSensor());
  sim.sweeps = "z";
  const TurntableFitResult r = FitTurntable(SimulateTurntable(sim));
  EXPECT_EQ(r.summary.status, TurntableFitStatus::kTooFewSweeps);
  EXPECT_FALSE(r.summary.message.empty());
  EXPECT_THROW(FitTurntable(SimulateFreeRotation(SensorModel(), 48.0, 50, 1)),
               std::invalid_argument);
}

// --- Noisy accuracy against the known-angle Cramer-Rao bound ----------------

// docs/MATH.md section 5: I = sum_i J_i^T Sigma^-1 J_i, J_i the Jacobian of the
// predicted step reading, at the truth, in a gauged chart. The chart here is
// the simulator's own (W, o, inclination, azimuth, zero_y, zero_z; zero_x
// fixed removes the azimuth-zero degeneracy), differentiated numerically
// through FieldInSensor: independent of the fit's model code. The offset is
// gauge-free, so its bound does not depend on the chart.
struct Bound {
  Eigen::Vector3d offset;
  Eigen::Vector3d misalignment_deg;
};
Bound KnownAngleBound(const SimulatorOptions& sim, const Dataset& clean,
                      double sigma_step) {
  constexpr int kN = 16;
  using Vec = Eigen::Matrix<double, kN, 1>;
  auto predict = [&](const Vec& th, const Step& s) {
    Eigen::Matrix3d w =
        Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
            th.data());
    FieldModel f = sim.field;
    f.inclination_deg = th(12);
    f.axis_azimuth_deg = th(13);
    const int k = SweepIndex(s.sweep);
    const double zero = k == 0 ? sim.angle_zero_deg[0] : th(13 + k);
    return Eigen::Vector3d(w * FieldInSensor(f, s.sweep, s.angle_deg + zero) +
                           th.segment<3>(9));
  };
  Vec truth;
  Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(truth.data()) =
      sim.sensor.w;
  truth.segment<3>(9) = sim.sensor.offset;
  truth(12) = sim.field.inclination_deg;
  truth(13) = sim.field.axis_azimuth_deg;
  truth(14) = sim.angle_zero_deg[1];
  truth(15) = sim.angle_zero_deg[2];
  Eigen::Matrix<double, kN, kN> info = Eigen::Matrix<double, kN, kN>::Zero();
  for (const Step& s : clean.steps) {
    Eigen::Matrix<double, 3, kN> j;
    for (int i = 0; i < kN; ++i) {
      const double h = 1e-5 * std::max(1.0, std::abs(truth(i)));
      Vec plus = truth, minus = truth;
      plus(i) += h;
      minus(i) -= h;
      j.col(i) = (predict(plus, s) - predict(minus, s)) / (2 * h);
    }
    info += j.transpose() * j / (sigma_step * sigma_step);
  }
  const Eigen::Matrix<double, kN, kN> cov = info.inverse();
  Bound b;
  b.offset = cov.diagonal().segment<3>(9).cwiseSqrt();
  // W is a parameter of every chart, so its marginal covariance is gauge-
  // free too; the misalignment's follows by the delta method.
  Eigen::Matrix<double, 3, 9> jm;
  for (int i = 0; i < 9; ++i) {
    const double h = 1e-6;
    Eigen::Matrix3d plus = sim.sensor.w, minus = sim.sensor.w;
    plus(i / 3, i % 3) += h;
    minus(i / 3, i % 3) -= h;
    jm.col(i) = (RotationVectorDeg(MisalignmentRotation(plus.inverse())) -
                 RotationVectorDeg(MisalignmentRotation(minus.inverse()))) /
                (2 * h);
  }
  b.misalignment_deg =
      (jm * cov.topLeftCorner<9, 9>() * jm.transpose()).diagonal().cwiseSqrt();
  return b;
}

TEST(TurntableFit, OffsetRmseReachesTheKnownAngleBound) {
  // The seed design (docs/MATH.md section 5): 3 sweeps x 360 steps, axis east-
  // west, MicroMag noise, 41 nT per step.
  constexpr double kSigmaStep = 0.041;
  constexpr int kTrials = 150;
  SimulatorOptions sim = Experiment({90.0, 360.0}, MisalignedSensor());
  sim.field.magnitude = 48.5;
  sim.field.inclination_deg = 64.0;
  const Dataset clean = SimulateTurntable(sim);
  const Bound bound = KnownAngleBound(sim, clean, kSigmaStep);
  // Rough scaling of docs/MATH.md section 5: sigma(o_j) ~ sigma_step / sqrt(3 N).
  EXPECT_NEAR(bound.offset.mean() / (kSigmaStep / std::sqrt(3.0 * 360.0)), 1.0,
              0.25);
  TurntableFitOptions o = Known(sim.field.magnitude);
  o.check_reversed = false;
  o.determinacy.compute_covariance = false;
  const Eigen::Vector3d misalignment_deg =
      RotationVectorDeg(MisalignedRotation());
  Eigen::Vector3d sq = Eigen::Vector3d::Zero(),
                  sq_mis = Eigen::Vector3d::Zero();
  for (int t = 0; t < kTrials; ++t) {
    const TurntableFitResult r =
        FitTurntable(Noisy(clean, kSigmaStep, 1000 + t), o);
    ASSERT_TRUE(r.summary.IsSolutionUsable()) << r.summary.BriefReport();
    sq += (r.offset - sim.sensor.offset).cwiseAbs2();
    sq_mis += (r.misalignment_deg - misalignment_deg).cwiseAbs2();
  }
  // Pooled over the three channels, RMSE / bound has a relative standard
  // error of about 1 / sqrt(2 * 3 * kTrials) = 3.3 % for an efficient
  // estimator: 1.2x is the limit, 0.85x (4.5 standard errors below
  // 1) catches a bound or an estimator that is wrong the other way.
  const double ratio =
      std::sqrt((sq / kTrials).cwiseQuotient(bound.offset.cwiseAbs2()).mean());
  EXPECT_LT(ratio, 1.2) << "bound " << bound.offset.transpose();
  EXPECT_GT(ratio, 0.85) << "bound " << bound.offset.transpose();
  RecordProperty("offset_rmse_over_crlb", std::to_string(ratio));
  // The misalignment, same statistics.
  const double mis_ratio =
      std::sqrt((sq_mis / kTrials)
                    .cwiseQuotient(bound.misalignment_deg.cwiseAbs2())
                    .mean());
  EXPECT_LT(mis_ratio, 1.2) << "bound " << bound.misalignment_deg.transpose();
  EXPECT_GT(mis_ratio, 0.85) << "bound " << bound.misalignment_deg.transpose();
  RecordProperty("misalignment_rmse_over_crlb", std::to_string(mis_ratio));
}

TEST(TurntableFit, StandardErrorsMatchTheBound) {
  // Ceres's covariance at the noisy solution against the bound at the truth:
  // the same J^T Sigma^-1 J to first order in the noise (41 nT / 48 uT).
  constexpr double kSigmaStep = 0.041;
  SimulatorOptions sim = Experiment({0.0, 450.0}, MisalignedSensor());
  const Dataset clean = SimulateTurntable(sim);
  const Bound bound = KnownAngleBound(sim, clean, kSigmaStep);
  const TurntableFitResult r =
      FitTurntable(Noisy(clean, kSigmaStep, 77), Known(sim.field.magnitude));
  ASSERT_TRUE(r.summary.IsSolutionUsable()) << r.summary.BriefReport();
  ASSERT_TRUE(r.uncertainty.covariance_ok);
  EXPECT_TRUE(EigenNear(r.uncertainty.offset_std, bound.offset,
                        0.02 * bound.offset.maxCoeff()));
  EXPECT_TRUE(EigenNear(r.uncertainty.misalignment_std_deg,
                        bound.misalignment_deg,
                        0.02 * bound.misalignment_deg.maxCoeff()));
  // reduced chi2 = 1 +- sqrt(2 / dof), dof about 3 * 3 * 450.
  EXPECT_NEAR(r.summary.reduced_chi_square, 1.0, 5 * std::sqrt(2.0 / 4050));
}

TEST(TurntableFit, ReducedStepsHaveThePerStepMinimum) {
  // The reduced problem is the per-step problem (SweepReductionMatchesThe-
  // StepResiduals), so both solves end at one minimum: the parameters agree
  // to the solver's tolerance (1e-8, below 1e-5 of a standard error of the
  // offset, sigma_step / sqrt(N) = 0.041 / sqrt(360) = 2e-3), the standard
  // errors (the same information) to 1e-6 and the reduced chi-square (the
  // cost at the minimum, flat there) to 1e-10. Designs: the seed's 360 deg,
  // 450 deg with a drift per sweep, two sweeps, and per-step weights.
  struct Design {
    double sweep_deg;
    bool fit_drift;
    const char* sweeps;
    StepWeighting weighting;
  };
  const Design designs[] = {{360.0, false, "xyz", StepWeighting::kAuto},
                            {450.0, true, "xyz", StepWeighting::kAuto},
                            {360.0, false, "xy", StepWeighting::kAuto},
                            {90.0, false, "xyz", StepWeighting::kPerStep}};
  int seed = 300;
  for (const Design& design : designs) {
    SCOPED_TRACE(std::string(design.sweeps) + " " +
                 std::to_string(design.sweep_deg));
    SimulatorOptions sim = Experiment({45.0, design.sweep_deg}, MisalignedSensor());
    sim.sweeps = design.sweeps;
    Dataset data = Noisy(SimulateTurntable(sim), 0.041, ++seed);
    if (design.weighting == StepWeighting::kPerStep) {
      // Standard errors that change from step to step (and are used).
      for (std::size_t i = 0; i < data.steps.size(); ++i) {
        data.steps[i].stddev *= 1.0 + 0.4 * std::sin(0.37 * static_cast<double>(i));
      }
    }
    TurntableFitOptions o = Known(sim.field.magnitude);
    o.fit_drift = design.fit_drift;
    o.step_weighting = design.weighting;
    o.reduce_steps = true;
    const TurntableFitResult a = FitTurntable(data, o);
    o.reduce_steps = false;
    const TurntableFitResult b = FitTurntable(data, o);
    ASSERT_TRUE(a.summary.IsSolutionUsable()) << a.summary.BriefReport();
    ASSERT_TRUE(b.summary.IsSolutionUsable()) << b.summary.BriefReport();
    EXPECT_EQ(a.summary.residual_count, b.summary.residual_count);
    EXPECT_TRUE(EigenNear(a.sensor_matrix, b.sensor_matrix, 1e-8));
    EXPECT_TRUE(EigenNear(a.offset, b.offset, 1e-8));
    EXPECT_TRUE(EigenNear(a.misalignment_deg, b.misalignment_deg, 1e-6));
    ASSERT_TRUE(a.uncertainty.covariance_ok);
    ASSERT_TRUE(b.uncertainty.covariance_ok);
    EXPECT_TRUE(EigenNear(a.uncertainty.offset_std, b.uncertainty.offset_std,
                          1e-6 * b.uncertainty.offset_std.maxCoeff()));
    EXPECT_TRUE(EigenNear(a.uncertainty.sensitivity_std,
                          b.uncertainty.sensitivity_std,
                          1e-6 * b.uncertainty.sensitivity_std.maxCoeff()));
    EXPECT_NEAR(a.summary.reduced_chi_square, b.summary.reduced_chi_square,
                1e-10 * b.summary.reduced_chi_square);
  }
}

}  // namespace
}  // namespace magcal
