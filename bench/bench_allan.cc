// Speed of the Allan deviation (O(M) per tau from one prefix sum) on a
// 10^7-sample record, and of the nonlinearity analysis of the seed design.
#include <random>

#include <benchmark/benchmark.h>

#include "magcal/allan.h"
#include "magcal/closed_form.h"
#include "magcal/nonlinearity.h"
#include "magcal/simulator.h"

namespace {

constexpr Eigen::Index kRecord = 10000000;

// White noise plus a slow random walk, 3 channels, fixed seed.
const Eigen::MatrixX3d& Record() {
  static const Eigen::MatrixX3d record = [] {
    Eigen::MatrixX3d r(kRecord, 3);
    std::mt19937_64 rng(952);
    std::normal_distribution<double> normal(0.0, 1.0);
    Eigen::Vector3d walk = Eigen::Vector3d::Zero();
    for (Eigen::Index i = 0; i < kRecord; ++i) {
      for (int j = 0; j < 3; ++j) {
        walk(j) += 1e-4 * normal(rng);
        r(i, j) = 21.7 * j + walk(j) + 0.3 * normal(rng);
      }
    }
    return r;
  }();
  return record;
}

// The whole analysis: octave grid (min_clusters 8: m = 1 .. 2^20, 21
// taus), overlapping and non-overlapping, 3 channels.
void BM_ComputeAllanOctaveGrid(benchmark::State& state) {
  const Eigen::MatrixX3d& record = Record();
  magcal::AllanOptions options;
  options.rate_hz = 100.0;
  for (auto _ : state) {
    magcal::AllanResult r = magcal::ComputeAllan(record, options);
    benchmark::DoNotOptimize(r.oadev.data());
    state.counters["taus"] = static_cast<double>(r.m.size());
  }
  state.SetItemsProcessed(state.iterations() * kRecord * 3);
}
BENCHMARK(BM_ComputeAllanOctaveGrid)->Unit(benchmark::kMillisecond);

// One tau of one channel (prefix sum included): the O(M) cost per tau.
void BM_OverlappingOneTau(benchmark::State& state) {
  const Eigen::MatrixX3d& record = Record();
  const std::vector<double> y(record.col(0).data(),
                              record.col(0).data() + kRecord);
  const std::vector<std::int64_t> m = {state.range(0)};
  for (auto _ : state) {
    std::vector<double> d = magcal::OverlappingAllanDeviation(y, m);
    benchmark::DoNotOptimize(d.data());
  }
  state.SetItemsProcessed(state.iterations() * kRecord);
}
BENCHMARK(BM_OverlappingOneTau)
    ->Arg(1)
    ->Arg(1024)
    ->Arg(1 << 20)
    ->Unit(benchmark::kMillisecond);

// Circles, sphere, harmonics and noise of the seed design (3 x 360 steps)
// with the sine-fit closed form's calibration.
void BM_AnalyzeNonlinearitySeedDesign(benchmark::State& state) {
  magcal::SimulatorOptions sim;
  sim.sensor.noise = Eigen::Vector3d::Constant(0.042);
  sim.sensor.k3 = Eigen::Vector3d::Constant(2e-6);
  sim.samples_per_step = 10;
  const magcal::Dataset data = magcal::SimulateTurntable(sim);
  const magcal::Calibration cal =
      magcal::ComputeClosedForm(data, magcal::ClosedFormMethod::kSineFit)
          .calibration;
  for (auto _ : state) {
    magcal::NonlinearityResult r = magcal::AnalyzeNonlinearity(data, cal);
    benchmark::DoNotOptimize(r.sphere.max_deviation);
  }
}
BENCHMARK(BM_AnalyzeNonlinearitySeedDesign)->Unit(benchmark::kMillisecond);

}  // namespace
