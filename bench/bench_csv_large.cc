// Reading large turntable files (issue 8): ReadCsv streams rows into steps
// (StepAccumulator), so time grows with the rows and memory with the steps.
// The files are written once per size to the temporary folder, row by row
// (no per-sample memory here either), and removed at exit. The 10^7-row
// case is here rather than in the tests because writing it takes long; the
// tests read 10^6 rows (HostileSize.MillionRowFileStreamsIntoSteps).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "magcal/csv.h"
#include "magcal/direction_cells.h"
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

// A free-rotation file as `magcal simulate --free` writes it (bx,by,bz at
// 17 significant digits), 135,000 rows (7.9 MB, issue 32's case), written
// once and removed at exit.
class FreeRotationFile {
 public:
  static constexpr int kRows = 135000;
  FreeRotationFile()
      : path_((fs::temp_directory_path() / "magcal_bench_free_135000.csv")
                  .string()) {
    std::FILE* f = std::fopen(path_.c_str(), "wb");
    if (f == nullptr) return;
    std::fputs("bx,by,bz\n", f);
    SensorModel sensor;
    sensor.offset << 3.719, -1.284, 0.4517;
    sensor.noise = Eigen::Vector3d::Constant(0.3);
    const Dataset d = SimulateFreeRotation(sensor, 48.5, kRows, 4);
    for (const Sample& s : d.samples)
      std::fprintf(f, "%.17g,%.17g,%.17g\n", s.b(0), s.b(1), s.b(2));
    std::fclose(f);
  }
  ~FreeRotationFile() {
    std::error_code ec;
    fs::remove(path_, ec);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

const std::string& FreeRotationPath() {
  static FreeRotationFile file;
  return file.path();
}

// Argument 0: ReadOptions::binning auto (the default: no cells kept at
// 135,000 rows, so none made); 1: on (every row binned, as auto did before
// it bound the binning to the rows beyond kMaxKeptSamples).
void BM_ReadCsvFreeRotationFile(benchmark::State& state) {
  const std::string& path = FreeRotationPath();
  ReadOptions options;
  options.binning = state.range(0) == 0 ? Binning::kAuto : Binning::kOn;
  std::size_t rows = 0;
  for (auto _ : state) {
    const Dataset d = ReadCsv(path, options);
    rows = d.SampleCount();
    benchmark::DoNotOptimize(rows);
  }
  state.counters["rows"] = static_cast<double>(rows);
  state.SetBytesProcessed(
      static_cast<std::int64_t>(state.iterations() * fs::file_size(path)));
}
BENCHMARK(BM_ReadCsvFreeRotationFile)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond);

// The floor of any reader of that file: read it in 1 MiB blocks and count
// its lines with memchr.
void BM_MemchrPassFreeRotationFile(benchmark::State& state) {
  const std::string& path = FreeRotationPath();
  std::vector<char> block(std::size_t{1} << 20);
  std::size_t lines = 0;
  for (auto _ : state) {
    lines = 0;
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (f == nullptr) {
      state.SkipWithError("cannot open the file");
      return;
    }
    for (std::size_t n;
         (n = std::fread(block.data(), 1, block.size(), f)) > 0;) {
      const char* p = block.data();
      const char* end = p + n;
      while ((p = static_cast<const char*>(std::memchr(p, '\n', end - p))) !=
             nullptr) {
        ++lines;
        ++p;
      }
    }
    std::fclose(f);
    benchmark::DoNotOptimize(lines);
  }
  state.counters["rows"] = static_cast<double>(lines);
  state.SetBytesProcessed(
      static_cast<std::int64_t>(state.iterations() * fs::file_size(path)));
}
BENCHMARK(BM_MemchrPassFreeRotationFile)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace magcal
