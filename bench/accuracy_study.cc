// The accuracy study (issue 5): Monte Carlo of every estimator over the noise
// per sample, for several designs, next to the Cramer-Rao bound
// (include/magcal/crlb.h, MATH.md section 5).
//
//   magcal_accuracy_study [--out DIR] [--threads N] [--trials N]
//                         [--samples-per-step N] [--seed S] [--quick]
//                         [--no-plots]
//
// Writes DIR/accuracy_study.csv (every cell), DIR/accuracy_study.md (the
// tables), DIR/accuracy_summary.md (one line per scenario and estimator)
// and, when gnuplot is found, DIR/accuracy_<scenario>.png (RMSE against
// noise per estimator, log-log, with the bounds as lines; the .dat and .gp
// files beside redraw them with `gnuplot accuracy_<scenario>.gp` in DIR).
//
// Method, per cell (scenario x noise):
// - The design is fixed per scenario (turntable angles, or free-rotation
//   orientations drawn once with a fixed seed); every trial adds fresh
//   Gaussian noise with its own seed, so the results do not depend on the
//   number of threads, and all estimators see the same trials.
// - Step means are drawn directly: the mean of n samples with noise sigma is
//   Gaussian with sigma / sqrt(n) (Step::stddev is set to sigma, count to n).
//   Every estimator here uses step means only, so n samples per step at
//   sigma is the same experiment as 1 sample at sigma / sqrt(n). The CSV's
//   noise_step_ut is the noise of one observation: sigma / sqrt(n) for a
//   step, sigma for a free-rotation sample (the free scenario has n times
//   as many samples as the turntable has steps).
// - Errors of the gauge-free quantities (MATH.md section 1) against the
//   truth: offset (nT), sensitivity (ppm of the true s_j), relative
//   sensitivity s_j / mean(s) (ppm), non-orthogonality (urad); RMSE over
//   trials and the three axes; bias = RMS over axes of the mean error;
//   efficiency = RMSE / sqrt(CRLB), the bound's variances averaged over
//   the axes the same way, against the estimator's reference bound
//   (known-angle for estimators that use turntable data, norm-only for the
//   others).
// - Sensitivities of the closed forms: eqs 10-11 scale M so that the
//   calibrated field has magnitude A_min in raw units. Their M = diag(m) is
//   rescaled so that the mean of |M (b_i - o)|^2 over the data, less the
//   noise's share, equals the known F^2 (the norm-only fit with F known uses
//   the same information; see RescaleToField), and the relative
//   sensitivities, which need no scale, are reported beside.
// - Heading: the sensor level (z down), turned through 360 one-degree
//   headings in the scenario's field; noise-free readings from the true
//   sensor, calibrated with the estimate, heading = atan2(-B_y, B_x); RMS of
//   the error over the swing, then RMS over the trials (heading_rms_deg).
//   A norm-only estimator cannot see a rotation of M (MATH.md section 4): its
//   M is the truth's M_true = R U_true put in its gauge, U_true (upper
//   triangular: Cholesky; symmetric: polar factor), so its heading error
//   carries the gauge rotation R, about the sensor's misalignment to the
//   fixture, whatever the noise. heading_gauge_removed_deg is the same after
//   M -> R M with the true R: what is left once the mounting rotation is
//   calibrated separately (equal to heading_rms_deg for the estimators that
//   claim the full M: the closed forms and the known-angle fit).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "magcal/calibration.h"
#include "magcal/closed_form.h"
#include "magcal/crlb.h"
#include "magcal/simulator.h"
#include "magcal/sweep_data.h"
#include "magcal/ellipsoid_fit.h"
#include "magcal/fit.h"
#include "magcal/turntable_fit.h"
#include "internal/split_mix.h"

namespace magcal {
namespace {
constexpr double kDegToRad = M_PI / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---------------------------------------------------------------------------
// Scenarios

enum class BoundKind { kNormOnly, kKnownAngle };
const char* ToString(BoundKind b) {
  return b == BoundKind::kNormOnly ? "norm_only" : "known_angle";
}

struct Scenario {
  std::string name;
  std::string description;
  DataKind kind = DataKind::kTurntable;
  SensorModel sensor;  // noise set per cell
  FieldModel field;
  double sweep_deg = 360.0;
};

// Offsets of a few uT, scale factors that differ by several percent.
SensorModel OrthogonalSensor() {
  SensorModel s;
  s.w = Eigen::Vector3d(1.0731, 0.9418, 1.1123).asDiagonal();
  s.offset << 3.719, -1.284, 0.4517;
  return s;
}

// The same with about 1 deg of non-orthogonality and misalignment: rows of
// W tilted by 5-10 mrad (neither triangular nor symmetric).
SensorModel NonOrthogonalSensor() {
  SensorModel s = OrthogonalSensor();
  Eigen::Matrix3d n;
  n << 1.0, 0.0087, -0.0061,
       0.0094, 1.0, 0.0072,
       -0.0053, 0.0101, 1.0;
  s.w = s.w * n;
  return s;
}

std::vector<Scenario> AllScenarios() {
  std::vector<Scenario> v;
  auto add = [&](const char* name, const char* description, SensorModel sensor,
                 double azimuth_deg, double sweep_deg, DataKind kind) {
    Scenario s;
    s.name = name;
    s.description = description;
    s.sensor = sensor;
    s.field.axis_azimuth_deg = azimuth_deg;
    s.sweep_deg = sweep_deg;
    s.kind = kind;
    v.push_back(s);
  };
  add("seed", "3 x 360 deg, axis east-west, orthogonal sensor",
      OrthogonalSensor(), 90.0, 360.0, DataKind::kTurntable);
  add("sweep450", "3 x 450 deg (the paper's own sweeps), axis east-west, orthogonal sensor",
      OrthogonalSensor(), 90.0, 450.0, DataKind::kTurntable);
  add("nonorth1", "3 x 360 deg, axis east-west, ~1 deg non-orthogonality",
      NonOrthogonalSensor(), 90.0, 360.0, DataKind::kTurntable);
  add("axis45", "3 x 360 deg, axis 45 deg from north, ~1 deg non-orthogonality",
      NonOrthogonalSensor(), 45.0, 360.0, DataKind::kTurntable);
  add("axis_ns", "3 x 360 deg, axis north-south, ~1 deg non-orthogonality",
      NonOrthogonalSensor(), 0.0, 360.0, DataKind::kTurntable);
  add("free", "free rotation, uniformly random orientations, as many samples, ~1 deg non-orthogonality",
      NonOrthogonalSensor(), 90.0, 360.0, DataKind::kFreeRotation);
  return v;
}

// ---------------------------------------------------------------------------
// Estimators: one entry each in kEstimators.

struct StudyContext {
  double field_magnitude = 48.5;  // F, known to every estimator
};

struct EstimatorOutput {
  bool ok = false;
  Calibration calibration;
};

// The rotation of M an estimator cannot see and fixes by convention
// (MATH.md section 4): the norm-only estimators' gauge. kNone: the estimate
// claims the full M (the closed forms, in fixture axes; the known-angle fit).
enum class HeadingGauge { kNone, kUpperTriangular, kSymmetric };

struct Estimator {
  const char* name;
  bool (*applicable)(DataKind kind);
  BoundKind reference;             // the bound its efficiency is against
  bool estimates_nonorthogonality;  // false: assumes orthogonal axes
  HeadingGauge gauge;               // see HeadingGauge
  EstimatorOutput (*estimate)(const Dataset& data, const StudyContext& context);
};

bool TurntableOnly(DataKind kind) { return kind == DataKind::kTurntable; }
bool AnyData(DataKind) { return true; }

// Scales M so that the calibrated field has the known magnitude F on
// average, with the noise's share taken out: E|M (b_i - o)|^2 = F^2 +
// sum_j (M^T M)_jj se_ij^2, se_i the step's standard error
// (Step::StandardError(); zero for samples). Without the correction the
// scale would carry a bias of 3 sigma^2 / (2 F^2) (5700 ppm at 3 uT) that
// belongs to the rescaling, not to the estimator.
void RescaleToField(const Dataset& data, double field, Calibration* c) {
  const Eigen::Vector3d mtm = (c->matrix.transpose() * c->matrix).diagonal();
  double sum = 0.0, noise = 0.0;
  std::size_t n = 0;
  for (const Step& s : data.steps) {
    sum += c->Apply(s.mean).squaredNorm();
    noise += mtm.dot(s.StandardError().cwiseAbs2());
    ++n;
  }
  for (const Sample& s : data.samples) {
    if (!data.steps.empty()) break;
    sum += c->Apply(s.b).squaredNorm();
    ++n;
  }
  c->matrix *= field / std::sqrt((sum - noise) / static_cast<double>(n));
}

EstimatorOutput ClosedForm(const Dataset& data, ClosedFormMethod method,
                           const StudyContext& context) {
  const ClosedFormResult r = ComputeClosedForm(data, method);
  EstimatorOutput out;
  out.ok = r.ok();
  if (!out.ok) return out;
  out.calibration = r.calibration;
  RescaleToField(data, context.field_magnitude, &out.calibration);
  return out;
}

EstimatorOutput Literal(const Dataset& data, const StudyContext& context) {
  return ClosedForm(data, ClosedFormMethod::kLiteral, context);
}
EstimatorOutput SineFit(const Dataset& data, const StudyContext& context) {
  return ClosedForm(data, ClosedFormMethod::kSineFit, context);
}

// The estimators of magcal/ellipsoid_fit.h, fit.h and turntable_fit.h, all
// with F = context.field_magnitude given and no covariance (the study wants
// the estimate; the covariance would add one factorization to the time).
EstimatorOutput Ellipsoid(const Dataset& data, const StudyContext& context) {
  EllipsoidFitOptions options;
  options.field_magnitude = context.field_magnitude;
  options.gauge = Gauge::kUpperTriangular;
  const EllipsoidFitResult r = FitEllipsoid(data, options);
  return {r.ok(), r.calibration};
}
EstimatorOutput FitInGauge(const Dataset& data, const StudyContext& context,
                           Gauge gauge,
                           BiasCorrection correction = BiasCorrection::kNone) {
  FitOptions options;
  options.gauge = gauge;
  options.bias_correction = correction;
  options.field_magnitude = context.field_magnitude;
  options.compute_covariance = false;
  const FitResult r = FitCalibration(data, options);
  return {r.ok(), r.calibration};
}
EstimatorOutput FitTriangular(const Dataset& data, const StudyContext& context) {
  return FitInGauge(data, context, Gauge::kUpperTriangular);
}
EstimatorOutput FitSymmetric(const Dataset& data, const StudyContext& context) {
  return FitInGauge(data, context, Gauge::kSymmetric);
}
// The triangular fit with the bootstrap bias correction (32 replicates).
EstimatorOutput FitBootstrap(const Dataset& data, const StudyContext& context) {
  return FitInGauge(data, context, Gauge::kUpperTriangular, BiasCorrection::kBootstrap);
}
EstimatorOutput Turntable(const Dataset& data, const StudyContext& context) {
  TurntableFitOptions options;
  options.field_magnitude = context.field_magnitude;
  options.compute_covariance = false;
  options.check_reversed = false;  // the simulated angles are never reversed
  const TurntableFitResult r = FitTurntable(data, options);
  return {r.summary.IsSolutionUsable(), r.calibration};
}

const Estimator kEstimators[] = {
    {"literal", TurntableOnly, BoundKind::kKnownAngle, false, HeadingGauge::kNone, Literal},
    {"sine_fit", TurntableOnly, BoundKind::kKnownAngle, false, HeadingGauge::kNone, SineFit},
    {"ellipsoid", AnyData, BoundKind::kNormOnly, true, HeadingGauge::kUpperTriangular,
     Ellipsoid},
    {"fit_triangular", AnyData, BoundKind::kNormOnly, true,
     HeadingGauge::kUpperTriangular, FitTriangular},
    {"fit_symmetric", AnyData, BoundKind::kNormOnly, true, HeadingGauge::kSymmetric,
     FitSymmetric},
    {"fit_bootstrap", AnyData, BoundKind::kNormOnly, true,
     HeadingGauge::kUpperTriangular, FitBootstrap},
    {"turntable", TurntableOnly, BoundKind::kKnownAngle, true, HeadingGauge::kNone,
     Turntable},
};
constexpr int kNumEstimators = sizeof(kEstimators) / sizeof(kEstimators[0]);

// ---------------------------------------------------------------------------
// Trials

// The gauge-free errors of one estimate, in display units:
// 0-2 offset nT, 3-5 sensitivity ppm, 6-8 non-orthogonality urad,
// 9-11 relative sensitivity ppm.
using ErrorVector = Eigen::Matrix<double, 12, 1>;

struct TrialRecord {
  bool ok = false;
  ErrorVector error = ErrorVector::Zero();
  double heading_rms_deg = 0.0;
  double heading_gauge_removed_deg = 0.0;
  double time_us = 0.0;
};

using internal::SplitMix64;

// The level swing of the file comment: true headings and noise-free readings.
struct HeadingSwing {
  std::vector<Eigen::Vector3d> readings;
  std::vector<double> heading_rad;
};

HeadingSwing MakeSwing(const Scenario& s) {
  HeadingSwing swing;
  const double inc = s.field.inclination_deg * kDegToRad;
  // Field in north-east-down axes.
  const Eigen::Vector3d f_ned =
      s.field.magnitude * Eigen::Vector3d(std::cos(inc), 0.0, std::sin(inc));
  for (int i = 0; i < 360; ++i) {
    const double psi = i * kDegToRad;
    // Body axes turned by psi about down: B_body = Rz(-psi) f_ned.
    const Eigen::Vector3d b_body =
        Eigen::AngleAxisd(-psi, Eigen::Vector3d::UnitZ()) * f_ned;
    swing.readings.push_back(s.sensor.w * b_body + s.sensor.offset);
    swing.heading_rad.push_back(std::atan2(-b_body(1), b_body(0)));
  }
  return swing;
}

double HeadingRmsDeg(const HeadingSwing& swing, const Calibration& c) {
  double sum = 0.0;
  for (std::size_t i = 0; i < swing.readings.size(); ++i) {
    const Eigen::Vector3d b = c.Apply(swing.readings[i]);
    double e = std::atan2(-b(1), b(0)) - swing.heading_rad[i];
    e = std::remainder(e, 2.0 * M_PI);
    sum += e * e;
  }
  return std::sqrt(sum / static_cast<double>(swing.readings.size())) / kDegToRad;
}

// R with M_true = R ToGauge(M_true, gauge): the rotation a norm-only
// estimator in that gauge cannot see (identity for kNone).
Eigen::Matrix3d GaugeRotation(const Eigen::Matrix3d& m_true, HeadingGauge gauge) {
  if (gauge == HeadingGauge::kNone) return Eigen::Matrix3d::Identity();
  const Gauge g = gauge == HeadingGauge::kUpperTriangular ? Gauge::kUpperTriangular
                                                          : Gauge::kSymmetric;
  return m_true * ToGauge(m_true, g).inverse();
}

ErrorVector Errors(const Eigen::Matrix<double, kGaugeFreeSize, 1>& estimate,
                   const Eigen::Matrix<double, kGaugeFreeSize, 1>& truth) {
  ErrorVector e;
  for (int j = 0; j < 3; ++j) {
    e(j) = 1e3 * (estimate(kOffsetIndex + j) - truth(kOffsetIndex + j));
    e(3 + j) = 1e6 * (estimate(kSensitivityIndex + j) / truth(kSensitivityIndex + j) - 1.0);
    e(6 + j) = 1e6 * (estimate(kNonorthogonalityIndex + j) - truth(kNonorthogonalityIndex + j));
    e(9 + j) = 1e6 * (estimate(kRelativeSensitivityIndex + j) /
                          truth(kRelativeSensitivityIndex + j) -
                      1.0);
  }
  return e;
}

// The fixed design of a scenario: noise-free steps or samples.
Dataset CleanDesign(const Scenario& s, int samples_per_step) {
  if (s.kind == DataKind::kFreeRotation) {
    SensorModel clean = s.sensor;
    clean.noise.setZero();
    // As many samples as the turntable design has.
    const int count = 3 * static_cast<int>(std::lround(s.sweep_deg)) * samples_per_step;
    return SimulateFreeRotation(clean, s.field.magnitude, count, 0x5eed);
  }
  SimulatorOptions sim;
  sim.sensor = s.sensor;
  sim.sensor.noise.setZero();
  sim.field = s.field;
  sim.sweep_deg = s.sweep_deg;
  sim.samples_per_step = 1;
  Dataset d = SimulateTurntable(sim);
  for (Step& step : d.steps) step.count = samples_per_step;
  return d;
}

Dataset NoisyCopy(const Dataset& clean, double sigma_sample, int samples_per_step,
                  std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Dataset d = clean;
  const double sigma_step = sigma_sample / std::sqrt(static_cast<double>(samples_per_step));
  for (Step& s : d.steps) {
    for (int j = 0; j < 3; ++j) s.mean(j) += sigma_step * normal(rng);
    s.stddev = Eigen::Vector3d::Constant(sigma_sample);
  }
  for (Sample& s : d.samples) {
    for (int j = 0; j < 3; ++j) s.b(j) += sigma_sample * normal(rng);
  }
  return d;
}

// ---------------------------------------------------------------------------
// Cells

struct Bounds {
  bool ok = false;
  // Per-axis standard deviations in display units (as ErrorVector), for
  // noise 1 raw unit per observation; scaled by the noise.
  ErrorVector unit_stddev = ErrorVector::Constant(kNaN);
};

Bounds MakeBounds(const Scenario& s, const Dataset& design, BoundKind kind) {
  Bounds b;
  if (kind == BoundKind::kKnownAngle && s.kind != DataKind::kTurntable) return b;
  CramerRaoOptions options;
  options.observation_noise = Eigen::Vector3d::Ones();
  const CramerRaoBound bound = kind == BoundKind::kNormOnly
                                   ? NormOnlyBound(s.sensor, design, options)
                                   : KnownAngleBound(s.sensor, s.field, design, options);
  if (!bound.ok()) return b;
  const auto truth = GaugeFreeVector(s.sensor.w, s.sensor.offset);
  const Eigen::VectorXd sd = bound.covariance.diagonal().cwiseSqrt();
  for (int j = 0; j < 3; ++j) {
    b.unit_stddev(j) = 1e3 * sd(kOffsetIndex + j);
    b.unit_stddev(3 + j) = 1e6 * sd(kSensitivityIndex + j) / truth(kSensitivityIndex + j);
    b.unit_stddev(6 + j) = 1e6 * sd(kNonorthogonalityIndex + j);
    b.unit_stddev(9 + j) =
        1e6 * sd(kRelativeSensitivityIndex + j) / truth(kRelativeSensitivityIndex + j);
  }
  b.ok = true;
  return b;
}

// One row of the output: a quantity group's RMSE, bias, bound, efficiency.
struct Metric {
  double rmse = kNaN, bias = kNaN, crlb = kNaN, efficiency = kNaN;
};

struct CellResult {
  std::string scenario;
  std::string estimator;
  std::string reference;
  bool estimates_nonorthogonality = true;
  double noise_sample_ut = 0.0, noise_step_ut = 0.0;
  int trials = 0, failures = 0;
  Metric offset, sensitivity, relative_sensitivity, nonorthogonality;
  double heading_rms_deg = kNaN;
  double heading_gauge_removed_deg = kNaN;
  double time_us = kNaN;
};

// Quantity group g (0 offset, 1 sensitivity, 2 non-orthogonality, 3 relative
// sensitivity) over the successful trials.
Metric Summarize(const std::vector<TrialRecord>& records, int g,
                 const ErrorVector& bound_sd) {
  Metric m;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum2 = Eigen::Vector3d::Zero();
  int n = 0;
  for (const TrialRecord& r : records) {
    if (!r.ok) continue;
    sum += r.error.segment<3>(3 * g);
    sum2 += r.error.segment<3>(3 * g).cwiseAbs2();
    ++n;
  }
  if (n == 0) return m;
  m.rmse = std::sqrt(sum2.sum() / (3.0 * n));
  m.bias = std::sqrt((sum / n).squaredNorm() / 3.0);
  m.crlb = std::sqrt(bound_sd.segment<3>(3 * g).squaredNorm() / 3.0);
  m.efficiency = m.rmse / m.crlb;
  return m;
}

struct StudyOptions {
  std::string out_dir = "accuracy_study";
  int threads = 2;
  int trials = 200;  // --quick: 20 unless --trials is given
  bool trials_given = false;
  int samples_per_step = 1;
  std::uint64_t seed = 20240611;
  bool quick = false;
  bool plots = true;
  std::vector<double> noise_sample_ut;
  std::vector<std::string> scenarios;  // empty: all
  std::vector<std::string> estimators;  // empty: all
};

// Runs all trials of one cell and appends one row per applicable estimator
// plus the bound rows.
void RunCell(const Scenario& s, int scenario_index, const Dataset& design,
             const HeadingSwing& swing, const Bounds bounds[2], double noise,
             int noise_index, const StudyOptions& options,
             std::vector<CellResult>* results) {
  const StudyContext context{s.field.magnitude};
  const auto truth = GaugeFreeVector(s.sensor.w, s.sensor.offset);
  const Eigen::Matrix3d m_true = s.sensor.w.inverse();
  std::vector<int> active;
  for (int e = 0; e < kNumEstimators; ++e) {
    if (!kEstimators[e].applicable(s.kind)) continue;
    if (!options.estimators.empty() &&
        std::find(options.estimators.begin(), options.estimators.end(),
                  kEstimators[e].name) == options.estimators.end()) {
      continue;
    }
    active.push_back(e);
  }
  std::vector<std::vector<TrialRecord>> records(
      kNumEstimators, std::vector<TrialRecord>(static_cast<std::size_t>(options.trials)));
  std::atomic<int> next{0};
  auto worker = [&]() {
    for (int t = next++; t < options.trials; t = next++) {
      const std::uint64_t seed = SplitMix64(
          options.seed ^ (static_cast<std::uint64_t>(scenario_index) << 48) ^
          (static_cast<std::uint64_t>(noise_index) << 32) ^ static_cast<std::uint64_t>(t));
      const Dataset data = NoisyCopy(design, noise, options.samples_per_step, seed);
      for (int e : active) {
        TrialRecord& r = records[e][static_cast<std::size_t>(t)];
        const auto t0 = std::chrono::steady_clock::now();
        EstimatorOutput out;
        try {
          out = kEstimators[e].estimate(data, context);
        } catch (const std::exception&) {
          out.ok = false;  // counted as a failure of the estimator
        }
        const auto t1 = std::chrono::steady_clock::now();
        r.time_us = std::chrono::duration<double, std::micro>(t1 - t0).count();
        r.ok = out.ok && std::abs(out.calibration.matrix.determinant()) > 0.0;
        if (!r.ok) continue;
        const Eigen::Matrix3d w = out.calibration.SensorMatrix();
        r.error = Errors(GaugeFreeVector(w, out.calibration.offset), truth);
        r.heading_rms_deg = HeadingRmsDeg(swing, out.calibration);
        Calibration aligned = out.calibration;
        aligned.matrix = GaugeRotation(m_true, kEstimators[e].gauge) * aligned.matrix;
        r.heading_gauge_removed_deg = HeadingRmsDeg(swing, aligned);
        r.ok = r.error.allFinite();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < options.threads; ++i) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();

  // The noise of one observation: a step mean, or a free-rotation sample.
  const double noise_step =
      s.kind == DataKind::kFreeRotation
          ? noise
          : noise / std::sqrt(static_cast<double>(options.samples_per_step));
  for (int e : active) {
    const Estimator& est = kEstimators[e];
    CellResult c;
    c.scenario = s.name;
    c.estimator = est.name;
    c.reference = ToString(est.reference);
    c.estimates_nonorthogonality = est.estimates_nonorthogonality;
    c.noise_sample_ut = noise;
    c.noise_step_ut = noise_step;
    const ErrorVector bound_sd =
        bounds[est.reference == BoundKind::kNormOnly ? 0 : 1].unit_stddev * noise_step;
    double heading2 = 0.0, heading_removed2 = 0.0, time = 0.0;
    for (const TrialRecord& r : records[e]) {
      time += r.time_us;
      if (!r.ok) {
        ++c.failures;
        continue;
      }
      ++c.trials;
      heading2 += r.heading_rms_deg * r.heading_rms_deg;
      heading_removed2 += r.heading_gauge_removed_deg * r.heading_gauge_removed_deg;
    }
    c.offset = Summarize(records[e], 0, bound_sd);
    c.sensitivity = Summarize(records[e], 1, bound_sd);
    c.nonorthogonality = Summarize(records[e], 2, bound_sd);
    c.relative_sensitivity = Summarize(records[e], 3, bound_sd);
    if (c.trials > 0) {
      c.heading_rms_deg = std::sqrt(heading2 / c.trials);
      c.heading_gauge_removed_deg = std::sqrt(heading_removed2 / c.trials);
    }
    c.time_us = time / options.trials;
    results->push_back(c);
  }
  for (int k = 0; k < 2; ++k) {
    if (!bounds[k].ok) continue;
    CellResult c;
    c.scenario = s.name;
    c.estimator = k == 0 ? "bound_norm_only" : "bound_known_angle";
    c.reference = k == 0 ? "norm_only" : "known_angle";
    c.noise_sample_ut = noise;
    c.noise_step_ut = noise_step;
    const ErrorVector sd = bounds[k].unit_stddev * noise_step;
    auto bound_metric = [&](int g) {
      Metric m;
      m.rmse = m.crlb = std::sqrt(sd.segment<3>(3 * g).squaredNorm() / 3.0);
      m.efficiency = 1.0;
      return m;
    };
    c.offset = bound_metric(0);
    c.sensitivity = bound_metric(1);
    c.nonorthogonality = bound_metric(2);
    c.relative_sensitivity = bound_metric(3);
    results->push_back(c);
  }
}

// ---------------------------------------------------------------------------
// Output

std::string Num(double x, const char* format = "%.6g") {
  if (!std::isfinite(x)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof buf, format, x);
  return buf;
}

void WriteCsv(const std::string& path, const std::vector<CellResult>& rows,
              double field) {
  std::ofstream out(path);
  out << "scenario,estimator,reference_bound,noise_sample_ut,noise_step_ut,"
         "noise_step_pct_field,trials,failures";
  for (const char* q : {"offset_nt", "sensitivity_ppm", "relative_sensitivity_ppm",
                        "nonorthogonality_urad"}) {
    for (const char* m : {"rmse", "bias", "crlb", "efficiency"}) {
      out << ',' << q << '_' << m;
    }
  }
  out << ",heading_rms_deg,heading_gauge_removed_deg,time_us\n";
  for (const CellResult& c : rows) {
    out << c.scenario << ',' << c.estimator << ',' << c.reference << ','
        << Num(c.noise_sample_ut) << ',' << Num(c.noise_step_ut) << ','
        << Num(100.0 * c.noise_step_ut / field) << ',' << c.trials << ','
        << c.failures;
    for (const Metric* m : {&c.offset, &c.sensitivity, &c.relative_sensitivity,
                            &c.nonorthogonality}) {
      out << ',' << Num(m->rmse) << ',' << Num(m->bias) << ',' << Num(m->crlb)
          << ',' << Num(m->efficiency, "%.4f");
    }
    out << ',' << Num(c.heading_rms_deg) << ',' << Num(c.heading_gauge_removed_deg)
        << ',' << Num(c.time_us, "%.4g") << '\n';
  }
}

// "12.3 (1.05x)": RMSE and efficiency.
std::string WithEfficiency(const Metric& m, bool estimated = true) {
  if (!std::isfinite(m.rmse)) return "-";
  std::string s = Num(m.rmse, "%.3g");
  if (!estimated) return s + " (fixed 0)";
  if (std::isfinite(m.efficiency)) s += " (" + Num(m.efficiency, "%.2f") + "x)";
  return s;
}

void WriteMarkdown(const std::string& path, const std::vector<Scenario>& scenarios,
                   const std::vector<CellResult>& rows, const StudyOptions& options) {
  std::ofstream out(path);
  out << "# Accuracy study\n\n"
      << "Generated by `magcal_accuracy_study`: " << options.trials
      << " trials per cell, " << options.samples_per_step
      << " sample(s) per step, seed " << options.seed
      << (options.quick ? ", quick mode" : "") << ".\n\n"
      << "RMSE over trials and axes, with RMSE / sqrt(CRLB) against the "
         "estimator's reference bound in parentheses; `bound_*` rows give "
         "sqrt(CRLB). Offset in nT, sensitivity (scaled to the known field) "
         "and relative sensitivity in ppm, non-orthogonality in urad, heading "
         "error on a level 360 deg swing in deg, as calibrated and with the "
         "norm-only gauge rotation removed (\"gauge removed\"; the same for "
         "estimators without a gauge). \"fixed 0\": the estimator "
         "assumes orthogonal axes.\n";
  for (const Scenario& s : scenarios) {
    const GaugeFreeParameters g = GaugeFreeFromSensor(s.sensor.w, s.sensor.offset);
    out << "\n## " << s.name << "\n\n" << s.description
        << ". True non-orthogonality (xy, xz, yz): "
        << Num(g.nonorthogonality_rad(0) / kDegToRad, "%.3f") << ", "
        << Num(g.nonorthogonality_rad(1) / kDegToRad, "%.3f") << ", "
        << Num(g.nonorthogonality_rad(2) / kDegToRad, "%.3f") << " deg.\n\n"
        << "| estimator | noise/sample uT | offset nT | offset bias nT | "
           "sensitivity ppm | rel. sensitivity ppm | non-orth. urad | "
           "heading deg | heading deg, gauge removed | time us | failures |\n"
        << "|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const CellResult& c : rows) {
      if (c.scenario != s.name) continue;
      const bool bound = c.estimator.rfind("bound_", 0) == 0;
      out << "| " << c.estimator << " | " << Num(c.noise_sample_ut, "%.3g") << " | "
          << (bound ? Num(c.offset.rmse, "%.3g") : WithEfficiency(c.offset)) << " | "
          << (bound ? "" : Num(c.offset.bias, "%.3g")) << " | "
          << (bound ? Num(c.sensitivity.rmse, "%.3g") : WithEfficiency(c.sensitivity))
          << " | "
          << (bound ? Num(c.relative_sensitivity.rmse, "%.3g")
                    : WithEfficiency(c.relative_sensitivity))
          << " | "
          << (bound ? Num(c.nonorthogonality.rmse, "%.3g")
                    : WithEfficiency(c.nonorthogonality, c.estimates_nonorthogonality))
          << " | " << (bound ? "" : Num(c.heading_rms_deg, "%.3g")) << " | "
          << (bound ? "" : Num(c.heading_gauge_removed_deg, "%.3g")) << " | "
          << (bound ? "" : Num(c.time_us, "%.3g")) << " | "
          << (bound ? "" : std::to_string(c.failures)) << " |\n";
    }
  }
}

// The grid point nearest `noise` (log distance).
double Nearest(const std::vector<double>& grid, double noise) {
  double best = grid.front();
  for (double g : grid) {
    if (std::abs(std::log(g / noise)) < std::abs(std::log(best / noise))) best = g;
  }
  return best;
}

// One line per scenario and estimator at the paper's noise levels (0.042 and
// 0.406 uT per sample) and the largest: the table for bench/README.md.
void WriteSummary(const std::string& path, const std::vector<Scenario>& scenarios,
                  const std::vector<CellResult>& rows, const StudyOptions& options) {
  const double lo = Nearest(options.noise_sample_ut, 0.042);
  const double mid = Nearest(options.noise_sample_ut, 0.406);
  const double hi = options.noise_sample_ut.back();
  auto find = [&](const std::string& scenario, const std::string& estimator,
                  double noise) -> const CellResult* {
    for (const CellResult& c : rows) {
      if (c.scenario == scenario && c.estimator == estimator && c.noise_sample_ut == noise) {
        return &c;
      }
    }
    return nullptr;
  };
  std::ofstream out(path);
  out << "| scenario | estimator | offset nT @" << Num(lo, "%.3g") << " | offset nT @"
      << Num(mid, "%.3g") << " | offset nT @" << Num(hi, "%.3g") << " | sensitivity ppm @"
      << Num(mid, "%.3g") << " | sensitivity ppm @" << Num(hi, "%.3g")
      << " | non-orth. urad @" << Num(mid, "%.3g") << " | non-orth. urad @"
      << Num(hi, "%.3g") << " | heading deg @" << Num(lo, "%.3g")
      << " | heading deg, gauge removed @" << Num(lo, "%.3g") << " | time us @"
      << Num(mid, "%.3g") << " |\n"
      << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Scenario& s : scenarios) {
    std::vector<std::string> names;
    for (const CellResult& c : rows) {
      if (c.scenario == s.name &&
          std::find(names.begin(), names.end(), c.estimator) == names.end()) {
        names.push_back(c.estimator);
      }
    }
    for (const std::string& name : names) {
      const CellResult* a = find(s.name, name, lo);
      const CellResult* b = find(s.name, name, mid);
      const CellResult* c = find(s.name, name, hi);
      if (!a || !b || !c) continue;
      const bool bound = name.rfind("bound_", 0) == 0;
      auto cell = [&](const Metric& m, bool estimated = true) {
        return bound ? Num(m.rmse, "%.3g") : WithEfficiency(m, estimated);
      };
      out << "| " << s.name << " | " << name << " | " << cell(a->offset) << " | "
          << cell(b->offset) << " | " << cell(c->offset) << " | "
          << cell(b->sensitivity) << " | " << cell(c->sensitivity) << " | "
          << cell(b->nonorthogonality, b->estimates_nonorthogonality) << " | "
          << cell(c->nonorthogonality, c->estimates_nonorthogonality) << " | "
          << (bound ? "" : Num(a->heading_rms_deg, "%.3g")) << " | "
          << (bound ? "" : Num(a->heading_gauge_removed_deg, "%.3g")) << " | "
          << (bound ? "" : Num(b->time_us, "%.3g")) << " |\n";
    }
  }
}

bool HaveGnuplot() { return std::system("gnuplot --version > /dev/null 2>&1") == 0; }

// True for an estimator with a norm-only gauge (HeadingGauge).
bool HasGauge(const std::string& name) {
  for (const Estimator& e : kEstimators) {
    if (name == e.name) return e.gauge != HeadingGauge::kNone;
  }
  return false;
}

// One PNG per scenario: RMSE against noise per sample, one line per
// estimator, the bounds dashed; panels offset, sensitivity, non-orthogonality
// and heading (as calibrated, and dashed with the gauge rotation removed for
// the norm-only estimators).
void WritePlot(const std::string& dir, const Scenario& s,
               const std::vector<CellResult>& rows) {
  std::vector<std::string> names;
  for (const CellResult& c : rows) {
    if (c.scenario == s.name &&
        std::find(names.begin(), names.end(), c.estimator) == names.end()) {
      names.push_back(c.estimator);
    }
  }
  // The script names its files relative to `dir` and runs there.
  const std::string dat = "accuracy_" + s.name + ".dat";
  {
    std::ofstream out(dir + "/" + dat);
    out << "# noise_sample_ut offset_nt sensitivity_ppm nonorthogonality_urad "
           "heading_deg heading_gauge_removed_deg; one block per estimator\n";
    for (const std::string& name : names) {
      out << "# " << name << "\n";
      for (const CellResult& c : rows) {
        if (c.scenario != s.name || c.estimator != name) continue;
        out << Num(c.noise_sample_ut) << ' ' << Num(c.offset.rmse) << ' '
            << Num(c.sensitivity.rmse) << ' ' << Num(c.nonorthogonality.rmse)
            << ' ' << Num(c.heading_rms_deg) << ' ' << Num(c.heading_gauge_removed_deg)
            << '\n';
      }
      out << "\n\n";
    }
  }
  const std::string gp = "accuracy_" + s.name + ".gp";
  {
    std::ofstream out(dir + "/" + gp);
    out << "set terminal pngcairo size 1200,900 font ',10' noenhanced\n"
        << "set output 'accuracy_" << s.name << ".png'\n"
        << "set datafile missing 'nan'\n"
        << "set logscale xy\nset grid\nset key bottom right\n"
        << "set multiplot layout 2,2 title \"" << s.name << ": " << s.description
        << " (RMSE vs noise per sample; bounds dashed)\"\n";
    const char* panels[4][2] = {{"2", "offset RMSE (nT)"},
                                {"3", "sensitivity RMSE (ppm)"},
                                {"4", "non-orthogonality RMSE (urad)"},
                                {"5", "heading RMS error (deg)"}};
    const bool any_estimator =
        std::any_of(names.begin(), names.end(), [](const std::string& n) {
          return n.rfind("bound_", 0) != 0;
        });
    for (int p = 0; p < 4; ++p) {
      if (p == 3 && !any_estimator) break;  // no heading without an estimate
      out << "set xlabel 'noise per sample (uT)'\nset ylabel '" << panels[p][1] << "'\n"
          << "plot ";
      bool first = true;
      for (std::size_t i = 0; i < names.size(); ++i) {
        const bool bound = names[i].rfind("bound_", 0) == 0;
        if (bound && p == 3) continue;
        if (!first) out << ", ";
        first = false;
        out << "'" << dat << "' index " << i << " using 1:($" << panels[p][0]
            << ">0?$" << panels[p][0] << ":1/0) with "
            << (!bound ? "linespoints lw 2 lt " + std::to_string(i + 1)
                       : names[i] == "bound_known_angle"
                             ? "lines dt 3 lw 2 lc rgb 'black'"
                             : "lines dt 2 lw 2 lc rgb 'black'")
            << " title '" << names[i] << "'";
        if (p == 3 && HasGauge(names[i])) {
          out << ", '" << dat << "' index " << i << " using 1:($6>0?$6:1/0) with "
              << "linespoints dt 2 lw 1 lt " << i + 1 << " title '" << names[i]
              << ", gauge removed'";
        }
      }
      out << "\n";
    }
    out << "unset multiplot\n";
  }
  const std::string cmd = "cd '" + dir + "' && gnuplot '" + gp + "'";
  if (std::system(cmd.c_str()) != 0) {
    std::fprintf(stderr, "accuracy_study: gnuplot failed on %s\n", gp.c_str());
  }
}

int ParseArgs(int argc, char** argv, StudyOptions* o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "accuracy_study: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--out") {
      o->out_dir = value();
    } else if (a == "--threads") {
      o->threads = std::max(1, std::atoi(value().c_str()));
    } else if (a == "--trials") {
      o->trials = std::max(2, std::atoi(value().c_str()));
      o->trials_given = true;
    } else if (a == "--samples-per-step") {
      o->samples_per_step = std::max(1, std::atoi(value().c_str()));
    } else if (a == "--seed") {
      o->seed = std::strtoull(value().c_str(), nullptr, 10);
    } else if (a == "--scenarios") {
      std::stringstream ss(value());
      for (std::string t; std::getline(ss, t, ',');) o->scenarios.push_back(t);
    } else if (a == "--estimators") {
      std::stringstream ss(value());
      for (std::string t; std::getline(ss, t, ',');) o->estimators.push_back(t);
    } else if (a == "--noise") {
      std::stringstream ss(value());
      for (std::string t; std::getline(ss, t, ',');) {
        o->noise_sample_ut.push_back(std::atof(t.c_str()));
      }
    } else if (a == "--quick") {
      o->quick = true;
    } else if (a == "--no-plots") {
      o->plots = false;
    } else if (a == "--help" || a == "-h") {
      std::printf(
          "usage: magcal_accuracy_study [--out DIR] [--threads N] [--trials N]\n"
          "         [--samples-per-step N] [--seed S] [--scenarios a,b,...]\n"
          "         [--estimators a,b,...] [--noise uT,uT,...]\n"
          "         [--quick] [--no-plots]\n"
          "Monte Carlo of the calibration estimators against the Cramer-Rao\n"
          "bound; writes DIR/accuracy_study.csv, .md and plots.\n");
      std::exit(0);
    } else {
      std::fprintf(stderr, "accuracy_study: unknown option %s (try --help)\n",
                   a.c_str());
      return 2;
    }
  }
  return 0;
}

int Main(int argc, char** argv) {
  StudyOptions options;
  if (const int rc = ParseArgs(argc, argv, &options)) return rc;
  // Noise per sample, log-spaced 0.004..3 uT with the paper's 0.042
  // (HMC2003) and 0.406 (MicroMag) uT.
  const bool noise_given = !options.noise_sample_ut.empty();
  if (!noise_given) {
    options.noise_sample_ut = {0.004, 0.01, 0.02, 0.042, 0.1, 0.2, 0.406, 1.0, 2.0, 3.0};
  }
  for (const double n : options.noise_sample_ut) {
    if (!(n > 0.0) || !std::isfinite(n)) {
      std::fprintf(stderr, "accuracy_study: --noise values must be positive\n");
      return 2;
    }
  }
  for (const std::string& name : options.estimators) {
    if (std::none_of(std::begin(kEstimators), std::end(kEstimators),
                     [&](const Estimator& e) { return name == e.name; })) {
      std::fprintf(stderr, "accuracy_study: unknown estimator %s\n", name.c_str());
      return 2;
    }
  }
  std::vector<Scenario> scenarios = AllScenarios();
  if (options.quick) {
    if (!noise_given) options.noise_sample_ut = {0.042, 0.406, 3.0};
    if (!options.trials_given) options.trials = 20;
    if (options.scenarios.empty()) options.scenarios = {"seed", "axis_ns", "free"};
  }
  if (!options.scenarios.empty()) {
    std::vector<Scenario> chosen;
    for (const std::string& name : options.scenarios) {
      const auto it = std::find_if(scenarios.begin(), scenarios.end(),
                                   [&](const Scenario& s) { return s.name == name; });
      if (it == scenarios.end()) {
        std::fprintf(stderr, "accuracy_study: unknown scenario %s\n", name.c_str());
        return 2;
      }
      chosen.push_back(*it);
    }
    scenarios = chosen;
  }
  std::error_code error;
  std::filesystem::create_directories(options.out_dir, error);
  if (error) {
    std::fprintf(stderr, "accuracy_study: cannot create %s: %s\n",
                 options.out_dir.c_str(), error.message().c_str());
    return 1;
  }

  std::vector<CellResult> rows;
  const int cells = static_cast<int>(scenarios.size() * options.noise_sample_ut.size());
  int cell = 0;
  const auto start = std::chrono::steady_clock::now();
  for (std::size_t si = 0; si < scenarios.size(); ++si) {
    const Scenario& s = scenarios[si];
    const Dataset design = CleanDesign(s, options.samples_per_step);
    const HeadingSwing swing = MakeSwing(s);
    const Bounds bounds[2] = {MakeBounds(s, design, BoundKind::kNormOnly),
                              MakeBounds(s, design, BoundKind::kKnownAngle)};
    for (std::size_t ni = 0; ni < options.noise_sample_ut.size(); ++ni) {
      const auto t0 = std::chrono::steady_clock::now();
      const std::size_t before = rows.size();
      RunCell(s, static_cast<int>(si), design, swing, bounds,
              options.noise_sample_ut[ni], static_cast<int>(ni), options, &rows);
      const double dt =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::string summary;
      for (std::size_t r = before; r < rows.size(); ++r) {
        if (rows[r].estimator.rfind("bound_", 0) == 0) continue;
        summary += " " + rows[r].estimator + " " + Num(rows[r].offset.rmse, "%.3g") + " nT";
      }
      std::fprintf(stderr, "[%d/%d] %s noise %.3g uT: %d trials in %.2f s;%s\n",
                   ++cell, cells, s.name.c_str(), options.noise_sample_ut[ni],
                   options.trials, dt, summary.empty() ? " (no estimator)" : summary.c_str());
    }
  }
  const double total =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::string csv = options.out_dir + "/accuracy_study.csv";
  const std::string md = options.out_dir + "/accuracy_study.md";
  WriteCsv(csv, rows, scenarios.front().field.magnitude);
  WriteMarkdown(md, scenarios, rows, options);
  WriteSummary(options.out_dir + "/accuracy_summary.md", scenarios, rows, options);
  std::fprintf(stderr, "accuracy_study: %d cells in %.1f s (%d threads); wrote %s, %s\n",
               cells, total, options.threads, csv.c_str(), md.c_str());
  if (options.plots) {
    if (HaveGnuplot()) {
      for (const Scenario& s : scenarios) WritePlot(options.out_dir, s, rows);
      std::fprintf(stderr, "accuracy_study: plots in %s/accuracy_*.png\n",
                   options.out_dir.c_str());
    } else {
      std::fprintf(stderr, "accuracy_study: gnuplot not found, plots skipped\n");
    }
  }
  return 0;
}

}  // namespace
}  // namespace magcal

int main(int argc, char** argv) { return magcal::Main(argc, argv); }
