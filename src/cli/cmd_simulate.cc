// magcal simulate [sensor and experiment options] -o FILE.csv
#include <memory>
#include <sstream>

#include "cli/commands.h"
#include "cli/io.h"
#include "magcal/csv.h"
#include "magcal/simulator.h"

namespace magcal::cli {
namespace {
template <int N>
Eigen::Matrix<double, N, 1> ToVector(const std::vector<double>& v,
                                     const char* name) {
  if (v.empty()) return Eigen::Matrix<double, N, 1>::Zero();
  if (static_cast<int>(v.size()) == 1) {
    return Eigen::Matrix<double, N, 1>::Constant(v[0]);
  }
  if (static_cast<int>(v.size()) != N) {
    throw CLI::ValidationError(name, "expected 1 or " + std::to_string(N) +
                                         " comma-separated values");
  }
  return Eigen::Map<const Eigen::Matrix<double, N, 1>>(v.data());
}
}  // namespace

Runner AddSimulateCommand(CLI::App& app) {
  struct Args {
    std::string output;
    std::vector<double> matrix, scale, offset, noise, k2, k3;
    int free_count = 0;
    int digits = 17;
    SimulatorOptions sim;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "Simulate the turntable test (docs/MATH.md section 2) or free rotation and "
      "write the raw samples as CSV");
  cmd->add_option("-o,--output", args->output, "Output CSV ('-' = stdout)")
      ->required();
  cmd->add_option("--matrix", args->matrix,
                  "Sensor matrix W, 9 values row-major (b = W B + o)")
      ->delimiter(',');
  cmd->add_option("--scale", args->scale,
                  "Diagonal of W (1 or 3 values), when --matrix is not given")
      ->delimiter(',');
  cmd->add_option("--offset", args->offset, "Offset o (3 values)")->delimiter(',');
  cmd->add_option("--noise", args->noise,
                  "White noise per sample, 1 sigma (1 or 3 values)")
      ->delimiter(',');
  cmd->add_option("--k2", args->k2, "Quadratic nonlinearity per channel")
      ->delimiter(',');
  cmd->add_option("--k3", args->k3, "Cubic nonlinearity per channel")
      ->delimiter(',');
  cmd->add_option("--field", args->sim.field.magnitude, "Field magnitude")
      ->capture_default_str();
  cmd->add_option("--inclination", args->sim.field.inclination_deg,
                  "Field inclination, deg")
      ->capture_default_str();
  cmd->add_option("--azimuth", args->sim.field.axis_azimuth_deg,
                  "Azimuth of the turntable axis from magnetic north, deg "
                  "(90 = east-west)")
      ->capture_default_str();
  cmd->add_option("--sweeps", args->sim.sweeps, "Sweeps to run, e.g. xyz")
      ->capture_default_str();
  cmd->add_option("--sweep-deg", args->sim.sweep_deg, "Length of each sweep, deg")
      ->capture_default_str();
  cmd->add_option("--step-deg", args->sim.step_deg, "Angle step, deg")
      ->capture_default_str();
  cmd->add_option("--samples-per-step", args->sim.samples_per_step,
                  "Samples at each step")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--free", args->free_count,
                  "Simulate free rotation with this many samples instead")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--seed", args->sim.seed, "Random seed")->capture_default_str();
  cmd->add_option("--digits", args->digits,
                  "Significant digits of the readings (17 = exact)")
      ->capture_default_str()
      ->check(CLI::Range(1, 17));
  return [args]() {
    SimulatorOptions sim = args->sim;
    if (!args->matrix.empty()) {
      if (args->matrix.size() != 9) {
        throw CLI::ValidationError("--matrix", "expected 9 values");
      }
      sim.sensor.w = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
          args->matrix.data());
    } else if (!args->scale.empty()) {
      sim.sensor.w = ToVector<3>(args->scale, "--scale").asDiagonal();
    }
    sim.sensor.offset = ToVector<3>(args->offset, "--offset");
    sim.sensor.noise = ToVector<3>(args->noise, "--noise");
    sim.sensor.k2 = ToVector<3>(args->k2, "--k2");
    sim.sensor.k3 = ToVector<3>(args->k3, "--k3");
    sim.keep_samples = true;
    const Dataset data =
        args->free_count > 0
            ? SimulateFreeRotation(sim.sensor, sim.field.magnitude,
                                   args->free_count, sim.seed)
            : SimulateTurntable(sim);
    std::ostringstream out;
    WriteSamplesCsv(out, data.samples, args->digits);
    WriteFileAtomic(args->output, out.str());
    return 0;
  };
}

}  // namespace magcal::cli
