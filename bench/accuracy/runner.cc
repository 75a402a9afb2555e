// The accuracy study's runner (runner.h): trials, errors, bounds, rows.
#include "accuracy/runner.h"

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <exception>
#include <thread>
#include <utility>

#include "accuracy/estimators.h"
#include "accuracy/writers.h"
#include "internal/split_mix.h"
#include "magcal/calibration.h"
#include "magcal/crlb.h"

namespace magcal::accuracy {
namespace {

using internal::SplitMix64;

// The gauge-free errors of one estimate, in display units:
// 0-2 offset nT, 3-5 sensitivity ppm, 6-8 non-orthogonality urad,
// 9-11 relative sensitivity ppm.
using ErrorVector = Eigen::Matrix<double, 12, 1>;
using GaugeFreeVectorType = Eigen::Matrix<double, kGaugeFreeSize, 1>;

struct TrialRecord {
  bool ok = false;
  ErrorVector error = ErrorVector::Zero();
  double heading_rms_deg = 0.0;
  double heading_gauge_removed_deg = 0.0;
  double time_us = 0.0;
  // The estimator's status (EstimatorOutput::status; "exception",
  // "singular_matrix" or "non_finite" when the study's own checks fail)
  // and its own standard errors in display units (offset and sensitivity,
  // the first 6 entries), when it reported them.
  std::string status;
  bool has_stddev = false;
  ErrorVector stddev = ErrorVector::Constant(kNaN);
};

double HeadingRmsDeg(const HeadingSwing& swing, const Calibration& c) {
  double sum = 0.0;
  for (std::size_t i = 0; i < swing.readings.size(); ++i) {
    const Eigen::Vector3d b = c.Apply(swing.readings[i]);
    double e = std::atan2(-b(1), b(0)) - swing.heading_rad[i];
    e = std::remainder(e, 2.0 * kPi);
    sum += e * e;
  }
  return std::sqrt(sum / static_cast<double>(swing.readings.size())) /
         kDegToRad;
}

// R with M_true = R ToGauge(M_true, gauge): the rotation a norm-only
// estimator in that gauge cannot see (identity for kNone).
Eigen::Matrix3d GaugeRotation(const Eigen::Matrix3d& m_true,
                              HeadingGauge gauge) {
  if (gauge == HeadingGauge::kNone) return Eigen::Matrix3d::Identity();
  const Gauge g = gauge == HeadingGauge::kUpperTriangular
                      ? Gauge::kUpperTriangular
                      : Gauge::kSymmetric;
  return m_true * ToGauge(m_true, g).inverse();
}

ErrorVector Errors(const GaugeFreeVectorType& estimate,
                   const GaugeFreeVectorType& truth) {
  ErrorVector e;
  for (int j = 0; j < 3; ++j) {
    e(j) = 1e3 * (estimate(kOffsetIndex + j) - truth(kOffsetIndex + j));
    e(3 + j) =
        1e6 *
        (estimate(kSensitivityIndex + j) / truth(kSensitivityIndex + j) - 1.0);
    e(6 + j) = 1e6 * (estimate(kNonorthogonalityIndex + j) -
                      truth(kNonorthogonalityIndex + j));
    e(9 + j) = 1e6 * (estimate(kRelativeSensitivityIndex + j) /
                          truth(kRelativeSensitivityIndex + j) -
                      1.0);
  }
  return e;
}

struct Bounds {
  bool ok = false;
  // Per-axis standard deviations in display units (as ErrorVector), for
  // noise 1 raw unit per observation; scaled by the noise.
  ErrorVector unit_stddev = ErrorVector::Constant(kNaN);
};

Bounds MakeBounds(const Scenario& s, const Dataset& design, BoundKind kind) {
  Bounds b;
  if (kind == BoundKind::kKnownAngle && s.kind != DataKind::kTurntable)
    return b;
  CramerRaoOptions options;
  options.observation_noise = Eigen::Vector3d::Ones();
  const CramerRaoBound bound =
      kind == BoundKind::kNormOnly
          ? NormOnlyBound(s.sensor, design, options)
          : KnownAngleBound(s.sensor, TableField(s), design, options);
  if (!bound.IsSolutionUsable()) return b;
  const auto truth = GaugeFreeVector(s.sensor.w, s.sensor.offset);
  const Eigen::VectorXd sd = bound.covariance.diagonal().cwiseSqrt();
  for (int j = 0; j < 3; ++j) {
    b.unit_stddev(j) = 1e3 * sd(kOffsetIndex + j);
    b.unit_stddev(3 + j) =
        1e6 * sd(kSensitivityIndex + j) / truth(kSensitivityIndex + j);
    b.unit_stddev(6 + j) = 1e6 * sd(kNonorthogonalityIndex + j);
    b.unit_stddev(9 + j) = 1e6 * sd(kRelativeSensitivityIndex + j) /
                           truth(kRelativeSensitivityIndex + j);
  }
  b.ok = true;
  return b;
}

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
  m.std = std::sqrt(std::max(0.0, m.rmse * m.rmse - m.bias * m.bias));
  m.crlb = std::sqrt(bound_sd.segment<3>(3 * g).squaredNorm() / 3.0);
  m.efficiency = m.rmse / m.crlb;
  return m;
}

// What the cells of one scenario share: its design, heading swing, truth
// and bounds (0 norm-only, 1 known-angle) for noise 1 per observation.
struct ScenarioSetup {
  const Scenario* scenario = nullptr;
  int index = 0;  // in the list of scenarios run; enters the trials' seeds
  Dataset design;
  HeadingSwing swing;
  GaugeFreeVectorType truth;
  Eigen::Matrix3d m_true;
  Bounds bounds[2];
};

ScenarioSetup MakeSetup(const Scenario& s, int index,
                        const StudyOptions& options) {
  ScenarioSetup setup;
  setup.scenario = &s;
  setup.index = index;
  setup.design = CleanDesign(s, SamplesPerStep(s, options.samples_per_step));
  setup.swing = MakeSwing(s);
  setup.truth = GaugeFreeVector(s.sensor.w, s.sensor.offset);
  setup.m_true = s.sensor.w.inverse();
  setup.bounds[0] = MakeBounds(s, setup.design, BoundKind::kNormOnly);
  setup.bounds[1] = MakeBounds(s, setup.design, BoundKind::kKnownAngle);
  return setup;
}

// The indices (in AllEstimators()) of the estimators run on scenario `s`.
std::vector<int> ActiveEstimators(const Scenario& s,
                                  const StudyOptions& options) {
  const std::vector<Estimator>& estimators = AllEstimators();
  std::vector<int> active;
  for (int e = 0; e < static_cast<int>(estimators.size()); ++e) {
    if (!estimators[e].applicable(s.kind)) continue;
    if (!options.estimators.empty() &&
        std::find(options.estimators.begin(), options.estimators.end(),
                  estimators[e].name) == options.estimators.end()) {
      continue;
    }
    active.push_back(e);
  }
  return active;
}

// Runs `est` on one trial's data and records its time and errors; an
// exception or a singular M counts as a failure.
void EvaluateTrial(const Estimator& est, const Dataset& data,
                   const ScenarioSetup& setup, const StudyOptions& options,
                   TrialRecord* r) {
  const StudyContext context{setup.scenario->field.magnitude,
                             setup.scenario->trust, options.weighting,
                             options.cell_fraction};
  const auto t0 = std::chrono::steady_clock::now();
  EstimatorOutput out;
  try {
    out = est.estimate(data, context);
  } catch (const std::exception&) {
    out.ok = false;  // counted as a failure of the estimator
    out.status = "exception";
  }
  const auto t1 = std::chrono::steady_clock::now();
  r->time_us = std::chrono::duration<double, std::micro>(t1 - t0).count();
  r->ok = out.ok && std::abs(out.calibration.matrix.determinant()) > 0.0;
  r->status = out.ok && !r->ok ? "singular_matrix" : out.status;
  if (!r->ok) return;
  const Eigen::Matrix3d w = out.calibration.SensorMatrix();
  r->error = Errors(GaugeFreeVector(w, out.calibration.offset), setup.truth);
  r->heading_rms_deg = HeadingRmsDeg(setup.swing, out.calibration);
  Calibration aligned = out.calibration;
  aligned.matrix = GaugeRotation(setup.m_true, est.gauge) * aligned.matrix;
  r->heading_gauge_removed_deg = HeadingRmsDeg(setup.swing, aligned);
  r->ok = r->error.allFinite();
  if (!r->ok) r->status = "non_finite";
  r->has_stddev = out.has_stddev;
  if (!out.has_stddev) return;
  for (int j = 0; j < 3; ++j) {
    r->stddev(j) = 1e3 * out.offset_std(j);
    r->stddev(3 + j) =
        1e6 * out.sensitivity_std(j) / setup.truth(kSensitivityIndex + j);
  }
}

// All trials of one cell on options.threads threads: records[e][t] for
// estimator e (index in AllEstimators(); only the active ones are filled)
// and trial t. Each trial's noise has its own seed, so the records do not
// depend on the threads.
std::vector<std::vector<TrialRecord>> RunTrials(const ScenarioSetup& setup,
                                                const std::vector<int>& active,
                                                double noise, int noise_index,
                                                const StudyOptions& options) {
  const std::vector<Estimator>& estimators = AllEstimators();
  std::vector<std::vector<TrialRecord>> records(
      estimators.size(),
      std::vector<TrialRecord>(static_cast<std::size_t>(options.trials)));
  std::atomic<int> next{0};
  auto worker = [&]() {
    for (int t = next++; t < options.trials; t = next++) {
      const std::uint64_t seed = SplitMix64(
          options.seed ^ (static_cast<std::uint64_t>(setup.index) << 48) ^
          (static_cast<std::uint64_t>(noise_index) << 32) ^
          static_cast<std::uint64_t>(t));
      const Scenario& s = *setup.scenario;
      const Dataset data = NoisyCopy(
          setup.design, SampleNoise(s, noise, options.samples_per_step),
          SamplesPerStep(s, options.samples_per_step), seed);
      for (int e : active) {
        EvaluateTrial(estimators[e], data, setup, options,
                      &records[e][static_cast<std::size_t>(t)]);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < options.threads; ++i) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  return records;
}

// The largest |error| / sd over the offset and sensitivity (the first 6
// entries).
double WorstRatio(const ErrorVector& error, const ErrorVector& sd) {
  return (error.head<6>().cwiseAbs().array() / sd.head<6>().array()).maxCoeff();
}

// The trust columns of row c (CellResult): the statuses of the trials that
// were not usable, and the usable trials beyond 5 of their own standard
// errors or 5 times the bound (bound_sd; NaN without a bound).
void CountTrust(const std::vector<TrialRecord>& records,
                const ErrorVector& bound_sd, CellResult* c) {
  constexpr double kLimit = 5.0;
  const bool have_bound = bound_sd.head<6>().allFinite();
  std::vector<std::pair<std::string, int>> statuses;
  for (const TrialRecord& r : records) {
    if (!r.ok) {
      auto it =
          std::find_if(statuses.begin(), statuses.end(),
                       [&](const auto& p) { return p.first == r.status; });
      if (it == statuses.end()) {
        statuses.emplace_back(r.status, 1);
      } else {
        ++it->second;
      }
      continue;
    }
    bool wrong = false;
    if (r.has_stddev) {
      const double z = WorstRatio(r.error, r.stddev);
      c->beyond_own_se = std::max(c->beyond_own_se, 0) + (z > kLimit);
      c->worst_own_se_ratio = std::isfinite(c->worst_own_se_ratio)
                                  ? std::max(c->worst_own_se_ratio, z)
                                  : z;
      wrong = wrong || z > kLimit;
    }
    if (have_bound) {
      const double z = WorstRatio(r.error, bound_sd);
      c->beyond_bound = std::max(c->beyond_bound, 0) + (z > kLimit);
      c->worst_bound_ratio = std::isfinite(c->worst_bound_ratio)
                                 ? std::max(c->worst_bound_ratio, z)
                                 : z;
      wrong = wrong || z > kLimit;
    }
    c->confidently_wrong += wrong;
  }
  for (const auto& [status, count] : statuses) {
    if (!c->failure_statuses.empty()) c->failure_statuses += ", ";
    c->failure_statuses += status + " " + std::to_string(count);
  }
}

// The row of estimator `est` from its trials' records.
CellResult EstimatorRow(const Scenario& s, const Estimator& est,
                        const std::vector<TrialRecord>& records,
                        const Bounds bounds[2], double noise, double noise_step,
                        int trials) {
  CellResult c;
  c.scenario = s.name;
  c.estimator = est.name;
  c.reference = ToString(est.reference);
  c.estimates_nonorthogonality = est.estimates_nonorthogonality;
  c.noise_sample_ut = noise;
  c.noise_step_ut = noise_step;
  const ErrorVector bound_sd =
      bounds[est.reference == BoundKind::kNormOnly ? 0 : 1].unit_stddev *
      noise_step;
  double heading2 = 0.0, heading_removed2 = 0.0, time = 0.0;
  for (const TrialRecord& r : records) {
    time += r.time_us;
    if (!r.ok) {
      ++c.failures;
      continue;
    }
    ++c.trials;
    heading2 += r.heading_rms_deg * r.heading_rms_deg;
    heading_removed2 +=
        r.heading_gauge_removed_deg * r.heading_gauge_removed_deg;
  }
  c.offset = Summarize(records, 0, bound_sd);
  c.sensitivity = Summarize(records, 1, bound_sd);
  c.nonorthogonality = Summarize(records, 2, bound_sd);
  c.relative_sensitivity = Summarize(records, 3, bound_sd);
  if (c.trials > 0) {
    c.heading_rms_deg = std::sqrt(heading2 / c.trials);
    c.heading_gauge_removed_deg = std::sqrt(heading_removed2 / c.trials);
  }
  c.time_us = time / trials;
  CountTrust(records, bound_sd, &c);
  return c;
}

// The row of bound k (0 norm-only, 1 known-angle): sqrt(CRLB) as the RMSE.
CellResult BoundRow(const Scenario& s, int k, const Bounds& bound, double noise,
                    double noise_step) {
  CellResult c;
  c.scenario = s.name;
  c.estimator = k == 0 ? "bound_norm_only" : "bound_known_angle";
  c.reference = k == 0 ? "norm_only" : "known_angle";
  c.noise_sample_ut = noise;
  c.noise_step_ut = noise_step;
  const ErrorVector sd = bound.unit_stddev * noise_step;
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
  return c;
}

// Runs all trials of one cell and appends one row per active estimator
// plus the bound rows.
void RunCell(const ScenarioSetup& setup, double noise, int noise_index,
             const StudyOptions& options, std::vector<CellResult>* results) {
  const Scenario& s = *setup.scenario;
  const std::vector<int> active = ActiveEstimators(s, options);
  const std::vector<std::vector<TrialRecord>> records =
      RunTrials(setup, active, noise, noise_index, options);
  // The noise of one sample, and of one observation: a step mean, or a
  // free-rotation sample.
  const double sample = SampleNoise(s, noise, options.samples_per_step);
  // (A samples-per-step scenario's grid value is its step noise.)
  const double noise_step =
      s.kind == DataKind::kFreeRotation ? sample
      : s.samples_per_step > 0
          ? noise
          : sample / std::sqrt(static_cast<double>(options.samples_per_step));
  for (int e : active) {
    results->push_back(EstimatorRow(s, AllEstimators()[e], records[e],
                                    setup.bounds, sample, noise_step,
                                    options.trials));
  }
  for (int k = 0; k < 2; ++k) {
    if (!setup.bounds[k].ok) continue;
    results->push_back(BoundRow(s, k, setup.bounds[k], sample, noise_step));
  }
}

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

}  // namespace

bool IsBoundRow(const std::string& estimator) {
  return estimator.rfind("bound_", 0) == 0;
}

std::vector<CellResult> RunStudy(const std::vector<Scenario>& scenarios,
                                 const StudyOptions& options) {
  std::vector<CellResult> rows;
  const int cells =
      static_cast<int>(scenarios.size() * options.noise_sample_ut.size());
  int cell = 0;
  for (std::size_t si = 0; si < scenarios.size(); ++si) {
    const ScenarioSetup setup =
        MakeSetup(scenarios[si], static_cast<int>(si), options);
    for (std::size_t ni = 0; ni < options.noise_sample_ut.size(); ++ni) {
      const auto t0 = std::chrono::steady_clock::now();
      const std::size_t before = rows.size();
      RunCell(setup, options.noise_sample_ut[ni], static_cast<int>(ni), options,
              &rows);
      const double dt = SecondsSince(t0);
      std::string summary;
      for (std::size_t r = before; r < rows.size(); ++r) {
        if (IsBoundRow(rows[r].estimator)) continue;
        summary += " " + rows[r].estimator + " " +
                   Num(rows[r].offset.rmse, "%.3g") + " nT";
      }
      ++cell;
      if (!options.progress) continue;
      std::fprintf(stderr, "[%d/%d] %s noise %.3g uT: %d trials in %.2f s;%s\n",
                   cell, cells, scenarios[si].name.c_str(),
                   options.noise_sample_ut[ni], options.trials, dt,
                   summary.empty() ? " (no estimator)" : summary.c_str());
    }
  }
  return rows;
}

}  // namespace magcal::accuracy
