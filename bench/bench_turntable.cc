// Speed of the known-angle turntable fit (include/magcal/turntable_fit.h) on
// the paper's design: 3 sweeps of 1 deg steps, 100 samples averaged per step,
// MicroMag-like noise (406 nT per sample), axis at 45 deg to north so that
// the field has an axial part. Argument: sweep length in deg (360 or 450).
#include <benchmark/benchmark.h>

#include <map>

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
    for (Sweep k : kAllSweeps) c.push_back(SineFitSweepConstants(k, data.StepsOf(k)));
    benchmark::DoNotOptimize(ComputeTurntableStart(c, 48.5));
  }
}
BENCHMARK(BM_TurntableStart)->Arg(360)->Arg(450)->Unit(benchmark::kMillisecond);

void BM_TurntableFit(benchmark::State& state) {
  const Dataset& data = Steps(static_cast<int>(state.range(0)));
  TurntableFitOptions options;
  options.field_magnitude = 48.5;
  options.compute_covariance = state.range(1) != 0;
  int iterations = 0;
  for (auto _ : state) {
    const TurntableFitResult r = FitTurntable(data, options);
    if (!r.summary.IsSolutionUsable()) state.SkipWithError("fit not usable");
    iterations = r.summary.iterations;
    benchmark::DoNotOptimize(r);
  }
  state.counters["ceres_iterations"] = iterations;
}
// {sweep_deg, covariance}
BENCHMARK(BM_TurntableFit)
    ->Args({360, 0})
    ->Args({360, 1})
    ->Args({450, 0})
    ->Args({450, 1})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace magcal
