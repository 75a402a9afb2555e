// The norm fit's smaller models (magcal/fit.h FitModel): each recovers its
// own truth, and the fallback picks the largest model the data determine on
// one-sided and nearly planar coverage, with the reason, and leaves a fit of
// full coverage as it was.
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cli/calibrate.h"
#include "fit_test_util.h"
#include "magcal/csv.h"
#include "magcal/fit.h"
#include "magcal/pipeline.h"
#include "magcal/simulator.h"
#include "test_util.h"

namespace magcal {
namespace {

using ::testing::HasSubstr;
using testing::EigenNear;

constexpr double kField = 48.5;
const Eigen::Vector3d kOffset(12.0, -7.5, 4.2);

SensorModel Sensor(const Eigen::Matrix3d& w, double sigma) {
  SensorModel s;
  s.w = w;
  s.offset = kOffset;
  s.noise.setConstant(sigma);
  return s;
}

// Free rotation by the library's simulator, the samples whose true field
// direction u = W^-1 (b - o) / |.| passes `keep`.
Dataset Coverage(const SensorModel& s, int count, std::uint64_t seed,
                 const std::function<bool(const Eigen::Vector3d&)>& keep) {
  const Dataset all = SimulateFreeRotation(s, kField, count, seed);
  Dataset d = all;
  d.samples.clear();
  const Eigen::Matrix3d m = s.w.inverse();
  for (const Sample& x : all.samples) {
    if (keep((m * (x.b - s.offset)).normalized())) d.samples.push_back(x);
  }
  return d;
}

// The true field directions of the samples (for the bounds below).
std::vector<Eigen::Vector3d> Directions(const Dataset& d, const SensorModel& s) {
  std::vector<Eigen::Vector3d> u;
  for (const Sample& x : d.samples) u.push_back((s.w.inverse() * (x.b - s.offset)).normalized());
  return u;
}

// The standard errors of a sphere fit in raw units (offset o, radius R) with
// per-channel noise sigma, from its Fisher information: the residual
// |b_i - o| - R has the gradient a_i = -(u_i, 1) and the noise sigma along
// the normal, so Cov(o, R) = sigma^2 (sum_i a_i a_i^T)^-1. (On a cap of
// half-angle theta about z with uniform density this is, for o_z,
// sigma / sqrt(N (E[u_z^2] - E[u_z]^2)), E[u_z] = (1 + c) / 2,
// E[u_z^2] = (1 + c + c^2) / 3, c = cos theta: 6.93 sigma / sqrt(N) at c = 0.5.)
// With `radius` false the radius is held (offset only): (sum_i u_i u_i^T)^-1.
Eigen::VectorXd SphereStd(const std::vector<Eigen::Vector3d>& u, double sigma, bool radius) {
  const int k = radius ? 4 : 3;
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(k, k);
  for (const Eigen::Vector3d& d : u) {
    Eigen::VectorXd a(k);
    a.head<3>() = d;
    if (radius) a(3) = 1.0;
    h += a * a.transpose();
  }
  const Eigen::MatrixXd cov = sigma * sigma * h.inverse();
  return cov.diagonal().cwiseSqrt();
}

// Offset and (with `radius`) radius within 5 standard errors of SphereStd.
// The second-order bias of the geometric fit on a cap adds about one standard
// error at these N and sigma (bias_ratio below 0.5).
void ExpectSphereNear(const FitResult& r, const SensorModel& s, const Dataset& d, double sigma,
                      bool radius) {
  const Eigen::VectorXd sd = SphereStd(Directions(d, s), sigma, radius);
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(r.calibration.offset(j), s.offset(j), 5.0 * sd(j)) << "offset " << j;
  }
  if (radius) {
    // M = s I: the radius in raw units is F / s; the truth's is |W B| = w F.
    const double fitted = r.field_magnitude / r.calibration.matrix(0, 0);
    EXPECT_NEAR(fitted, s.w(0, 0) * kField, 5.0 * sd(3)) << "radius";
  }
  EXPECT_TRUE(r.uncertainty.covariance_ok);
  EXPECT_GT(r.uncertainty.offset_std.minCoeff(), 0.0);
}

TEST(FitModel, NamesRoundTripAndOffsetOnlyNeedsTheField) {
  for (FitModel m : {FitModel::kFull, FitModel::kDiagonal, FitModel::kSphere,
                     FitModel::kOffsetOnly}) {
    FitModel back = FitModel::kFull;
    ASSERT_TRUE(FitModelFromString(ToString(m), &back)) << ToString(m);
    EXPECT_EQ(back, m);
  }
  EXPECT_STREQ(ToString(FitModel::kOffsetOnly), "offset_only");
  FitModel unchanged = FitModel::kSphere;
  EXPECT_FALSE(FitModelFromString("eye", &unchanged));
  EXPECT_EQ(unchanged, FitModel::kSphere);
  FitOptions o;
  EXPECT_EQ(o.model, FitModel::kFull);
  EXPECT_TRUE(o.fallback);
  o.model = FitModel::kOffsetOnly;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("field_magnitude"));
  o.field_magnitude = kField;
  EXPECT_TRUE(o.IsValid(&why));
}

// Noise-free data of each model's own truth: that model recovers it to
// round-off, holding what it holds exactly.
TEST(FitModel, EachModelRecoversItsOwnTruthWithoutNoise) {
  struct Case {
    FitModel model;
    Eigen::Matrix3d w;
  };
  const std::vector<Case> cases = {
      {FitModel::kDiagonal, Eigen::Vector3d(1.12, 0.93, 1.05).asDiagonal()},
      {FitModel::kSphere, Eigen::Matrix3d::Identity() * 1.07},
      {FitModel::kOffsetOnly, Eigen::Matrix3d::Identity()}};
  for (const Case& c : cases) {
    for (Gauge gauge : {Gauge::kUpperTriangular, Gauge::kSymmetric}) {
      const SensorModel s = Sensor(c.w, 0.0);
      FitOptions o;
      o.model = c.model;
      o.gauge = gauge;
      o.field_magnitude = kField;
      const FitResult r = FitCalibration(SimulateFreeRotation(s, kField, 300, 5), o);
      const std::string what = std::string(ToString(c.model)) + " " + ToString(gauge);
      ASSERT_TRUE(r.IsSolutionUsable()) << what << ": " << r.summary.message;
      EXPECT_EQ(r.model, c.model) << what;
      EXPECT_TRUE(r.model_reason.empty()) << what;
      EXPECT_TRUE(EigenNear(r.calibration.matrix, s.w.inverse(), 1e-9)) << what;
      EXPECT_TRUE(EigenNear(r.calibration.offset, s.offset, 1e-9)) << what;
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
          if (i != j) EXPECT_EQ(r.calibration.matrix(i, j), 0.0) << what;
        }
      }
    }
  }
}

// Noise-free data of a sensor with cross-axis terms: the full model (the
// default, no fallback needed) recovers M^T M, which the gauge leaves
// unchanged, and the offset to round-off, in either gauge.
TEST(FitModel, FullModelRecoversItsOwnTruthWithoutNoise) {
  const SensorModel s = Sensor(testing::HardSensor().w, 0.0);
  const Eigen::Matrix3d mtm = s.w.inverse().transpose() * s.w.inverse();
  for (Gauge gauge : {Gauge::kUpperTriangular, Gauge::kSymmetric}) {
    FitOptions o;
    o.gauge = gauge;
    o.field_magnitude = kField;
    const FitResult r = FitCalibration(SimulateFreeRotation(s, kField, 300, 5), o);
    ASSERT_TRUE(r.IsSolutionUsable()) << ToString(gauge) << ": " << r.summary.message;
    EXPECT_EQ(r.model, FitModel::kFull);
    EXPECT_TRUE(r.model_reason.empty());
    const Eigen::Matrix3d m = r.calibration.matrix;
    EXPECT_TRUE(EigenNear(m.transpose() * m, mtm, 1e-9)) << ToString(gauge);
    EXPECT_TRUE(EigenNear(r.calibration.offset, s.offset, 1e-9)) << ToString(gauge);
    EXPECT_TRUE(r.uncertainty.nonorthogonality_std_rad.allFinite());
  }
}

// Full coverage: the fallback is never consulted and the result is the one
// without it, to the bit.
TEST(FitModel, FullCoverageKeepsTheFullModelBitForBit) {
  SensorModel s = testing::HardSensor();
  s.noise.setConstant(0.3);
  const Dataset d = SimulateFreeRotation(s, kField, 500, 11);
  FitOptions with;
  with.field_magnitude = kField;
  FitOptions without = with;
  without.fallback = false;
  const FitResult a = FitCalibration(d, with);
  const FitResult b = FitCalibration(d, without);
  ASSERT_TRUE(a.IsSolutionUsable()) << a.summary.message;
  EXPECT_EQ(a.model, FitModel::kFull);
  EXPECT_TRUE(a.model_reason.empty());
  EXPECT_EQ(std::memcmp(a.calibration.matrix.data(), b.calibration.matrix.data(),
                        9 * sizeof(double)),
            0);
  EXPECT_EQ(std::memcmp(a.calibration.offset.data(), b.calibration.offset.data(),
                        3 * sizeof(double)),
            0);
  EXPECT_EQ(a.summary.iterations, b.summary.iterations);
  EXPECT_EQ(a.uncertainty.offset_std, b.uncertainty.offset_std);
}

// Two turntable sweeps (about x and y, the field across the axis) trace two
// great circles, in the y-z and z-x planes: x y is zero on both, so nothing
// sees (M^T M)_01 and the full model's information is singular, while the
// diagonal model's is not. Noise-free, the fallback recovers the diagonal
// truth to round-off.
TEST(FitModel, TwoSweepsFallBackToTheDiagonalModel) {
  SimulatorOptions so;
  so.sensor = Sensor(Eigen::Vector3d(1.12, 0.93, 1.05).asDiagonal(), 0.0);
  so.sweeps = "xy";
  so.step_deg = 5.0;
  so.samples_per_step = 1;
  const Dataset d = SimulateTurntable(so);
  FitOptions o;
  o.field_magnitude = kField;
  const FitResult r = FitCalibration(d, o);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.message;
  EXPECT_EQ(r.model, FitModel::kDiagonal);
  EXPECT_THAT(r.model_reason, HasSubstr("Full model: the data do not determine"));
  EXPECT_THAT(r.model_reason, HasSubstr("M(0,1)"));
  EXPECT_TRUE(EigenNear(r.calibration.matrix, so.sensor.w.inverse(), 1e-9));
  EXPECT_TRUE(EigenNear(r.calibration.offset, so.sensor.offset, 1e-9));
  bool warned = false;
  for (const std::string& w : magcal::testing::Messages(r.summary.warnings)) {
    warned = warned || w.find("fitted the diagonal model") != std::string::npos;
  }
  EXPECT_TRUE(warned);
  EXPECT_THAT(magcal::testing::Codes(r.summary.warnings),
              ::testing::ElementsAre(WarningCode::kTwoSweeps,
                                     WarningCode::kModelFallback));
  o.fallback = false;
  const FitResult full = FitCalibration(d, o);
  EXPECT_EQ(full.summary.status, FitStatus::kUnobservable) << full.summary.message;
  EXPECT_EQ(full.model, FitModel::kFull);
}

// Tilt to one side only: field directions with z > 0.5 (a 60 deg cap), noise
// 0.6 per channel (1.2 % of F). The full and the diagonal model's least
// squares fall towards a flatter quadric with the offset running off; the
// sphere model is determined, and right within its standard errors.
TEST(FitModel, OneSidedCapFallsBackToTheSphere) {
  const double sigma = 0.6;
  const SensorModel s = Sensor(Eigen::Matrix3d::Identity() * 1.07, sigma);
  const Dataset d = Coverage(s, 4000, 17, [](const Eigen::Vector3d& u) { return u.z() > 0.5; });
  ASSERT_GT(d.samples.size(), 900u);
  const FitResult r = FitCalibration(d, FitOptions());
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.message << " / " << r.model_reason;
  EXPECT_EQ(r.model, FitModel::kSphere) << r.model_reason;
  EXPECT_THAT(r.model_reason, HasSubstr("Full model:"));
  EXPECT_THAT(r.model_reason, HasSubstr("Diagonal model:"));
  EXPECT_LE(r.summary.iterations, FitOptions().iteration_budget);
  ExpectSphereNear(r, s, d, sigma, true);

  FitOptions none;
  none.fallback = false;
  EXPECT_FALSE(FitCalibration(d, none).IsSolutionUsable());
}

// The held-misfit test (docs/MATH.md section 5.7) where the sphere model is
// right: on the 60 deg cap of OneSidedCapFallsBackToTheSphere, over 60
// seeds, chi^2 has 5 degrees of freedom and its mean is 5 within 4 of its
// standard errors, sqrt(2 * 5 / 60) = 0.41; at the 0.999 quantile the fit
// is refused in 0.06 of 60 trials on average, so at most one is allowed.
TEST(FitModel, HeldMisfitIsChiSquareWhereTheSphereIsRight) {
  const double sigma = 0.6;
  const SensorModel s = Sensor(Eigen::Matrix3d::Identity() * 1.07, sigma);
  double sum = 0.0;
  int trials = 0, refused = 0;
  for (std::uint64_t seed = 1; seed <= 60; ++seed) {
    const Dataset d = Coverage(
        s, 2000, seed, [](const Eigen::Vector3d& u) { return u.z() > 0.5; });
    const FitResult r = FitCalibration(d, FitOptions());
    if (r.model != FitModel::kSphere) continue;  // the fallback's choice
    ASSERT_EQ(r.design.held_misfit_dof, 5) << r.model_reason;
    ++trials;
    sum += r.design.held_misfit_chi2;
    refused += r.summary.status == FitStatus::kWeak;
  }
  ASSERT_GE(trials, 50);
  EXPECT_NEAR(sum / trials, 5.0, 4.0 * std::sqrt(10.0 / trials));
  EXPECT_LE(refused, 1);
}

// The same cap with a sensor that is not a sphere: sensitivities 1.09,
// 1.02 and 0.97 with cross-axis terms near 1 deg. The full and the diagonal
// model are still not determined, and the sphere model they fall back to
// leaves the residuals' dependence on direction that those differences
// make: the fit is weak, with the reason, where it used to give the sphere's
// offset, wrong by many of its standard errors.
TEST(FitModel, SphereFallbackThatTheDataContradictIsWeak) {
  const double sigma = 0.6;
  Eigen::Matrix3d w;
  w << 1.09, 0.017, -0.012, 0.0, 1.02, 0.021, 0.0, 0.0, 0.97;
  const SensorModel s = Sensor(w, sigma);
  const Dataset d = Coverage(
      s, 4000, 17, [](const Eigen::Vector3d& u) { return u.z() > 0.5; });
  const FitResult r = FitCalibration(d, FitOptions());
  EXPECT_EQ(r.model, FitModel::kSphere) << r.model_reason;
  EXPECT_EQ(r.summary.status, FitStatus::kWeak) << r.summary.message;
  EXPECT_FALSE(r.IsSolutionUsable());
  EXPECT_THAT(r.summary.message,
              HasSubstr("the sphere model does not fit the points"));
  EXPECT_THAT(r.summary.message, HasSubstr("spread the field over the sphere"));
  EXPECT_EQ(r.design.held_misfit_dof, 5);
  EXPECT_GT(r.design.held_misfit_chi2,
            22.458);  // far beyond: the 0.999 quantile of chi^2_5 is 20.5
  EXPECT_GT(r.design.held_misfit_fraction,
            r.design.held_misfit_stated_fraction);
  // What the test guards against: the sphere's offset is many of its own
  // standard errors off, even with what it holds sized by the misfit (the
  // misfit's size over the stated one) in them.
  EXPECT_NEAR(
      r.design.held_size_factor,
      r.design.held_misfit_fraction / r.design.held_misfit_stated_fraction,
      1e-12);
  EXPECT_GT(r.design.held_size_factor, 1.0);
  const Eigen::Vector3d z =
      (r.calibration.offset - s.offset).cwiseQuotient(r.uncertainty.offset_std);
  EXPECT_GT(z.cwiseAbs().maxCoeff(), 4.0) << z.transpose();
}

// Issue 28's hemisphere: 300 samples with the field's direction above the
// x-y plane, 3 uT of noise (6 % of F), a sensor 1-2 deg non-orthogonal with
// sensitivities 7 % apart. The full model is not determined there and the
// sphere it falls back to leaves a misfit of about 4 % of F, beyond the 1.6 %
// the stated 1 deg and 1 % could: sized by that, what the sphere holds moves
// the offset by more than its standard error, so the fit is weak. Over 30
// seeds no fit is accepted more than 4 of its own standard errors off
// (before the sizes followed the data: 9 of 30 were, and none was weak).
TEST(FitModel, HemisphereSphereFallbackIsSizedByItsMisfit) {
  Eigen::Matrix3d w;
  w << 1.0731, 0.0213, -0.0147, 0.0089, 0.9418, 0.0311, -0.0262, 0.0175, 1.1123;
  SensorModel s = Sensor(w, 3.0);
  s.offset << 13.7, -21.3, 7.45;
  int weak = 0;
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    Dataset d = Coverage(s, 700, seed, [](const Eigen::Vector3d& u) { return u.z() > 0.0; });
    d.samples.resize(std::min<std::size_t>(d.samples.size(), 300));
    const FitResult r = FitCalibration(d, FitOptions());
    if (r.summary.status == FitStatus::kWeak) ++weak;
    if (!r.IsSolutionUsable()) continue;
    const Eigen::Vector3d z = (r.calibration.offset - s.offset)
                                  .cwiseQuotient(r.uncertainty.offset_std);
    EXPECT_LE(z.cwiseAbs().maxCoeff(), 4.0)
        << "seed " << seed << " model " << ToString(r.model) << " z " << z.transpose();
  }
  EXPECT_GE(weak, 25);
}

// One plane and a little: directions within 1.1 deg of the x-y plane and a
// cluster within 18 deg of +z. The plane alone leaves the z offset to second
// order; the cluster fixes it only together with one scale.
TEST(FitModel, PlanePlusALittleFallsBackToTheSphere) {
  const double sigma = 0.6;
  const SensorModel s = Sensor(Eigen::Matrix3d::Identity() * 1.07, sigma);
  const Dataset d = Coverage(s, 20000, 7, [](const Eigen::Vector3d& u) {
    return std::abs(u.z()) < 0.02 || u.z() > 0.95;
  });
  const FitResult r = FitCalibration(d, FitOptions());
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.message << " / " << r.model_reason;
  EXPECT_EQ(r.model, FitModel::kSphere) << r.model_reason;
  ExpectSphereNear(r, s, d, sigma, true);
}

// A small cap (18 deg) with the field given and a sensor already in field
// units: one scale and the offset along the axis trade off, but with the
// radius F held the offset is determined. The fallback does not go there on
// its own (it would trust the sensor's scale): it says that the offset-only
// model may be determined, and fits it when asked.
TEST(FitModel, SmallCapWithTheFieldFitsTheOffsetOnlyWhenAsked) {
  const double sigma = 0.3;
  const SensorModel s = Sensor(Eigen::Matrix3d::Identity(), sigma);
  const Dataset d = Coverage(s, 20000, 7, [](const Eigen::Vector3d& u) { return u.z() > 0.95; });
  FitOptions o;
  o.field_magnitude = kField;
  const FitResult fallback = FitCalibration(d, o);
  EXPECT_FALSE(fallback.IsSolutionUsable());
  EXPECT_THAT(fallback.model_reason, HasSubstr("Sphere model:"));
  EXPECT_THAT(fallback.model_reason, HasSubstr("--model offset_only"));
  o.model = FitModel::kOffsetOnly;
  const FitResult r = FitCalibration(d, o);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.summary.message << " / " << r.model_reason;
  EXPECT_EQ(r.model, FitModel::kOffsetOnly) << r.model_reason;
  EXPECT_EQ(r.calibration.matrix, Eigen::Matrix3d::Identity());
  ExpectSphereNear(r, s, d, sigma, false);
  // Without the field there is no radius to hold: no offset-only model.
  const FitResult relative = FitCalibration(d, FitOptions());
  EXPECT_NE(relative.model, FitModel::kOffsetOnly);
}

// A thin band about one plane: no model is determined; the result is the
// full model's failure as without the fallback, and says why no smaller model
// was fitted.
TEST(FitModel, NoModelDeterminedKeepsTheFullModelsFailure) {
  const SensorModel s = Sensor(Eigen::Vector3d(1.12, 0.93, 1.05).asDiagonal(), 0.3);
  const Dataset d =
      Coverage(s, 20000, 7, [](const Eigen::Vector3d& u) { return std::abs(u.z()) < 0.05; });
  FitOptions without;
  without.fallback = false;
  const FitResult a = FitCalibration(d, FitOptions());
  const FitResult b = FitCalibration(d, without);
  ASSERT_FALSE(a.IsSolutionUsable());
  EXPECT_EQ(a.model, FitModel::kFull);
  EXPECT_EQ(a.summary.status, b.summary.status);
  EXPECT_EQ(a.summary.message, b.summary.message);
  EXPECT_EQ(a.calibration.offset, b.calibration.offset);
  EXPECT_THAT(a.model_reason, HasSubstr("No smaller model is determined either"));
  EXPECT_TRUE(b.model_reason.empty());
  EXPECT_LE(a.summary.iterations, without.iteration_budget);
}

// The pipeline and the JSON carry the model: the calibration's reason, a
// warning, fit.model and fit.model_reason; held angles have no standard
// error (null).
TEST(FitModel, PipelineAndJsonCarryTheModel) {
  const SensorModel s = Sensor(Eigen::Matrix3d::Identity() * 1.07, 0.6);
  const Dataset d = Coverage(s, 4000, 17, [](const Eigen::Vector3d& u) { return u.z() > 0.5; });
  const cli::CalibrateOutput out = cli::RunCalibrate(d, CalibrateOptions());
  ASSERT_TRUE(out.results.calibration.has_value());
  EXPECT_THAT(out.results.calibration->reason, HasSubstr("sphere model"));
  bool warned = false;
  for (const std::string& w : magcal::testing::Messages(out.results.warnings)) {
    warned = warned || w.rfind("fit: the data do not determine the full model", 0) == 0;
  }
  EXPECT_TRUE(warned);
  EXPECT_THAT(magcal::testing::Codes(out.results.warnings),
              ::testing::Contains(WarningCode::kModelFallback));
  const nlohmann::json& f = out.json.at("fit");
  EXPECT_EQ(f.at("model"), "sphere");
  EXPECT_THAT(f.at("model_reason").get<std::string>(), HasSubstr("Full model:"));
  EXPECT_TRUE(f.at("nonorthogonality_std_deg").is_null());
  EXPECT_FALSE(f.at("sensitivity_std").is_null());

  SensorModel hard = testing::HardSensor();
  hard.noise.setConstant(0.3);
  const nlohmann::json full =
      cli::RunCalibrate(SimulateFreeRotation(hard, kField, 500, 11), CalibrateOptions())
          .json.at("fit");
  EXPECT_EQ(full.at("model"), "full");
  EXPECT_TRUE(full.at("model_reason").is_null());
  EXPECT_FALSE(full.at("nonorthogonality_std_deg").is_null());
}

// What the model holds has no standard error: NaN in FitResult, null in the
// JSON (fit and bias_correction) and "not estimated" in the text, never 0.
TEST(FitModel, HeldParametersHaveNoStandardError) {
  const SensorModel s = Sensor(Eigen::Matrix3d::Identity(), 0.3);
  const Dataset d = Coverage(s, 20000, 7, [](const Eigen::Vector3d& u) { return u.z() > 0.95; });
  CalibrateOptions options;
  options.field_magnitude = kField;
  options.fit.model = FitModel::kOffsetOnly;
  options.fit.bias_correction = BiasCorrection::kBootstrap;
  const cli::CalibrateOutput out = cli::RunCalibrate(d, options);
  ASSERT_TRUE(out.results.fit.has_value());
  const FitResult& r = *out.results.fit;
  ASSERT_EQ(r.model, FitModel::kOffsetOnly) << r.model_reason;
  ASSERT_TRUE(r.uncertainty.covariance_ok);
  EXPECT_TRUE(r.uncertainty.offset_std.allFinite());
  EXPECT_TRUE(r.uncertainty.sensitivity_std.array().isNaN().all());
  EXPECT_TRUE(r.uncertainty.nonorthogonality_std_rad.array().isNaN().all());
  EXPECT_TRUE(r.uncertainty.matrix_std.array().isNaN().all());
  const nlohmann::json& f = out.json.at("fit");
  EXPECT_EQ(f.at("model"), "offset_only");
  EXPECT_FALSE(f.at("offset_std").is_null());
  EXPECT_TRUE(f.at("sensitivity_std").is_null());
  EXPECT_TRUE(f.at("nonorthogonality_std_deg").is_null());
  ASSERT_TRUE(r.bias.corrected);
  const nlohmann::json& b = f.at("bias_correction");
  EXPECT_FALSE(b.at("offset_std").is_null());
  EXPECT_TRUE(b.at("sensitivity_std").is_null());
  EXPECT_TRUE(b.at("nonorthogonality_std_deg").is_null());
  EXPECT_THAT(out.report, HasSubstr("(held by the offset_only model: not estimated)"));
  EXPECT_THAT(out.report, HasSubstr("  model offset_only\n"));

  // The diagonal model holds the angles only (noise-free two sweeps, as in
  // TwoSweepsFallBackToTheDiagonalModel).
  SimulatorOptions so;
  so.sensor = Sensor(Eigen::Vector3d(1.12, 0.93, 1.05).asDiagonal(), 0.0);
  so.sweeps = "xy";
  so.step_deg = 5.0;
  so.samples_per_step = 1;
  options.fit.model = FitModel::kFull;
  const cli::CalibrateOutput two = cli::RunCalibrate(SimulateTurntable(so), options);
  ASSERT_TRUE(two.results.fit.has_value());
  EXPECT_EQ(two.results.fit->model, FitModel::kDiagonal) << two.results.fit->model_reason;
  EXPECT_FALSE(two.json.at("fit").at("sensitivity_std").is_null());
  EXPECT_TRUE(two.json.at("fit").at("nonorthogonality_std_deg").is_null());
  EXPECT_TRUE(std::isnan(two.results.fit->uncertainty.matrix_std(1)));
  EXPECT_TRUE(std::isfinite(two.results.fit->uncertainty.matrix_std(0)));
}

std::string SharedData(const std::string& name) {
  return testing::RealDataPath(name);
}

// x-io Fusion's hand-held recording (13,514 samples; tilt one-sided: the
// acceleration's z stays above 0.21 g). The full model's solve runs off (it
// used to stop after 100 iterations, no_convergence, with non-orthogonalities
// of 70-76 deg); now the pipeline says the coverage is one-sided and gives the
// model the data determine, the sphere, near the recording's |m| of 42.8 uT.
// The sphere's residuals then follow the field's direction far beyond what
// 1 % of sensitivity difference would leave (held_misfit, docs/MATH.md
// section 5.7): the data contradict it, and the fit is weak, no calibration.
TEST(FitModelRealData, FusionHandHeldFallsBackToTheSphere) {
  const std::string path = SharedData("fusion-xio/sensor_data.csv");
  if (!std::ifstream(path).good()) {
    GTEST_SKIP() << "shared data not found: " << path << " (MAGCAL_DATA_DIR)";
  }
  ReadOptions read;
  read.field_columns = {"Magnetometer X (uT)", "Magnetometer Y (uT)", "Magnetometer Z (uT)"};
  const Dataset data = ReadCsv(path, read);
  const cli::CalibrateOutput out = cli::RunCalibrate(data, CalibrateOptions());
  ASSERT_TRUE(out.results.fit.has_value());
  const FitResult& f = *out.results.fit;
  EXPECT_EQ(f.model, FitModel::kSphere) << f.model_reason;
  EXPECT_EQ(f.summary.status, FitStatus::kWeak) << f.summary.message;
  EXPECT_THAT(f.summary.message,
              HasSubstr("the sphere model does not fit the points"));
  EXPECT_EQ(f.design.held_misfit_dof, 5);
  EXPECT_GT(f.design.held_misfit_chi2,
            1000.0);  // measured 20,740; the 0.999 quantile is 20.5
  EXPECT_GT(f.design.held_misfit_fraction, 0.01);         // measured 2.7 %
  EXPECT_LT(f.design.held_misfit_stated_fraction, 0.01);  // measured 0.49 %
  EXPECT_FALSE(out.results.calibration.has_value());
  EXPECT_THAT(out.results.no_calibration_reason,
              HasSubstr("does not fit the points"));
  EXPECT_EQ(out.json.at("fit").at("held_misfit").at("dof"), 5);
  EXPECT_THAT(f.model_reason, HasSubstr("Full model:"));
  EXPECT_THAT(f.model_reason, HasSubstr("points on one side of the sphere"));
  EXPECT_LE(f.gauge_free.nonorthogonality_rad.cwiseAbs().maxCoeff(), 0.0);
  const double radius = 1.0 / f.calibration.matrix(0, 0);  // F = 1: raw units, uT
  EXPECT_GT(radius, 40.0);
  EXPECT_LT(radius, 46.0);
  bool fit_warning = false, coverage_warning = false;
  for (const std::string& w : magcal::testing::Messages(out.results.warnings)) {
    fit_warning = fit_warning || w.rfind("fit: the data do not determine the full model", 0) == 0;
    coverage_warning = coverage_warning || w.rfind("coverage: no samples with the field", 0) == 0;
  }
  EXPECT_TRUE(fit_warning);
  EXPECT_TRUE(coverage_warning);
  EXPECT_THAT(magcal::testing::Codes(out.results.warnings),
              ::testing::Contains(WarningCode::kModelFallback));
  EXPECT_THAT(magcal::testing::Codes(out.results.warnings),
              ::testing::Contains(WarningCode::kCoverageGap));
  EXPECT_TRUE(out.json.at("fit").at("nonorthogonality_std_deg").is_null());

  // Without the fallback: the full model's honest failure, no calibration
  // from the fit.
  CalibrateOptions full;
  full.fit.fallback = false;
  const CalibrateResults r = Calibrate(data, full);
  ASSERT_TRUE(r.fit.has_value());
  EXPECT_FALSE(r.fit->IsSolutionUsable());
  EXPECT_EQ(r.fit->model, FitModel::kFull);
}

// The command line: --model and --no-fallback reach the fit, and the JSON
// says which model was fitted.
TEST(FitModelRealData, CommandLineModelAndNoFallback) {
  const std::string path = SharedData("fusion-xio/sensor_data.csv");
  if (!std::ifstream(path).good()) {
    GTEST_SKIP() << "shared data not found: " << path << " (MAGCAL_DATA_DIR)";
  }
  const auto dir = testing::ScratchDir();
  const std::string common = "calibrate -q '" + path +
                             "' --columns 'Magnetometer X (uT),Magnetometer Y (uT),"
                             "Magnetometer Z (uT)' --bias-correction none --json '";
  // The sphere asked for: fitted, and weak (the data contradict it, as in
  // FusionHandHeldFallsBackToTheSphere): exit status 3, no calibration.
  const auto sphere = testing::RunMagcal(common + (dir / "s.json").string() + "' --model sphere");
  ASSERT_EQ(sphere.status, 3) << sphere.err;
  const nlohmann::json s = nlohmann::json::parse(testing::ReadText(dir / "s.json"));
  EXPECT_EQ(s.at("fit").at("model"), "sphere");
  EXPECT_TRUE(s.at("fit").at("model_reason").is_null());
  EXPECT_EQ(s.at("fit").at("failure"), "weak");
  const auto none = testing::RunMagcal(common + (dir / "n.json").string() + "' --no-fallback");
  const nlohmann::json n = nlohmann::json::parse(testing::ReadText(dir / "n.json"));
  EXPECT_EQ(n.at("fit").at("model"), "full");
  EXPECT_FALSE(n.at("fit").at("failure").is_null());
  const auto bad = testing::RunMagcal("calibrate -q '" + path + "' --model eye");
  EXPECT_EQ(bad.status, 2);
  // offset_only without the field it should give: a usage error, nothing written.
  const auto no_field = testing::RunMagcal(common + (dir / "o.json").string() +
                                           "' --model offset_only");
  EXPECT_EQ(no_field.status, 2) << no_field.err;
  EXPECT_NE(no_field.err.find("--field"), std::string::npos) << no_field.err;
  EXPECT_FALSE(std::ifstream(dir / "o.json").good());
}

}  // namespace
}  // namespace magcal
