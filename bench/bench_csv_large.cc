// Reading large turntable files (issue 8): ReadCsv streams rows into steps
// (StepAccumulator), so time grows with the rows and memory with the steps.
// The files are written once per size to the temporary folder, row by row
// (no per-sample memory here either), and removed at exit. The 10^7-row
// case is here rather than in the tests because writing it takes long; the
// tests read 10^6 rows (HostileSize.MillionRowFileStreamsIntoSteps).
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <string>

#include <benchmark/benchmark.h>

#include "magcal/csv.h"
#include "magcal/simulator.h"

namespace magcal {
namespace {

namespace fs = std::filesystem;

// A noisy turntable file of 3 sweeps x 360 steps x samples_per_step rows.
class LargeFiles {
 public:
  ~LargeFiles() {
    std::error_code ec;
    for (const auto& [rows, path] : paths_) fs::remove(path, ec);
  }
  const std::string& Path(int samples_per_step) {
    auto it = paths_.find(samples_per_step);
    if (it != paths_.end()) return it->second;
    const std::string path =
        (fs::temp_directory_path() /
         ("magcal_bench_" + std::to_string(samples_per_step) + ".csv"))
            .string();
    Write(path, samples_per_step);
    return paths_[samples_per_step] = path;
  }

 private:
  static void Write(const std::string& path, int samples_per_step) {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr) return;
    std::fputs("sweep,angle_deg,bx,by,bz\n", f);
    SensorModel sensor;
    sensor.offset << 3.719, -1.284, 0.4517;
    const FieldModel field;
    std::mt19937_64 rng(1);  // fixed seed
    std::normal_distribution<double> noise(0.0, 0.05);
    for (Sweep k : kAllSweeps) {
      for (int a = 0; a < 360; ++a) {
        const Eigen::Vector3d clean = sensor.Reading(FieldInSensor(field, k, a));
        for (int s = 0; s < samples_per_step; ++s) {
          std::fprintf(f, "%s,%d,%.17g,%.17g,%.17g\n", ToString(k), a,
                       clean(0) + noise(rng), clean(1) + noise(rng),
                       clean(2) + noise(rng));
        }
      }
    }
    std::fclose(f);
  }
  std::map<int, std::string> paths_;
};

LargeFiles& Files() {
  static LargeFiles files;
  return files;
}

// Argument: samples per step; rows = 1080 * argument.
void BM_ReadCsvTurntableFile(benchmark::State& state) {
  const std::string& path = Files().Path(static_cast<int>(state.range(0)));
  std::size_t rows = 0;
  for (auto _ : state) {
    const Dataset d = ReadCsv(path);
    rows = d.SampleCount();
    benchmark::DoNotOptimize(rows);
  }
  state.counters["rows"] = static_cast<double>(rows);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * rows));
  state.SetBytesProcessed(
      static_cast<std::int64_t>(state.iterations() * fs::file_size(path)));
}
// 1,000,080 and 10,000,800 rows.
BENCHMARK(BM_ReadCsvTurntableFile)->Arg(926)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadCsvTurntableFile)->Arg(9260)->Unit(benchmark::kMillisecond)
    ->Iterations(3);

}  // namespace
}  // namespace magcal
