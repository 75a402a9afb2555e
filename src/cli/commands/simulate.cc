// magcal simulate [sensor and experiment options] -o FILE.csv
#include "cli/commands/simulate.h"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>

#include "cli/commands/commands.h"
#include "cli/io.h"
#include "cli/location.h"
#include "cli/progress.h"
#include "magcal/csv.h"
#include "magcal/flight_log.h"
#include "magcal/mounting.h"
#include "magcal/simulator.h"

namespace magcal::cli {
namespace {

// The sensor model of eq 1 with its nonlinearity and noise: W, o, k2, k3.
void AddSensorOptions(CLI::App* cmd, SimulateArgs* args) {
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
}

// The field and the turntable experiment of docs/MATH.md section 2 (or free
// rotation), the random seed and the digits written.
void AddExperimentOptions(CLI::App* cmd, SimulateArgs* args) {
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
  args->hand_held.positions = 0;
  cmd->add_option("--hand-held", args->hand_held.positions,
                  "Simulate a hand-held static test with this many random "
                  "orientations instead (t_s,bx,by,bz; for calibrate "
                  "--static-detect)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--hold", args->hand_held.samples_per_position,
                  "Hand-held: samples held still in each orientation")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--move", args->hand_held.transition_samples,
                  "Hand-held: samples of each smooth move between orientations")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--rate", args->hand_held.rate_hz, "Hand-held: sample rate, Hz")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--seed", args->sim.seed, "Random seed")->capture_default_str();
  cmd->add_option("--digits", args->digits,
                  "Significant digits of the readings (17 = exact)")
      ->capture_default_str()
      ->check(CLI::Range(1, 17));
}

// The simulator's options with the sensor of the command line; throws
// CLI::ValidationError for a vector of the wrong length.
SimulatorOptions SimulatorFromArgs(const SimulateArgs& args) {
  SimulatorOptions sim = args.sim;
  if (!args.matrix.empty()) {
    if (args.matrix.size() != 9) {
      throw CLI::ValidationError("--matrix", "expected 9 values");
    }
    sim.sensor.w = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
        args.matrix.data());
  } else if (!args.scale.empty()) {
    sim.sensor.w = ToVector<3>(args.scale, "--scale").asDiagonal();
  }
  sim.sensor.offset = ToVector<3>(args.offset, "--offset");
  sim.sensor.noise = ToVector<3>(args.noise, "--noise");
  sim.sensor.k2 = ToVector<3>(args.k2, "--k2");
  sim.sensor.k3 = ToVector<3>(args.k3, "--k3");
  return sim;
}

// The CSV rows of simulated samples streamed to an output (AtomicFileWriter),
// which is opened at the first sample: options the simulator refuses are
// reported before the output is touched.
// With `ulog`, a PX4 ULog (ULogWriter: sensor_mag, the readings as gauss)
// instead of CSV.
class StreamedSamplesCsv {
 public:
  StreamedSamplesCsv(const std::string& path, int digits, bool ulog = false,
                     std::optional<GpsFix> gps = std::nullopt)
      : path_(path), digits_(digits), ulog_(ulog), gps_(gps) {}
  void Write(const Sample& sample) {
    Open();
    if (ulog_) {
      log_->Write(sample);
    } else {
      rows_->Write(sample);
    }
    file_->ThrowIfFailed();
  }
  // The header if there were no samples, then the file renamed into place.
  void Commit() {
    Open();
    if (rows_) rows_->Finish();
    file_->Commit();
  }

 private:
  void Open() {
    if (file_) return;
    file_.emplace(path_);
    if (ulog_) {
      log_.emplace(file_->stream(),
                   std::vector<std::pair<std::string, float>>{}, 100.0, false,
                   gps_.has_value());
      if (gps_) log_->WriteGps(*gps_);
    } else {
      rows_.emplace(file_->stream(), digits_);
    }
  }
  std::string path_;
  int digits_;
  bool ulog_;
  std::optional<GpsFix> gps_;
  std::optional<AtomicFileWriter> file_;  // before rows_, which writes to it
  std::optional<SampleCsvWriter> rows_;
  std::optional<ULogWriter> log_;
};

// The simulated samples, written to the output as they are drawn (memory
// does not grow with the number of samples).
// The GNSS fix of --location and --date (a 3-D fix at the log's start),
// and the field there: F in gauss (the ULog's units) and the inclination,
// each unless given.
std::optional<GpsFix> GpsOf(const SimulateArgs& args, SimulatorOptions* sim,
                            double* declination_deg) {
  if (args.location.empty()) {
    if (!args.date.empty()) {
      throw CLI::ValidationError("--date", "needs --location");
    }
    return std::nullopt;
  }
  if (!args.ulog && !args.dataflash) {
    throw CLI::ValidationError(
        "--location",
        "needs --ulog or --dataflash: the fix is a log's "
        "vehicle_gps_position or GPS message");
  }
  const GeoPosition where = ParseLocation(args.location);
  std::string label;
  const double year = ParseDate(args.date, &label);
  const EarthField earth = ModelFieldAt(where, year);
  const bool given_field =
      args.cmd != nullptr && args.cmd->count("--field") > 0;
  const bool given_dip =
      args.cmd != nullptr && args.cmd->count("--inclination") > 0;
  if (!given_field) sim->field.magnitude = earth.total_nt * 1e-5;
  if (!given_dip) sim->field.inclination_deg = earth.inclination_deg;
  *declination_deg = earth.declination_deg;
  GpsFix fix;
  fix.t_s = 0.0;
  fix.latitude_deg = where.latitude_deg;
  fix.longitude_deg = where.longitude_deg;
  fix.height_km = where.height_km;
  fix.height_above_ellipsoid = true;
  fix.utc_year = year;
  fix.fix_type = 3;
  return fix;
}

int RunSimulate(const SimulateArgs& args) {
  SimulatorOptions sim = SimulatorFromArgs(args);
  double declination_deg = 0.0;
  const std::optional<GpsFix> gps = GpsOf(args, &sim, &declination_deg);
  if (args.compasses > 1 || args.dataflash || !args.rotations.empty() ||
      args.current_max_a > 0.0)
    return SimulateVehicle(args, sim, gps, declination_deg);
  if (args.hand_held.positions > 0) {
    // The hand-held recording, streamed with its time stamps.
    HandHeldOptions h = args.hand_held;
    h.sensor = sim.sensor;
    h.field_magnitude = sim.field.magnitude;
    h.seed = sim.seed;
    if (args.ulog) {
      StreamedSamplesCsv log(args.output, args.digits, true, gps);
      SimulateHandHeldSamples(h, [&log](const Sample& s) { log.Write(s); });
      log.Commit();
      return 0;
    }
    AtomicFileWriter file(args.output);
    file.stream() << "t_s,bx,by,bz\n";
    char buf[256];
    SimulateHandHeldSamples(h, [&](const Sample& s) {
      std::snprintf(buf, sizeof buf, "%.17g,%.*g,%.*g,%.*g\n", s.t_s, args.digits, s.b(0),
                    args.digits, s.b(1), args.digits, s.b(2));
      file.stream() << buf;
    });
    file.ThrowIfFailed();
    file.Commit();
    return 0;
  }
  if (args.ulog && args.free_count <= 0) {
    throw CLI::ValidationError(
        "--ulog", "a ULog holds the field alone: use it with --free N or "
                  "--hand-held N (the turntable's sweeps and angles need CSV)");
  }
  StreamedSamplesCsv out(args.output, args.digits, args.ulog, gps);
  // The rows to come, for the progress line.
  const double steps_per_sweep =
      std::floor(sim.sweep_deg / sim.step_deg + 1e-9) + (sim.repeat_end_point ? 1 : 0);
  const double total =
      args.free_count > 0
          ? static_cast<double>(args.free_count)
          : static_cast<double>(sim.sweeps.size()) * steps_per_sweep * sim.samples_per_step;
  Progress progress("simulate: rows", ProgressWanted(args.quiet));
  double rows = 0;
  const SampleSink sink = [&](const Sample& s) {
    out.Write(s);
    if ((static_cast<long long>(++rows) & 0xFFFF) == 0) progress.Update(rows, total);
  };
  if (args.free_count > 0) {
    SimulateFreeRotationSamples(sim.sensor, sim.field.magnitude,
                                args.free_count, sim.seed, sink);
  } else {
    SimulateTurntableSamples(sim, sink);
  }
  progress.Finish();
  out.Commit();
  return 0;
}

void AddSimulateOptions(CLI::App* cmd, SimulateArgs* args) {
  cmd->add_option("-o,--output", args->output, "Output CSV ('-' = stdout)")
      ->required();
  cmd->add_flag("-q,--quiet", args->quiet, "No progress on standard error");
  cmd->add_flag("--ulog", args->ulog,
                "Write a PX4 ULog (topic sensor_mag, the readings taken as "
                "gauss) instead of CSV: with --free or --hand-held");
  cmd->add_flag("--dataflash", args->dataflash,
                "Write an ArduPilot DataFlash log (MAG in milligauss, the "
                "readings taken as gauss) instead of CSV: with --free");
  cmd->add_option("--compasses", args->compasses,
                  "With --ulog or --dataflash, and --free: a vehicle of N "
                  "compasses (1-4; ArduPilot 1-3) turned together, log "
                  "instances 0..N-1 with device IDs stored in the slots in "
                  "the reverse order; compass 0 the sensor of the options, "
                  "compass k W (I + k E), o + k F d (docs/cli.md)")
      ->check(CLI::Range(1, 4))
      ->capture_default_str();
  cmd->add_option("--rotations", args->rotations,
                  "With --ulog or --dataflash and --free: each compass's "
                  "mounting, an id of the log's firmware's rotation enum (PX4 "
                  "CAL_MAGn_ROT 0-47, ArduPilot COMPASS_ORIENT 0-41), one a "
                  "compass; the attitudes then tumble a vehicle with its "
                  "accelerometer logged, and the parameters say 0 (none)")
      ->delimiter(',');
  cmd->add_option("--current", args->current_max_a,
                  "With --ulog or --dataflash and --free: the battery's "
                  "current logged (PX4 battery_status, ArduPilot BAT), "
                  "swinging between 0 and MAX_A A (docs/cli.md)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--current-interference", args->current_interference,
                  "With --current: X,Y,Z, the field compass 0 reads per "
                  "ampere (units of --field per A, its sensor axes); compass "
                  "k reads 1/(k+1) of it")
      ->delimiter(',')
      ->expected(3);
  cmd->add_option("--location", args->location,
                  "With --ulog: LAT,LON[,HEIGHT_KM], a GNSS fix there in the "
                  "log (vehicle_gps_position), and the field there from the "
                  "World Magnetic Model (in gauss) unless --field or "
                  "--inclination is given");
  cmd->add_option("--date", args->date,
                  "With --location: the fix's UTC day, YYYY-MM-DD or a "
                  "decimal year (default today)");
  AddSensorOptions(cmd, args);
  AddExperimentOptions(cmd, args);
  args->cmd = cmd;
}

}  // namespace

Runner AddSimulateCommand(CLI::App& app) {
  return AddCommand<SimulateArgs>(
      app, "simulate",
      "Simulate the turntable test (docs/MATH.md section 2) or free rotation "
      "and write the raw samples as CSV",
      AddSimulateOptions, RunSimulate);
}

}  // namespace magcal::cli
