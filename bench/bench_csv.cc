// Reading turntable CSV: the paper's test is 3 sweeps x 450 steps x 100
// samples = 135,000 rows.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "magcal/csv.h"
#include "magcal/simulator.h"

namespace {

std::string PaperSizedCsv() {
  magcal::SimulatorOptions sim;
  sim.sensor.offset << 13.39, 1.92, 1.55;
  sim.sensor.noise.setConstant(0.042);
  sim.sweep_deg = 450.0;
  sim.keep_samples = true;
  const magcal::Dataset d = magcal::SimulateTurntable(sim);
  std::ostringstream out;
  magcal::WriteSamplesCsv(out, d.samples, 7);
  return out.str();
}

void BM_ReadCsvPaperSizedFromMemory(benchmark::State& state) {
  const std::string text = PaperSizedCsv();
  for (auto _ : state) {
    std::istringstream in(text);
    magcal::Dataset d = magcal::ReadCsv(in, "bench.csv");
    benchmark::DoNotOptimize(d.steps.data());
  }
  state.SetItemsProcessed(state.iterations() * 135000);
  state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(text.size()));
}
BENCHMARK(BM_ReadCsvPaperSizedFromMemory)->Unit(benchmark::kMillisecond);

void BM_ReadCsvPaperSizedFromFile(benchmark::State& state) {
  const auto path = std::filesystem::temp_directory_path() / "magcal_bench_paper.csv";
  {
    std::ofstream out(path, std::ios::binary);
    out << PaperSizedCsv();
  }
  for (auto _ : state) {
    magcal::Dataset d = magcal::ReadCsv(path.string());
    benchmark::DoNotOptimize(d.steps.data());
  }
  state.SetItemsProcessed(state.iterations() * 135000);
  std::filesystem::remove(path);
}
BENCHMARK(BM_ReadCsvPaperSizedFromFile)->Unit(benchmark::kMillisecond);

}  // namespace
