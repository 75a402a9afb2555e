// The magcal program's subcommands. Each Add*Command registers a subcommand
// on the app and returns the function that runs it after parsing; the
// function returns the exit status: 0 with a usable calibration (or for
// commands that calibrate nothing), 1 bad input, 2 usage, 3 the input was
// read but does not determine a calibration (calibrate, report: the JSON
// and the report are still written and say why). Usage errors are CLI11's;
// InputError and other exceptions are caught in main.
#ifndef MAGCAL_CLI_COMMANDS_COMMANDS_H_
#define MAGCAL_CLI_COMMANDS_COMMANDS_H_

#include <chrono>
#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli/calibrate.h"
#include "cli/report/html_report.h"
#include "cli/io.h"
#include "magcal/firmware_export.h"

namespace magcal::cli {

using Runner = std::function<int()>;

// Exit status: the input was read but determines no calibration.
constexpr int kExitNoCalibration = 3;

Runner AddAllanCommand(CLI::App& app);
Runner AddCalibrateCommand(CLI::App& app);
Runner AddSimulateCommand(CLI::App& app);
Runner AddReportCommand(CLI::App& app);
Runner AddExportCommand(CLI::App& app);
Runner AddApplyCommand(CLI::App& app);
Runner AddBatchCommand(CLI::App& app);
Runner AddImuCommand(CLI::App& app);
Runner AddFieldCommand(CLI::App& app);

// The export options of `export` (--format, required; --instance) and
// `calibrate` (--export FORMAT; --export-instance): the format and the
// firmware's sensor slot.
struct ExportCommandOptions {
  ExportOptions options;
  bool given = false;  // the format option was given
  std::string instance_option = "--instance";  // its name, for messages
  bool instance_given = false;                 // the instance option was given
};
void AddExportOptions(CLI::App* cmd, ExportCommandOptions* options,
                      const std::string& format_option,
                      const std::string& instance_option);
// What the export of the chosen calibration `c` of readings in `units`
// from `source` holds.
ExportInput ExportInputOf(const ChosenCalibration& c, FieldUnits units,
                          const std::string& source);
// The export of `input` in memory, before any output is written. The
// export's std::invalid_argument (units not known, an instance out of range)
// becomes a CLI::ValidationError (exit status 2) naming --units or the
// instance option.
ExportResult RenderExport(const ExportInput& input, const ExportCommandOptions& options);
// Writes the rendered export `r` of `input` to `path` ("-" = standard
// output) through WriteFileAtomic, its warnings to standard error.
void WriteExport(const ExportResult& r, const ExportInput& input,
                 const ExportCommandOptions& options, const std::string& path);

// Registers the subcommand `name` whose command line fills an Args
// (`add_options` registers the options) and returns the runner that calls
// `run` on it.
template <typename Args>
Runner AddCommand(CLI::App& app, const std::string& name,
                  const std::string& description,
                  void (*add_options)(CLI::App*, Args*),
                  int (*run)(const Args&)) {
  auto args = std::make_shared<Args>();
  add_options(app.add_subcommand(name, description), args.get());
  return [args, run]() { return run(*args); };
}

// The command-line options of a report (`magcal report`, `calibrate
// --report`).
struct ReportCommandOptions {
  std::string static_file;
  double rate_hz = 0.0;
  std::string gnuplot = "gnuplot";
};

// Reads the static record of --static/--rate, if any, into
// options->static_record and options->static_rate_hz (before Calibrate).
// Throws CLI::ValidationError for --static without --rate.
void ReadStaticRecord(const ReportCommandOptions& report, const ReadOptions& read,
                      CalibrateOptions* options);

// What a run of calibrate gives its report beyond the pipeline's results.
struct ReportContext {
  // The slot of the log's compass in its firmware's format, for the
  // report's parameter file of that firmware (null: slot 0).
  const ExportOptions* firmware = nullptr;
  // With --static-detect, the recording and its still intervals, for their
  // figure (null: none).
  const StillRecording* still = nullptr;
  // The battery current's field in the parameter files, as the run's export
  // has it (ExportInput's fields of that name: k where applied, zeros where
  // a stored compensation is replaced).
  bool has_current_compensation = false;
  Eigen::Vector3d current_per_amp = Eigen::Vector3d::Zero();
  int current_compensation_type = 2;
};

// Writes the report and prints where to; with `show_progress`, a progress
// line while the figures are drawn (cli/progress.h). `json`: the run's JSON
// for result.json (null: the pipeline's own, ToJson); the mounting rotation
// found (its mounting.export_rotation) goes into the PX4 file.
ReportFiles RunReport(const Dataset& data, const CalibrateResults& results,
                      const std::string& dir,
                      const ReportCommandOptions& options,
                      bool show_progress = false,
                      const nlohmann::json* json = nullptr,
                      const ReportContext& context = {});

// The joint fit's options (`magcal imu`, `calibrate --method imu`): the
// accelerometer's columns, units and sign, the pointing axis and its rolls.
struct ImuCliOptions {
  std::vector<std::string> accel_columns = {"ax", "ay", "az"};
  // --gravity: |g| in the accelerometer's units; 0: by --accel-units, else
  // 1 (g) for a CSV file and 9.80665 for a log (m/s^2).
  double gravity = 0.0;
  std::string accel_units;  // --accel-units: "g" or "m/s2" (sets gravity)
  int accel_sign = 1;
  std::string accel_axes;  // --accel-axes: "+y+x-z"; "": the identity
  std::string axis;        // --axis: "+y", ...
  std::string rolls;       // --rolls: "9-16,17-24", 1-based pose numbers
  // Registered by calibrate's input options (and imu's): a log's
  // magnetometer series, and the still intervals of a recording as poses.
  int instance = 0;
  bool static_detect = false;
  bool list = false;
  // --accel-instance: a log's accelerometer series, by the index --list
  // shows; -1: the first (a raw sensor's where the log has one).
  int accel_instance = -1;
  // --location, --date: the field from the World Magnetic Model
  // (cli/location.h), registered with the recording's options.
  std::string location, date;
};
// m/s^2 per accelerometer unit, for the firmware exports: by `units` ("g",
// "m/s2") where given, else by |g| in the readings' units: below 3, g
// (9.80665), else m/s^2 (1).
double AccelMs2PerUnit(const std::string& units, double gravity);
// Registers --accel-columns, --gravity, --accel-units, --accel-sign,
// --accel-axes, --accel-instance, --axis and --rolls.
void AddImuCliOptions(CLI::App* cmd, ImuCliOptions* options);
// Registers --instance, --static-detect, --list, --location and --date into
// `options` (for `magcal imu`; calibrate registers its own, shared with the
// pipeline).
void AddImuRecordingOptions(CLI::App* cmd, ImuCliOptions* options);
// The joint fit of `file` (read with `input`: cli/commands/imu_input.h)
// under `field`
// (0: relative), its JSON to `json_path`, unless `quiet` its text report,
// and with export_options.given the export to `export_path` (the
// magnetometer into the body and the accelerometer); the exit status (0,
// or 3 where the poses do not determine it: no export written).
int RunImuFit(const std::string& file, const InputOptions& input, double field,
              const ImuCliOptions& options, const std::string& json_path,
              bool quiet, const ExportCommandOptions& export_options,
              const std::string& export_path, const std::string& report_dir,
              const std::string& gnuplot);

// What `calibrate` and `report` share: the input file and how to read it,
// the report's options (the static record among them) and the estimators'.
struct CalibrateInput {
  std::string file;
  InputOptions input_options;
  ReportCommandOptions report;
  std::string static_columns;  // --static-columns: "mx,my,mz"
  // --static-detect: a hand-held static test; the recording's static
  // intervals (magcal/static_detect.h) are calibrated, not its samples.
  bool static_detect = false;
  CalibrateOptions options;
  // A flight log's magnetometer series (--instance; the index --list
  // shows), or with all_instances (--instance all; the default for a log of
  // several compasses) every compass, each calibrated and exported to the
  // slot its device ID owns.
  int instance = 0;
  bool all_instances = false;
  bool instance_given = false;
  // --list: print what the input holds (cli/input.h ListInput), calibrate
  // nothing.
  bool list = false;
  // --timings: the wall time of each stage, and of the process since main
  // started, to standard error (PrintTimings).
  bool timings = false;
  // --method imu: the joint fit with the accelerometer (cli/commands/imu.h)
  // instead of the pipeline.
  bool imu = false;
  // --location LAT,LON[,KM] and --date: where and when the field F is taken
  // from the World Magnetic Model (cli/location.h); a log's GPS gives them
  // where these are not given, --field overrides both.
  std::string location, date;
  // --current-compensation auto|on|off: the field that follows a log's
  // battery current (cli/commands/current_check.h).
  std::string current_compensation = "auto";
  // --model planar: the 2-D calibration (cli/commands/planar.cc) instead of
  // the pipeline.
  bool planar = false;
};
// Registers FILE and the input, report and calibrate options on `cmd`.
void AddCalibrateInputOptions(CLI::App* cmd, CalibrateInput* input);

// Where `calibrate` and `report` write: the JSON (--json; "-" = standard
// output), the report folder (under the option `report_option`) and, with
// `print_report`, the text report.
struct CalibrateOutputs {
  std::string json_path;
  std::string report_dir;
  std::string report_option;  // "--report", "--output"
  bool print_report = false;
  // calibrate --export FORMAT [--export-file PATH]: the calibration in a
  // firmware's form too (none without a calibration).
  ExportCommandOptions export_options;
  std::string export_path = "-";
  // --quiet: no progress line on standard error either.
  bool quiet_progress = false;
};

// Throws CLI::ValidationError (--model) for the offset_only model without
// the field magnitude (--field).
void RequireFieldForOffsetOnly(const CalibrateOptions& options);

// With --list, prints ListInput to standard output and returns 0. Else
// refuses outputs that name an input (RefuseOverwritingInputs), reads the
// input (a CSV file or a flight log, cli/input.h ReadInput) and, with a report folder, the static record (ReadStaticRecord: its
// sample rate is --rate, else estimated from its t_s column;
// CLI::ValidationError when it has neither), calibrates, then writes the
// report, the JSON and the text report asked for. Returns the exit status:
// 0 with a usable calibration, else kExitNoCalibration.
int CalibrateAndWrite(const CalibrateInput& input,
                      const CalibrateOutputs& outputs);

// The time main started (set there), for the total of --timings.
std::chrono::steady_clock::time_point& MainStart();
// --timings: each stage ("timings: STAGE 1.234 ms", in the order run), then
// "timings: stages 5.678 ms, total 9.876 ms" (their sum, and the wall time
// since MainStart()) to `out`.
void PrintTimings(const std::vector<std::pair<std::string, double>>& timings,
                  std::ostream& out);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_COMMANDS_COMMANDS_H_
