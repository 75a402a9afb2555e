// Speed of the whole pipeline call (magcal/pipeline.h Calibrate) and of the
// JSON view the program and the Python module render from it, on the
// paper-sized experiment of bench_fit.cc: three sweeps of 450 one-degree
// steps, 100 samples per step (135,000 samples, 1,350 step means), F given.
// The reference for the Python binding's overhead (bench/python_overhead.py,
// which builds the same data from numpy); figures in bench/README.md,
// section "Python binding".
#include <vector>

#include <benchmark/benchmark.h>

#include "cli/views/json_view.h"
#include "magcal/pipeline.h"
#include "magcal/simulator.h"

namespace magcal {
namespace {

const Dataset& PaperSizedSamples() {
  static const Dataset data = [] {
    SimulatorOptions o;
    o.sensor.w << 1.0731, 0.0213, -0.0147,
                  0.0089, 0.9418, 0.0311,
                 -0.0262, 0.0175, 1.1123;
    o.sensor.offset << 3.719, -1.284, 0.4517;
    o.sensor.noise.setConstant(0.406);
    o.sweep_deg = 450.0;
    o.samples_per_step = 100;
    o.keep_samples = true;
    o.seed = 42;
    return SimulateTurntable(o);
  }();
  return data;
}

// The step means only, as Dataset.turntable makes them from numpy arrays
// (and ReadCsv from a file): no raw samples kept.
const Dataset& PaperSizedSteps() {
  static const Dataset data = [] {
    Dataset d = PaperSizedSamples();
    d.samples.clear();
    d.samples.shrink_to_fit();
    return d;
  }();
  return data;
}

CalibrateOptions PaperOptions() {
  CalibrateOptions o;
  o.field_magnitude = 48.5;  // method fit, every other option the default
  return o;
}

// Calibrate and the JSON view: what magcal.calibrate runs on a Dataset.
void BM_CalibratePaperSized(benchmark::State& state) {
  const Dataset& data = PaperSizedSteps();
  const CalibrateOptions options = PaperOptions();
  for (auto _ : state) {
    const CalibrateResults r = Calibrate(data, options);
    if (!r.calibration) state.SkipWithError(r.no_calibration_reason.c_str());
    nlohmann::json j = cli::ToJson(r);
    benchmark::DoNotOptimize(j);
  }
}
BENCHMARK(BM_CalibratePaperSized)->Unit(benchmark::kMillisecond);

// The same from the 135,000 raw samples: averaged into steps first (what
// Dataset.turntable does with numpy arrays), then Calibrate and the JSON.
void BM_CalibratePaperSizedFromSamples(benchmark::State& state) {
  const Dataset& simulated = PaperSizedSamples();
  const CalibrateOptions options = PaperOptions();
  for (auto _ : state) {
    Dataset data;
    data.kind = DataKind::kTurntable;
    StepAccumulator acc;
    for (const Sample& s : simulated.samples) acc.Add(s.sweep, s.angle_deg, s.b, 0);
    data.steps = acc.Finish();
    const CalibrateResults r = Calibrate(data, options);
    if (!r.calibration) state.SkipWithError(r.no_calibration_reason.c_str());
    nlohmann::json j = cli::ToJson(r);
    benchmark::DoNotOptimize(j);
  }
}
BENCHMARK(BM_CalibratePaperSizedFromSamples)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace magcal
