// Speed of the fit (magcal/fit.h) on the paper-sized experiment: three
// sweeps of 450 one-degree steps (the paper's sweep length), 100 samples per
// step: 1,350 step means from 135,000 raw samples. Figures in
// bench/README.md, section "Fit".
#include <sstream>
#include <vector>

#include <benchmark/benchmark.h>

#include "magcal/closed_form.h"
#include "magcal/csv.h"
#include "magcal/ellipsoid_fit.h"
#include "magcal/fit.h"
#include "magcal/simulator.h"

namespace magcal {
namespace {

SensorModel BenchSensor() {
  SensorModel s;
  s.w << 1.0731, 0.0213, -0.0147,
         0.0089, 0.9418, 0.0311,
        -0.0262, 0.0175, 1.1123;
  s.offset << 3.719, -1.284, 0.4517;
  s.noise.setConstant(0.406);  // MicroMag-like, docs/MATH.md section 5
  return s;
}

const Dataset& PaperSizedData() {
  static const Dataset data = [] {
    SimulatorOptions o;
    o.sensor = BenchSensor();
    o.sweep_deg = 450.0;
    o.samples_per_step = 100;
    o.keep_samples = true;
    o.seed = 42;
    return SimulateTurntable(o);
  }();
  return data;
}

FitOptions BaseOptions() {
  FitOptions o;
  o.field_magnitude = 48.5;
  o.determinacy.compute_covariance = false;
  return o;
}

void RunFit(benchmark::State& state, const FitOptions& options) {
  const Dataset& data = PaperSizedData();
  int iterations = 0;
  for (auto _ : state) {
    const FitResult r = FitCalibration(data, options);
    if (!r.IsSolutionUsable()) state.SkipWithError(r.summary.BriefReport().c_str());
    iterations = r.summary.iterations;
    benchmark::DoNotOptimize(r.calibration.offset);
  }
  state.counters["lm_iterations"] = iterations;
}

void BM_FitStepMeans(benchmark::State& state) {
  RunFit(state, BaseOptions());
}
BENCHMARK(BM_FitStepMeans)->Unit(benchmark::kMillisecond);

void BM_FitStepMeansWithCovariance(benchmark::State& state) {
  FitOptions o = BaseOptions();
  o.determinacy.compute_covariance = true;
  RunFit(state, o);
}
BENCHMARK(BM_FitStepMeansWithCovariance)->Unit(benchmark::kMillisecond);

// The bootstrap bias correction (32 replicate fits from the estimate).
void BM_FitStepMeansBiasCorrected(benchmark::State& state) {
  FitOptions o = BaseOptions();
  o.bias_correction = BiasCorrection::kBootstrap;
  RunFit(state, o);
}
BENCHMARK(BM_FitStepMeansBiasCorrected)->Unit(benchmark::kMillisecond);

// The analytic second-order bias correction (one pass, docs/MATH.md 8.4):
// what BiasCorrection::kAuto runs where the bias matters.
void BM_FitStepMeansBiasCorrectedAnalytic(benchmark::State& state) {
  FitOptions o = BaseOptions();
  o.bias_correction = BiasCorrection::kAnalytic;
  RunFit(state, o);
}
BENCHMARK(BM_FitStepMeansBiasCorrectedAnalytic)->Unit(benchmark::kMillisecond);

void BM_FitStepMeansPlainAutodiff(benchmark::State& state) {
  FitOptions o = BaseOptions();
  o.formulation = CostFormulation::kAutoDiff;
  RunFit(state, o);
}
BENCHMARK(BM_FitStepMeansPlainAutodiff)->Unit(benchmark::kMillisecond);

// The plain formulation: one autodiff residual block per raw sample,
// DENSE_QR (the ~330 ms reference of the issue).
void BM_FitRawSamplesPlainAutodiff(benchmark::State& state) {
  FitOptions o = BaseOptions();
  o.points = FitPoints::kSamples;
  o.formulation = CostFormulation::kAutoDiff;
  RunFit(state, o);
}
BENCHMARK(BM_FitRawSamplesPlainAutodiff)->Unit(benchmark::kMillisecond);

// Ours (the default): all samples in one cost function returning the exact
// Gauss-Newton reduction (10 residuals), analytic Jacobian.
void BM_FitRawSamples(benchmark::State& state) {
  FitOptions o = BaseOptions();
  o.points = FitPoints::kSamples;
  RunFit(state, o);
}
BENCHMARK(BM_FitRawSamples)->Unit(benchmark::kMillisecond);

// The raw-sample fit with the bias correction, the replicates shared by
// state.range(0) threads (the CLI uses every core).
void BM_FitRawSamplesBiasCorrected(benchmark::State& state) {
  FitOptions o = BaseOptions();
  o.points = FitPoints::kSamples;
  o.bias_correction = BiasCorrection::kBootstrap;
  o.num_threads = static_cast<int>(state.range(0));
  RunFit(state, o);
}
BENCHMARK(BM_FitRawSamplesBiasCorrected)->Arg(1)->Arg(2)
    ->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_FitRawSamplesBiasCorrectedAnalytic(benchmark::State& state) {
  FitOptions o = BaseOptions();
  o.points = FitPoints::kSamples;
  o.bias_correction = BiasCorrection::kAnalytic;
  RunFit(state, o);
}
BENCHMARK(BM_FitRawSamplesBiasCorrectedAnalytic)->Unit(benchmark::kMillisecond);

// Blocks of points_per_block samples in one cost function with the
// analytic Jacobian, DENSE_NORMAL_CHOLESKY.
void BM_FitRawSamplesBlocked(benchmark::State& state) {
  FitOptions o = BaseOptions();
  o.points = FitPoints::kSamples;
  o.formulation = CostFormulation::kBlocks;
  o.points_per_block = static_cast<int>(state.range(0));
  RunFit(state, o);
}
BENCHMARK(BM_FitRawSamplesBlocked)->Arg(64)->Arg(512)->Arg(4096)
    ->Unit(benchmark::kMillisecond);

void BM_FitRawSamplesWithCovariance(benchmark::State& state) {
  FitOptions o = BaseOptions();
  o.points = FitPoints::kSamples;
  o.determinacy.compute_covariance = true;
  RunFit(state, o);
}
BENCHMARK(BM_FitRawSamplesWithCovariance)->Unit(benchmark::kMillisecond);

void BM_FitRawSamplesHuber(benchmark::State& state) {
  FitOptions o = BaseOptions();
  o.points = FitPoints::kSamples;
  o.loss = RobustLoss::kHuber;
  RunFit(state, o);
}
BENCHMARK(BM_FitRawSamplesHuber)->Unit(benchmark::kMillisecond);

void BM_FitRawSamplesCauchy(benchmark::State& state) {
  FitOptions o = BaseOptions();
  o.points = FitPoints::kSamples;
  o.loss = RobustLoss::kCauchy;
  RunFit(state, o);
}
BENCHMARK(BM_FitRawSamplesCauchy)->Unit(benchmark::kMillisecond);

// The robust fit as it was before the loss went into the reduction: one
// residual block per point with Ceres' loss (the kBlocks formulation with a
// loss), the same minimum.
void BM_FitRawSamplesHuberPerPoint(benchmark::State& state) {
  FitOptions o = BaseOptions();
  o.points = FitPoints::kSamples;
  o.loss = RobustLoss::kHuber;
  o.formulation = CostFormulation::kBlocks;
  RunFit(state, o);
}
BENCHMARK(BM_FitRawSamplesHuberPerPoint)->Unit(benchmark::kMillisecond);

void BM_ClosedFormSineFit(benchmark::State& state) {
  const Dataset& data = PaperSizedData();
  for (auto _ : state) {
    const ClosedFormResult r = ComputeClosedForm(data, ClosedFormMethod::kSineFit);
    benchmark::DoNotOptimize(r.calibration.offset);
  }
}
BENCHMARK(BM_ClosedFormSineFit)->Unit(benchmark::kMicrosecond);

void BM_EllipsoidFitStepMeans(benchmark::State& state) {
  const Dataset& data = PaperSizedData();
  EllipsoidFitOptions o;
  o.field_magnitude = 48.5;
  for (auto _ : state) {
    const EllipsoidFitResult r = FitEllipsoid(data, o);
    benchmark::DoNotOptimize(r.calibration.offset);
  }
}
BENCHMARK(BM_EllipsoidFitStepMeans)->Unit(benchmark::kMicrosecond);

void BM_EllipsoidFitRawSamples(benchmark::State& state) {
  const Dataset& data = PaperSizedData();
  EllipsoidFitOptions o;
  o.field_magnitude = 48.5;
  o.use_steps = false;
  for (auto _ : state) {
    const EllipsoidFitResult r = FitEllipsoid(data, o);
    benchmark::DoNotOptimize(r.calibration.offset);
  }
}
BENCHMARK(BM_EllipsoidFitRawSamples)->Unit(benchmark::kMillisecond);

void BM_ApplyCalibration1M(benchmark::State& state) {
  Calibration c;
  c.matrix << 0.93, 0.021, -0.013, 0.0, 1.061, 0.017, 0.0, 0.0, 0.897;
  c.offset << 3.7, -1.3, 0.45;
  std::vector<Eigen::Vector3d> in(1000000), out(in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    in[i] = Eigen::Vector3d(0.001 * i, -0.002 * i, 1.0 + 0.0005 * i);
  }
  for (auto _ : state) {
    for (std::size_t i = 0; i < in.size(); ++i) out[i] = c.Apply(in[i]);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(in.size()));
}
BENCHMARK(BM_ApplyCalibration1M)->Unit(benchmark::kMillisecond);

void BM_ReadCsvPaperSized(benchmark::State& state) {
  std::ostringstream out;
  WriteSamplesCsv(out, PaperSizedData().samples);
  const std::string text = out.str();
  for (auto _ : state) {
    std::istringstream in(text);
    const Dataset d = ReadCsv(in, "bench");
    benchmark::DoNotOptimize(d.steps.data());
  }
  state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(text.size()));
}
BENCHMARK(BM_ReadCsvPaperSized)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace magcal
