// Reading flight-controller logs (include/magcal/flight_log.h): a PX4 ULog
// of 135,000 sensor_mag messages (the paper-sized record), written by the
// library's ULogWriter and read from memory, so that the figure is the
// parser's, not the disk's.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <sstream>
#include <string>

#include "magcal/flight_log.h"
#include "magcal/simulator.h"

namespace {

std::string PaperSizedULog() {
  magcal::SimulatorOptions sim;
  sim.sensor.offset << 0.1339, 0.0192, -0.0155;
  sim.sensor.noise.setConstant(0.0004);
  sim.field.magnitude = 0.485;
  sim.sweep_deg = 450.0;
  sim.keep_samples = true;
  const magcal::Dataset d = magcal::SimulateTurntable(sim);
  std::ostringstream out;
  magcal::ULogWriter writer(out, {{"CAL_MAG0_XOFF", 0.137f}});
  for (const magcal::Sample& s : d.samples) writer.Write(s);
  return out.str();
}

void BM_ReadULogPaperSizedFromMemory(benchmark::State& state) {
  const std::string bytes = PaperSizedULog();
  std::size_t samples = 0;
  for (auto _ : state) {
    std::istringstream in(bytes);
    const magcal::FlightLog log = magcal::ReadULog(in, "bench.ulg");
    samples = log.magnetometers.empty() ? 0 : log.magnetometers[0].samples.size();
    benchmark::DoNotOptimize(log.magnetometers.data());
  }
  if (samples != 135000) state.SkipWithError("not 135,000 sensor_mag samples");
  state.SetItemsProcessed(state.iterations() * 135000);
  state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(bytes.size()));
}
BENCHMARK(BM_ReadULogPaperSizedFromMemory)->Unit(benchmark::kMillisecond);

}  // namespace
