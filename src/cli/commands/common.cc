// What `calibrate` and `report` share: input, static record and report.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>

#include "cli/calibrate.h"
#include "cli/commands/calibration_file.h"
#include "cli/commands/commands.h"
#include "cli/commands/mounting_check.h"
#include "cli/input.h"
#include "cli/location.h"
#include "cli/progress.h"
#include "cli/views/json_view.h"
#include "magcal/csv.h"
#include "magcal/error.h"
#include "magcal/flight_log.h"
#include "magcal/static_detect.h"

namespace magcal::cli {
namespace {

// The report options of `report` and `calibrate --report`, the static
// record's among them.
void AddReportOptions(CLI::App* cmd, CalibrateInput* input) {
  ReportCommandOptions* o = &input->report;
  cmd->add_option("--static", o->static_file,
                  "A static record (bx,by,bz[,t_s]) for the Allan deviation "
                  "figure");
  cmd->add_option("--static-columns", input->static_columns,
                  "Names of the static record's three field columns "
                  "(default: those of --columns)");
  cmd->add_option("--rate", o->rate_hz,
                  "Sample rate of the static record, Hz (default: estimated "
                  "from its t_s column)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--gnuplot", o->gnuplot, "The gnuplot program")
      ->capture_default_str();
}

// How to read the static record: as the input (`read`) but with the field
// columns of --static-columns where given.
ReadOptions StaticReadOptions(const CalibrateInput& input,
                              const ReadOptions& read) {
  ReadOptions r = read;
  if (!input.static_columns.empty()) {
    r.field_columns =
        ParseColumnNames(input.static_columns, "--static-columns");
  }
  return r;
}

// --static-detect: the static intervals of the recording `data`
// (DetectStaticIntervals, default options), their summary on standard
// error, and the dataset of their means to calibrate. Needs every sample in
// order: free rotation, not decimated.
Dataset DetectPositions(const Dataset& data, const std::string& path,
                        StaticDetection* detection) {
  if (data.kind == DataKind::kTurntable) {
    throw CLI::ValidationError(
        "--static-detect", data.source + " is turntable data (sweep and angle columns): its "
                                         "steps are its positions already");
  }
  if (data.samples.size() != data.SampleCount()) {
    throw CLI::ValidationError(
        "--static-detect", "needs every sample of " + data.source + " in order, and the file (" +
                               std::to_string(data.SampleCount()) +
                               " rows) was read binned: give --bin off");
  }
  // A log's accelerometer, where it has one: an interval must be still in
  // both (imu_tk's detector works on the accelerometer alone).
  std::string accel_name;
  const std::vector<Eigen::Vector3d> accel = AccelerometerAt(path, data, &accel_name);
  if (!accel.empty()) {
    std::cerr << "static-detect: " << data.source << ": with the accelerometer "
              << accel_name << "\n";
  }
  try {
    *detection = DetectStaticIntervals(data.samples, accel.empty() ? nullptr : &accel);
  } catch (const std::invalid_argument& e) {
    throw CLI::ValidationError("--static-detect", data.source + ": " + e.what());
  }
  std::cerr << "static-detect: " << data.source << ": " << detection->summary << "\n";
  return StaticDataset(data, *detection);
}

// The wall time of the stages of CalibrateAndWrite, in the order run.
class StageTimer {
 public:
  using Clock = std::chrono::steady_clock;
  // Records the time since the last Lap (or the construction) as `stage`.
  void Lap(const std::string& stage) {
    const Clock::time_point now = Clock::now();
    timings_.emplace_back(stage, std::chrono::duration<double>(now - last_).count());
    last_ = now;
  }
  // Records the stages `inner` took (measured inside them) in place of the
  // time since the last Lap, which they account for.
  void Add(const std::vector<std::pair<std::string, double>>& inner) {
    timings_.insert(timings_.end(), inner.begin(), inner.end());
    last_ = Clock::now();
  }
  const std::vector<std::pair<std::string, double>>& timings() const { return timings_; }

 private:
  Clock::time_point last_ = Clock::now();
  std::vector<std::pair<std::string, double>> timings_;
};

}  // namespace

std::chrono::steady_clock::time_point& MainStart() {
  // Until main sets it: the first call (static initialization of this file
  // at the latest).
  static std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  return start;
}

void PrintTimings(const std::vector<std::pair<std::string, double>>& timings,
                  std::ostream& out) {
  const double total =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - MainStart()).count();
  double sum = 0.0;
  char line[160];
  for (const auto& [stage, seconds] : timings) {
    std::snprintf(line, sizeof line, "timings: %s %.3f ms\n", stage.c_str(), 1e3 * seconds);
    out << line;
    sum += seconds;
  }
  std::snprintf(line, sizeof line, "timings: stages %.3f ms, total %.3f ms\n", 1e3 * sum,
                1e3 * total);
  out << line;
}

void AddCalibrateInputOptions(CLI::App* cmd, CalibrateInput* input) {
  cmd->add_option("file", input->file,
                  "Input CSV file, or a PX4 ULog or ArduPilot DataFlash log")
      ->required();
  AddInputOptions(cmd, &input->input_options);
  cmd->add_option_function<std::string>(
         "--instance",
         [input](const std::string& text) {
           input->instance_given = true;
           input->all_instances = text == "all";
           if (!input->all_instances) input->instance = std::stoi(text);
         },
         "A log's magnetometer series, by the index --list shows, or 'all': "
         "every compass (the default for a log of several), each reported "
         "with its device ID and exported to the slot that ID owns")
      ->check(CLI::Validator(
          [](std::string& text) {
            if (text == "all") return std::string();
            if (!text.empty() && text.size() < 6 &&
                text.find_first_not_of("0123456789") == std::string::npos)
              return std::string();
            return "'" + text + "' is neither 'all' nor an index 0, 1, ...";
          },
          "N|all"))
      ->option_text("N|all");
  cmd->add_flag("--list", input->list,
                "Print the input's series, topics and magnetometer "
                "parameters, and calibrate nothing");
  AddReportOptions(cmd, input);
  AddCalibrateOptions(cmd, &input->options, &input->imu);
  cmd->add_flag("--static-detect", input->static_detect,
                "A hand-held static test: find the recording's static intervals "
                "(moving variance against the record's quiet level) and calibrate "
                "their means, weighted by their standard errors; the intervals "
                "found go to standard error and the JSON (static_detect)");
  AddLocationOptions(cmd, &input->location, &input->date);
  cmd->add_flag("--timings", input->timings,
                "Print the wall time of each stage (read, each estimator, "
                "diagnostics, rendering, writing) and of the whole process to "
                "standard error");
}

void ReadStaticRecord(const ReportCommandOptions& o, const ReadOptions& read,
                      CalibrateOptions* options) {
  if (o.static_file.empty()) return;
  ReadOptions r = read;
  r.skip_rows = 0;
  r.binning = Binning::kOff;  // the Allan deviation needs every sample
  const Dataset record = ReadCsv(o.static_file, r);
  double rate_hz = o.rate_hz;
  std::string rate_note;
  if (!(rate_hz > 0) &&
      !RateFromTimeStamps(record.samples, &rate_hz, &rate_note)) {
    throw CLI::ValidationError(
        "--static", "needs --rate HZ: " + o.static_file + " has no " +
                        read.time_column +
                        " column to estimate the sample rate from");
  }
  if (!rate_note.empty()) {
    std::cerr << "report: static record " << o.static_file << ": "
              << rate_note << "\n";
  }
  for (const Sample& s : record.samples) options->static_record.push_back(s.b);
  for (const Step& s : record.steps) options->static_record.push_back(s.mean);
  options->static_rate_hz = rate_hz;
}

ExportInput ExportInputOf(const ChosenCalibration& c, FieldUnits units,
                          const std::string& source) {
  // The same as the calibration written to a file and read back.
  const CalibrationFile file{c.calibration,      units,
                             c.field_magnitude,  c.field_given,
                             ToString(c.method), source};
  return file.ToExportInput();
}

void RequireFieldForOffsetOnly(const CalibrateOptions& options) {
  if (options.fit.model == FitModel::kOffsetOnly && !(options.field_magnitude > 0.0)) {
    throw CLI::ValidationError(
        "--model",
        "offset_only holds M = I, the readings in the field's units, "
        "and needs the field they should have: give --field F (or "
        "--location, or a log with GPS)");
  }
}

namespace {

// The report folder of compass k of a log of several (--report DIR).
std::string CompassFolder(const std::string& dir, int k) {
  return (std::filesystem::path(dir) / ("compass" + std::to_string(k)))
      .string();
}

// Refuses, before anything is read, options that cannot be met: offset_only
// without --field, an export's instance out of range, the JSON and the
// export both to standard output, and outputs that name an input.
void RefuseBadOutputs(const CalibrateInput& input, const CalibrateOutputs& outputs) {
  const bool with_report = !outputs.report_dir.empty();
  // A log's GPS or --location may give F (checked again once read).
  bool is_log = false;
  try {
    is_log = DetectLogFormat(input.file) != LogFormat::kNotALog;
  } catch (const InputError&) {
    // The read says what is wrong with the file.
  }
  if (input.location.empty() && !is_log)
    RequireFieldForOffsetOnly(input.options);
  const bool exporting = outputs.export_options.given;
  if (exporting) {
    const ExportOptions& e = outputs.export_options.options;
    if (e.instance < 0 || e.instance > MaxExportInstance(e.format)) {
      throw CLI::ValidationError(
          outputs.export_options.instance_option,
          std::to_string(e.instance) + ": " + ToString(e.format) + " has sensor slots 0 to " +
              std::to_string(MaxExportInstance(e.format)));
    }
  }
  if (exporting && outputs.export_path == "-" && outputs.json_path == "-") {
    throw CLI::ValidationError(
        "--export", "the JSON (--json -) and the export both to standard "
                    "output: give --export-file PATH");
  }
  std::vector<OutputFolder> folders;
  if (with_report) {
    folders.push_back(ReportFolder(outputs.report_option, outputs.report_dir));
    // A log of several compasses: a report folder for each.
    for (int k = 0; is_log && k < 4; ++k) {
      folders.push_back(ReportFolder(outputs.report_option,
                                     CompassFolder(outputs.report_dir, k)));
    }
  }
  RefuseOverwritingInputs(
      {input.file, input.report.static_file},
      {{"--json", outputs.json_path},
       {"--export-file", exporting ? outputs.export_path : std::string()}},
      folders);
}

// Reads the input of `input` with `read` (the series --instance names, or
// every compass), with a progress line of the rows read unless `quiet`.
std::vector<Dataset> ReadWithProgress(const CalibrateInput& input,
                                      ReadOptions read, bool quiet,
                                      LogContents* contents,
                                      std::vector<int>* indices) {
  Progress reading("calibrate: rows read", ProgressWanted(quiet));
  read.progress = [&reading](std::size_t rows) {
    reading.Update(static_cast<double>(rows), 0.0);
  };
  InstanceChoice choice;
  choice.index = input.instance;
  choice.all = input.all_instances;
  choice.given = input.instance_given;
  std::vector<Dataset> data =
      ReadInputs(input.file, read, choice, contents, indices);
  reading.Finish();
  return data;
}

// The firmware whose log `log` is: PX4 for a ULog, ArduPilot for a
// DataFlash log; false for a CSV file.
bool LogFirmware(const LogContents& log, ExportFormat* format) {
  if (log.format == LogFormat::kULog) *format = ExportFormat::kPx4;
  if (log.format == LogFormat::kDataFlash) *format = ExportFormat::kArduPilot;
  return log.format != LogFormat::kNotALog;
}

// The sensor slot of the log's series `index` in its firmware's parameters
// (FindCompassSlot by its device ID).
struct SeriesSlot {
  // The export's options: `given` with the slot, device ID and priority
  // where the export is in the log's own firmware's format.
  ExportCommandOptions export_options;
  // The slot in the log's firmware's format, for the report's file of it;
  // `known` false for a CSV file or a series without a slot left.
  bool known = false;
  ExportOptions firmware;
  nlohmann::json json;  // the JSON's export_slot; null where not known
  std::string note;     // the report's line
};

// As said at SeriesSlot. Refuses (CLI::ValidationError), where the export
// is the log's own firmware's, an --export-instance that the device's
// stored ID binds elsewhere or that holds another device's ID, and a
// compass with no slot left. `taken`: the slots given to the compasses
// before it (this one's added).
SeriesSlot SlotFor(const ExportCommandOptions& given, const LogContents& log,
                   int index, std::vector<int>* taken) {
  SeriesSlot out;
  out.export_options = given;
  ExportFormat f = ExportFormat::kPx4;
  if (!LogFirmware(log, &f) || index < 0 ||
      index >= static_cast<int>(log.device_ids.size()))
    return out;
  const bool exporting = given.given && given.options.format == f;
  const std::uint32_t id = log.device_ids[index];
  const CompassSlot c = FindCompassSlot(
      f, log.parameters, id, log.instances[index], *taken, log.external[index]);
  const std::string series =
      log.magnetometers[index] +
      (id != 0 ? " (device ID " + std::to_string(id) + ")" : "");
  std::string reason = c.reason;
  int slot = c.slot;
  if (id == 0) {
    // Nothing binds the series to a slot: the one asked for, else the
    // series' instance, said as a guess.
    slot = exporting && given.instance_given
               ? given.options.instance
               : std::min(log.instances[index], MaxExportInstance(f));
    reason = "the log gives no device ID for it: slot " + std::to_string(slot) +
             (exporting && given.instance_given
                  ? " as " + given.instance_option + " gives"
                  : " by its instance number") +
             "; check that the firmware's slot " + std::to_string(slot) +
             " is this compass";
    if (std::find(taken->begin(), taken->end(), slot) != taken->end()) {
      // Another compass of this run has that slot: never two in one.
      if (exporting) {
        throw CLI::ValidationError(
            given.instance_option,
            series + " has no device ID, and its slot " + std::to_string(slot) +
                " is another compass's of this log: give --instance N "
                "and --export-instance of a free slot");
      }
      out.note = "firmware slot: " + series +
                 ": none: it has no device ID and slot " +
                 std::to_string(slot) + " is another compass's";
      return out;
    }
    const CompassSlot free =
        FindCompassSlot(f, log.parameters, 0, slot, *taken);
    if (free.slot != slot) {
      reason += " (its stored ID is another device's)";
    }
  } else if (exporting && given.instance_given) {
    const int n = given.options.instance;
    if (c.by_id && c.slot != n) {
      throw CLI::ValidationError(
          given.instance_option,
          std::to_string(n) + ": " + series + " owns slot " +
              std::to_string(c.slot) + " (" + c.reason +
              "): the firmware would not apply slot " + std::to_string(n) +
              " to it; give " + std::to_string(c.slot) +
              " or leave the option out");
    }
    if (!c.by_id &&
        FindCompassSlot(f, log.parameters, 0, n, *taken).slot != n) {
      throw CLI::ValidationError(
          given.instance_option,
          std::to_string(n) + ": that slot holds another device's ID (" +
              std::string(f == ExportFormat::kPx4
                              ? "CAL_MAG" + std::to_string(n) + "_ID"
                              : "COMPASS_DEV_ID*") +
              "), not that of " + series);
    }
    if (!c.by_id)
      reason = "given by " + given.instance_option + " (" + c.reason + ")";
    slot = n;
  } else if (slot < 0) {
    if (exporting) {
      throw CLI::ValidationError(given.instance_option,
                                 series + ": no sensor slot: " + c.reason);
    }
    out.note = "firmware slot: " + series + ": none: " + c.reason;
    return out;
  }
  taken->push_back(slot);
  out.known = true;
  out.firmware.format = f;
  out.firmware.instance = slot;
  out.firmware.device_id = id;
  out.firmware.priority = c.priority;
  if (exporting) {
    out.firmware.system_id = given.options.system_id;
    out.firmware.component_id = given.options.component_id;
    out.export_options.options = out.firmware;
  }
  const std::string slot_name =
      f == ExportFormat::kPx4
          ? "CAL_MAG" + std::to_string(slot) + "_*"
          : "COMPASS_*" +
                (slot == 0 ? std::string() : std::to_string(slot + 1));
  out.json = {{"format", ToString(f)},
              {"slot", slot},
              {"parameters", slot_name},
              {"device_id", id},
              {"by_id", c.by_id},
              {"priority", c.priority >= 0 ? nlohmann::json(c.priority)
                                           : nlohmann::json(nullptr)},
              {"reason", reason}};
  out.note = "firmware slot: " + series + " to " + slot_name + ": " + reason;
  return out;
}

// Writes the JSON, the text report and the export (`export_input`, none
// without a calibration) that `outputs` ask for; `export_options` those of
// the export rendered.
void WriteOutputs(const CalibrateOutput& out, const CalibrateOutputs& outputs,
                  const std::optional<ExportInput>& export_input,
                  const ExportResult& export_result,
                  const ExportCommandOptions& export_options) {
  const bool exporting = outputs.export_options.given;
  const bool export_to_stdout = exporting && outputs.export_path == "-";
  if (export_to_stdout && out.results.calibration && outputs.print_report) {
    // The parameter file takes standard output; the report goes to stderr.
    WriteResults(outputs.json_path, out.json, true, out.report);
    std::cerr << out.report;
  } else {
    WriteResults(outputs.json_path, out.json, !outputs.print_report, out.report);
  }
  if (exporting) {
    if (!export_input) {
      std::cerr << "export: nothing written: the data determine no calibration\n";
    } else {
      WriteExport(export_result, *export_input, export_options,
                  outputs.export_path);
    }
  }
}

}  // namespace

// The model's field in the JSON (field_source), its warnings, and its line
// in the text report (after the report's first line).
void AddModelField(const ModelField& model, CalibrateOutput* out) {
  if (model.json.is_null()) return;
  AddFieldSource(model, &out->json);
  InsertReportLine(model.text, &out->report);
}

// A log of several magnetometer series: the JSON's log_series and the
// report's line naming the others.
void AddLogSeries(const LogContents& log, int instance, CalibrateOutput* out) {
  const std::string note = OtherSeriesNote(log.magnetometers, instance);
  if (note.empty()) return;
  out->json["log_series"] = {{"magnetometers", log.magnetometers},
                             {"instance", instance}};
  InsertReportLine(note, &out->report);
}

namespace {

// One dataset calibrated (a CSV file's, or one compass of a log): the
// still intervals first with --static-detect, the pipeline, its JSON and
// text (with `text_report`), and the model's field in both.
struct CompassRun {
  bool static_detect = false;
  Dataset positions;  // the still intervals' means, with static_detect
  CalibrateOutput out;
  // The dataset calibrated: `data` (the one read) or the positions.
  const Dataset& Calibrated(const Dataset& data) const {
    return static_detect ? positions : data;
  }
};

CompassRun RunCompass(const CalibrateInput& input,
                      const CalibrateOutputs& outputs, const Dataset& data,
                      CalibrateOptions options, const ModelField& model,
                      bool text_report, StageTimer* timer) {
  CompassRun run;
  run.static_detect = input.static_detect;
  StaticDetection detection;
  if (input.static_detect) {
    run.positions = DetectPositions(data, input.file, &detection);
    timer->Lap("static_detect");
  }
  Progress progress("calibrate:", ProgressWanted(outputs.quiet_progress));
  options.progress = [&progress](const std::string& stage, int done,
                                 int total) {
    progress.Update(done, total, stage);
  };
  run.out = RunCalibrate(run.Calibrated(data), options, text_report);
  progress.Finish();
  timer->Add(run.out.results.timings);
  if (input.static_detect)
    run.out.json["static_detect"] = StaticDetectJson(detection);
  AddModelField(model, &run.out);
  return run;
}

// "&amp;" etc. for the vehicle's index page.
std::string Html(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// The mounting check of a log's compass (CheckLogMounting) into its JSON
// ("mounting", its warning) and report, and for PX4 the rotation found
// into the export of the log's own firmware.
void AddMounting(const CalibrateInput& input, const Dataset& data,
                 const LogContents& log, int index, const SeriesSlot& slot,
                 const ModelField& model, CalibrateOutput* out,
                 ExportCommandOptions* export_options) {
  if (log.format == LogFormat::kNotALog || !out->results.calibration) return;
  const MountingResult m =
      CheckLogMounting(input.file, data, *out->results.calibration, log, index,
                       slot.known ? slot.firmware.instance : -1,
                       model.used ? model.earth.inclination_deg
                                  : std::numeric_limits<double>::quiet_NaN());
  if (m.json.is_null()) return;
  out->json["mounting"] = m.json;
  AppendWarnings(m.warnings, &out->json);
  for (const Warning& w : m.warnings)
    InsertReportLine("warning: " + w.message, &out->report);
  if (!m.line.empty()) InsertReportLine(m.line, &out->report);
  if (m.export_rotation >= 0 && log.format == LogFormat::kULog &&
      export_options->given &&
      export_options->options.format == ExportFormat::kPx4) {
    export_options->options.rotation = m.export_rotation;
  }
}

// A log of several compasses (--instance all, the default for one): each
// calibrated as a dataset of its own under the one field, reported with its
// device ID and slot, and all exported into one file (none where one
// compass determines no calibration). Exit status 0 where every compass is
// calibrated, else kExitNoCalibration.
int CalibrateCompasses(const CalibrateInput& input,
                       const CalibrateOutputs& outputs,
                       const std::vector<Dataset>& datasets,
                       const std::vector<int>& indices, const LogContents& log,
                       const CalibrateOptions& options, const ModelField& model,
                       StageTimer* timer) {
  const ExportCommandOptions& given = outputs.export_options;
  const bool exporting = given.given;
  const int n = static_cast<int>(datasets.size());
  const std::string many =
      input.file + " has " + std::to_string(n) + " compasses";
  if (exporting && given.instance_given) {
    throw CLI::ValidationError(
        given.instance_option,
        "names one slot, and " + many +
            ", each exported to the slot its device ID owns: give "
            "--instance N to export one compass (to a slot its stored ID "
            "does not bind elsewhere)");
  }
  if (exporting &&
      MaxExportInstance(given.options.format) !=
          std::numeric_limits<int>::max() &&
      n > MaxExportInstance(given.options.format) + 1) {
    throw CLI::ValidationError(
        "--export",
        many + ", and " + std::string(ToString(given.options.format)) +
            " has " +
            std::to_string(MaxExportInstance(given.options.format) + 1) +
            " compass slots: give --instance N, one run a compass");
  }
  if (exporting && MaxExportInstance(given.options.format) ==
                       std::numeric_limits<int>::max()) {
    throw CLI::ValidationError(
        "--export", std::string(ToString(given.options.format)) +
                        " holds one calibration a file, and " + many +
                        ": give --instance N, one run a compass");
  }
  // The slots first: a refusal before any fit.
  std::vector<SeriesSlot> slots;
  std::vector<int> taken;
  for (int k = 0; k < n; ++k)
    slots.push_back(SlotFor(given, log, indices[k], &taken));
  ExportFormat own = ExportFormat::kPx4;
  std::vector<std::string> export_notes(n);
  if (exporting && !(LogFirmware(log, &own) && own == given.options.format)) {
    // Another firmware's format than the log's: its slots in the log's
    // order, said as a guess.
    for (int k = 0; k < n; ++k) {
      slots[k].export_options.options.instance = k;
      export_notes[k] = log.magnetometers[indices[k]] + " to slot " +
                        std::to_string(k) + " of " +
                        ToString(given.options.format) +
                        " in the log's order (the log is another firmware's: "
                        "check the slots)";
    }
  } else {
    for (int k = 0; k < n; ++k) export_notes[k] = slots[k].note;
  }
  std::vector<CompassRun> runs;
  nlohmann::json compasses = nlohmann::json::array();
  std::string text;
  std::vector<std::string> failed;
  for (int k = 0; k < n; ++k) {
    runs.push_back(RunCompass(input, outputs, datasets[k], options, model,
                              outputs.print_report, timer));
    CalibrateOutput& out = runs.back().out;
    const int index = indices[k];
    AddMounting(input, datasets[k], log, index, slots[k], model, &out,
                &slots[k].export_options);
    const std::uint32_t id = log.device_ids[index];
    if (!slots[k].note.empty()) InsertReportLine(slots[k].note, &out.report);
    nlohmann::json entry = {{"log_index", index},
                            {"series", log.magnetometers[index]},
                            {"device_id", id}};
    if (!slots[k].json.is_null()) entry["firmware_slot"] = slots[k].json;
    entry.update(out.json);
    out.json = entry;
    compasses.push_back(entry);
    if (!out.results.calibration) failed.push_back(log.magnetometers[index]);
    text += "== compass " + std::to_string(k + 1) + " of " + std::to_string(n) +
            ": " + log.magnetometers[index] +
            (id != 0 ? ", device ID " + std::to_string(id)
                     : ", no device ID in the log") +
            " ==\n" + out.report + (k + 1 < n ? "\n" : "");
  }
  nlohmann::json json = {{"source", input.file},
                         {"compasses", compasses},
                         {"status", failed.empty() ? "ok" : "no_calibration"},
                         {"calibrated", n - static_cast<int>(failed.size())}};
  if (!failed.empty()) json["failed"] = failed;
  if (!model.json.is_null()) AddFieldSource(model, &json);
  json["log_series"] = {{"magnetometers", log.magnetometers},
                        {"instances", indices}};
  // Every output made in memory before the first is written.
  std::string export_text;
  std::vector<ExportInput> export_inputs;
  std::vector<ExportResult> export_results;
  if (exporting && failed.empty()) {
    for (int k = 0; k < n; ++k) {
      export_inputs.push_back(ExportInputOf(*runs[k].out.results.calibration,
                                            runs[k].out.results.units,
                                            datasets[k].source));
      export_results.push_back(
          RenderExport(export_inputs.back(), slots[k].export_options));
    }
    export_text = JoinExports(given.options.format, export_results);
  }
  if (!outputs.report_dir.empty()) {
    std::string rows;
    for (int k = 0; k < n; ++k) {
      const std::string folder = CompassFolder(outputs.report_dir, k);
      RunReport(runs[k].Calibrated(datasets[k]), runs[k].out.results, folder,
                input.report, ProgressWanted(outputs.quiet_progress),
                &runs[k].out.json,
                slots[k].known ? &slots[k].firmware : nullptr);
      const nlohmann::json& e = compasses[k];
      rows +=
          "<tr><td><a href=\"compass" + std::to_string(k) + "/index.html\">" +
          Html(log.magnetometers[indices[k]]) + "</a></td><td>" +
          std::to_string(log.device_ids[indices[k]]) + "</td><td>" +
          Html(e.contains("firmware_slot")
                   ? e["firmware_slot"]["parameters"].get<std::string>() +
                         ": " + e["firmware_slot"]["reason"].get<std::string>()
                   : std::string("-")) +
          "</td><td>" +
          (runs[k].out.results.calibration ? "calibrated" : "no calibration") +
          "</td></tr>\n";
    }
    const std::string page =
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>magcal: " +
        Html(input.file) + "</title></head><body>\n<h1>" + Html(input.file) +
        ": " + std::to_string(n) + " compasses</h1>\n" +
        (model.text.empty() ? std::string()
                            : "<p>" + Html(model.text) + "</p>\n") +
        "<table border=\"1\">\n<tr><th>series</th><th>device ID</th><th>export "
        "slot</th><th>status</th></tr>\n" +
        rows +
        "</table>\n<p>Each compass's report: its folder. The run's JSON: "
        "<a href=\"result.json\">result.json</a>.</p>\n</body></html>\n";
    WriteFileAtomic(
        (std::filesystem::path(outputs.report_dir) / "result.json").string(),
        json.dump(2) + "\n");
    WriteFileAtomic(
        (std::filesystem::path(outputs.report_dir) / "index.html").string(),
        page);
    std::cerr
        << "report: "
        << (std::filesystem::path(outputs.report_dir) / "index.html").string()
        << " (" << n << " compasses)\n";
    timer->Lap("report");
  }
  const bool export_to_stdout = exporting && outputs.export_path == "-";
  if (export_to_stdout && outputs.print_report) {
    WriteResults(outputs.json_path, json, true, text);
    std::cerr << text;
  } else {
    WriteResults(outputs.json_path, json, !outputs.print_report, text);
  }
  if (exporting) {
    if (!failed.empty()) {
      std::cerr << "export: nothing written: " << failed.size() << " of " << n
                << " compasses determine no calibration (";
      for (std::size_t i = 0; i < failed.size(); ++i)
        std::cerr << (i ? ", " : "") << failed[i];
      std::cerr << ")"
                << (static_cast<int>(failed.size()) < n
                        ? "; give --instance N to export the others one by one"
                        : "")
                << "\n";
    } else {
      WriteFileAtomic(outputs.export_path, export_text);
      for (int k = 0; k < n; ++k) {
        for (const Warning& w : export_results[k].warnings) {
          std::cerr << "export: " << log.magnetometers[indices[k]]
                    << ": warning: " << w.message << "\n";
        }
      }
      for (const std::string& note : export_notes) {
        if (!note.empty()) std::cerr << "export: " << note << "\n";
      }
    }
  }
  timer->Lap("write");
  if (input.timings) PrintTimings(timer->timings(), std::cerr);
  return failed.empty() ? 0 : kExitNoCalibration;
}

}  // namespace

int CalibrateAndWrite(const CalibrateInput& input,
                      const CalibrateOutputs& outputs) {
  if (input.list) {
    std::cout << ListInput(input.file, input.input_options.Resolve());
    return 0;
  }
  const bool with_report = !outputs.report_dir.empty();
  RefuseBadOutputs(input, outputs);
  const bool exporting = outputs.export_options.given;
  StageTimer timer;
  ReadOptions read = input.input_options.Resolve();
  const ReadOptions static_read = StaticReadOptions(input, read);
  read.binning = input.options.fit.binning;
  LogContents log;
  std::vector<int> indices;
  const std::vector<Dataset> datasets =
      ReadWithProgress(input, read, outputs.quiet_progress, &log, &indices);
  timer.Lap("read");
  CalibrateOptions options = input.options;
  // The field from the World Magnetic Model: at --location or the log's GPS.
  const ModelField model = FieldFromModel(input.location, input.date,
                                          input.options.field_magnitude > 0.0,
                                          datasets.front().units, log.gps);
  if (model.used) options.field_magnitude = model.field;
  RequireFieldForOffsetOnly(options);
  if (with_report && !input.report.static_file.empty()) {
    ReadStaticRecord(input.report, static_read, &options);
    timer.Lap("read_static_record");
  }
  if (datasets.size() > 1) {
    return CalibrateCompasses(input, outputs, datasets, indices, log, options,
                              model, &timer);
  }
  const Dataset& data = datasets.front();
  // The export's slot, from the compass's device ID (refused before the fit).
  std::vector<int> taken;
  const SeriesSlot slot =
      SlotFor(outputs.export_options, log, indices.front(), &taken);
  ExportCommandOptions export_options = slot.export_options;
  // The text report only where it is printed.
  CompassRun run = RunCompass(input, outputs, data, options, model,
                              outputs.print_report, &timer);
  CalibrateOutput& out = run.out;
  AddLogSeries(log, indices.front(), &out);
  if (!slot.json.is_null()) out.json["firmware_slot"] = slot.json;
  if (!slot.note.empty()) InsertReportLine(slot.note, &out.report);
  AddMounting(input, data, log, indices.front(), slot, model, &out,
              &export_options);
  // Every output made in memory before the first is written: an export
  // that cannot be made (no units) leaves no JSON and no report behind.
  std::optional<ExportInput> export_input;
  ExportResult export_result;
  if (exporting && out.results.calibration) {
    export_input = ExportInputOf(*out.results.calibration, out.results.units, data.source);
    export_result = RenderExport(*export_input, export_options);
  }
  if (with_report) {
    RunReport(run.Calibrated(data), out.results, outputs.report_dir,
              input.report, ProgressWanted(outputs.quiet_progress), &out.json,
              slot.known ? &slot.firmware : nullptr);
    timer.Lap("report");
  }
  WriteOutputs(out, outputs, export_input, export_result, export_options);
  timer.Lap("write");
  if (input.timings) PrintTimings(timer.timings(), std::cerr);
  return out.results.calibration ? 0 : kExitNoCalibration;
}

ReportFiles RunReport(const Dataset& data, const CalibrateResults& results,
                      const std::string& dir, const ReportCommandOptions& o,
                      bool show_progress, const nlohmann::json* json,
                      const ExportOptions* firmware) {
  ReportOptions options;
  if (firmware != nullptr) {
    (firmware->format == ExportFormat::kPx4 ? options.px4 : options.ardupilot) =
        *firmware;
  }
  options.out_dir = dir;
  options.result = json;
  options.gnuplot = o.gnuplot;
  Progress progress("report: figures", show_progress);
  options.progress = [&progress](int done, int total) { progress.Update(done, total); };
  const ReportFiles files = WriteReport(data, results, options);
  std::cerr << "report: " << files.page << " (" << files.figures.size()
            << " figures)\n";
  if (!files.figures_drawn) std::cerr << "report: " << files.note << "\n";
  return files;
}

}  // namespace magcal::cli
