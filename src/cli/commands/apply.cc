// magcal apply CAL.json IN -o OUT.csv: the calibrated field of every row.
#include <cmath>
#include <cstdio>
#include <iostream>

#include "cli/commands/calibration_file.h"
#include "cli/commands/commands.h"
#include "cli/input.h"
#include "cli/io.h"
#include "cli/progress.h"
#include "magcal/csv.h"
#include "magcal/error.h"

namespace magcal::cli {
namespace {

struct ApplyArgs {
  std::string calibration_file;
  std::string input;
  std::string output;
  bool quiet = false;
  int instance = 0;
  InputOptions input_options;
};

void AddApplyCommandOptions(CLI::App* cmd, ApplyArgs* args) {
  cmd->add_option("calibration", args->calibration_file,
                  "The calibration: JSON of magcal calibrate --json (or of "
                  "magcal export --format json)")
      ->required();
  cmd->add_option("input", args->input, "The recording to calibrate")->required();
  cmd->add_option("-o,--output", args->output,
                  "The calibrated CSV ('-' = standard output)")
      ->required();
  cmd->add_flag("-q,--quiet", args->quiet, "No progress on standard error");
  cmd->add_option("--instance", args->instance,
                  "A log's magnetometer series, by the index calibrate --list shows")
      ->capture_default_str();
  AddInputOptions(cmd, &args->input_options);
}

// Writes the rows: t_s where the input has time stamps, sweep and angle
// where it has them, then Bx,By,Bz and |B| (17 significant digits).
class CalibratedWriter {
 public:
  CalibratedWriter(std::ostream& out, const Calibration& c) : out_(out), c_(c) {}
  void Write(const Sample& s) {
    if (!started_) {
      times_ = std::isfinite(s.t_s);
      labels_ = s.sweep != Sweep::kNone && std::isfinite(s.angle_deg);
      out_ << (times_ ? "t_s," : "") << (labels_ ? "sweep,angle_deg," : "")
           << "Bx,By,Bz,|B|\n";
      started_ = true;
    }
    const Eigen::Vector3d b = c_.Apply(s.b);
    char buf[256];
    int n = 0;
    if (times_) n += std::snprintf(buf + n, sizeof buf - n, "%.17g,", s.t_s);
    if (labels_) {
      n += std::snprintf(buf + n, sizeof buf - n, "%s,%.17g,", ToString(s.sweep),
                         s.angle_deg);
    }
    std::snprintf(buf + n, sizeof buf - n, "%.17g,%.17g,%.17g,%.17g\n", b(0), b(1),
                  b(2), b.norm());
    out_ << buf;
  }

 private:
  std::ostream& out_;
  const Calibration& c_;
  bool started_ = false;
  bool times_ = false;
  bool labels_ = false;
};

int RunApplyCommand(const ApplyArgs& args) {
  RefuseOverwritingInputs({args.calibration_file, args.input},
                          {{"--output", args.output}});
  const CalibrationFile f = ReadCalibrationFile(args.calibration_file);
  if (f.method == "planar") {
    std::cerr << "apply: " << args.calibration_file
              << " is a planar calibration, valid for the attitude recorded "
                 "(level)\n";
  }
  if (f.has_current_compensation) {
    // Not built: the battery's current beside each row.
    std::cerr << "apply: " << args.calibration_file
              << " holds a battery current's field per ampere, which apply "
                 "does not take out: a reading at current I calibrates to M "
                 "(b - o) with an error of M k I\n";
  }
  ReadOptions read = args.input_options.Resolve();
  read.binning = Binning::kOff;
  AtomicFileWriter writer(args.output);
  CalibratedWriter rows(writer.stream(), f.calibration);
  Progress progress("apply: rows", ProgressWanted(args.quiet));
  std::size_t count = 0;
  const auto write = [&](const Sample& s, std::size_t) {
    rows.Write(s);
    if ((++count & 0xFFFF) == 0) {
      writer.ThrowIfFailed();
      progress.Update(static_cast<double>(count), 0.0);
    }
  };
  Dataset header;
  if (DetectLogFormat(args.input) != LogFormat::kNotALog) {
    // A log is read whole (its size bounds the memory), then written.
    header = ReadInput(args.input, read, args.instance);
    for (const Sample& s : header.samples) write(s, 0);
  } else {
    header = ForEachCsvRow(args.input, read, write);
  }
  progress.Finish();
  if (f.units != FieldUnits::kRaw && header.units != FieldUnits::kRaw &&
      f.units != header.units) {
    throw InputError(args.input, 0, 0,
                     std::string("its readings are in ") + ToString(header.units) +
                         " but the calibration was made from readings in " +
                         ToString(f.units) + ": expected the same units");
  }
  writer.Commit();
  if (!args.quiet) {
    std::cerr << "apply: " << count << " rows calibrated"
              << (f.field_given ? std::string(", the field in ") + ToString(f.units)
                                : std::string(", the field relative (|B| about 1 from calibrate, the "
                                              "sensor's mean scale from export): "
                                              "no field magnitude was given"))
              << "\n";
  }
  return 0;
}

}  // namespace

Runner AddApplyCommand(CLI::App& app) {
  return AddCommand<ApplyArgs>(
      app, "apply",
      "Apply a calibration (magcal calibrate --json) to every row of a "
      "recording: Bx,By,Bz,|B|",
      AddApplyCommandOptions, RunApplyCommand);
}

}  // namespace magcal::cli
