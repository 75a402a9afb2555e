// Speed of the known-angle turntable fit (include/magcal/turntable_fit.h) on
// the paper's design: 3 sweeps of 1 deg steps, 100 samples averaged per step,
// MicroMag-like noise (406 nT per sample), axis at 45 deg to north so that
// the field has an axial part. Argument: sweep length in deg (360 or 450).
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <random>

#include "magcal/closed_form.h"
#include "magcal/simulator.h"
#include "magcal/turntable_fit.h"

namespace magcal {
namespace {

const Dataset& Steps(int sweep_deg) {
  static std::map<int, Dataset> cache;
  auto it = cache.find(sweep_deg);
  if (it == cache.end()) {
    SimulatorOptions sim;
    sim.sensor.w << 1.0731, 0.0213, -0.0147, 0.0089, 0.9418, 0.0311, -0.0262,
        0.0175, 1.1123;
    sim.sensor.offset << 3.719, -1.284, 0.4517;
    sim.sensor.noise.setConstant(0.406);
    sim.field.axis_azimuth_deg = 45.0;
    sim.sweep_deg = sweep_deg;
    sim.angle_zero_deg = {7.3, -21.9, 133.4};
    sim.seed = 5;
    it = cache.emplace(sweep_deg, SimulateTurntable(sim)).first;
  }
  return it->second;
}

void BM_TurntableStart(benchmark::State& state) {
  const Dataset& data = Steps(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    std::vector<SweepConstants> c;
    for (Sweep k : kAllSweeps)
      c.push_back(SineFitSweepConstants(k, data.StepsOf(k)));
    benchmark::DoNotOptimize(ComputeTurntableStart(c, 48.5));
  }
}
BENCHMARK(BM_TurntableStart)->Arg(360)->Arg(450)->Unit(benchmark::kMillisecond);

void BM_TurntableFit(benchmark::State& state) {
  const Dataset& data = Steps(static_cast<int>(state.range(0)));
  TurntableFitOptions options;
  options.field_magnitude = 48.5;
  options.determinacy.compute_covariance = state.range(1) != 0;
  options.reduce_steps = state.range(2) != 0;
  int iterations = 0;
  for (auto _ : state) {
    const TurntableFitResult r = FitTurntable(data, options);
    if (!r.summary.IsSolutionUsable()) state.SkipWithError("fit not usable");
    iterations = r.summary.iterations;
    benchmark::DoNotOptimize(r);
  }
  state.counters["ceres_iterations"] = iterations;
}
// {sweep_deg, covariance, reduce_steps}: reduce_steps 1 the default (one
// reduced cost function a sweep), 0 the per-step autodiff reference.
BENCHMARK(BM_TurntableFit)
    ->Args({360, 0, 1})
    ->Args({360, 1, 1})
    ->Args({450, 0, 1})
    ->Args({450, 1, 1})
    ->Args({360, 0, 0})
    ->Args({360, 1, 0})
    ->Args({450, 1, 0})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace magcal

namespace magcal {
namespace {

// Accuracy, not speed (run with --benchmark_filter=TurntableAccuracy): the
// seed design of docs/MATH.md section 5 (3 x 360 steps, axis east-west,
// F = 48.5, inclination 64 deg), Gaussian noise added to noise-free step
// means with standard error sigma_step (argument, 0.1 nT). Counters: offset
// RMSE over the trials, pooled over x, y, z; the fit's mean standard error
// (ceres::Covariance, which tests/test_turntable_fit.cc checks against the
// known-angle Cramer-Rao bound to 2 %); their ratio.
void BM_TurntableAccuracy(benchmark::State& state) {
  const double sigma_step = state.range(0) * 1e-4;  // argument in 0.1 nT, uT
  constexpr int kTrials = 200;
  SimulatorOptions sim;
  sim.sensor.w << 1.0731, 0.0213, -0.0147, 0.0089, 0.9418, 0.0311, -0.0262,
      0.0175, 1.1123;
  sim.sensor.offset << 3.719, -1.284, 0.4517;
  sim.samples_per_step = 1;
  sim.angle_zero_deg = {7.3, -21.9, 133.4};
  const Dataset clean = SimulateTurntable(sim);
  TurntableFitOptions options;
  options.field_magnitude = sim.field.magnitude;
  double mse = 0.0, std_sum = 0.0;
  int usable = 0;
  for (auto _ : state) {
    std::mt19937_64 rng(42);
    std::normal_distribution<double> normal(0.0, sigma_step);
    for (int t = 0; t < kTrials; ++t) {
      Dataset data = clean;
      for (Step& s : data.steps) {
        for (int j = 0; j < 3; ++j) s.mean(j) += normal(rng);
        s.count = 100;
        s.stddev.setConstant(10.0 * sigma_step);
      }
      const TurntableFitResult r = FitTurntable(data, options);
      if (!r.summary.IsSolutionUsable()) continue;
      ++usable;
      mse += (r.offset - sim.sensor.offset).squaredNorm() / 3.0;
      std_sum += r.uncertainty.offset_std.mean();
    }
  }
  const double rmse = std::sqrt(mse / usable), sd = std_sum / usable;
  state.counters["rmse_nT"] = rmse * 1e3;
  state.counters["std_nT"] = sd * 1e3;
  state.counters["rmse_over_std"] = rmse / sd;
  state.counters["usable"] = usable;
}
BENCHMARK(BM_TurntableAccuracy)
    ->Arg(42)
    ->Arg(410)
    ->Arg(3200)  // 4.2, 41, 320 nT per step
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace magcal
