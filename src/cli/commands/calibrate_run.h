// The pieces of `calibrate` that its two paths share (cli/commands/common.cc:
// one dataset; cli/commands/vehicle.cc: every compass of a log): the stage
// timer, one compass's run, its firmware slot and mounting check.
#ifndef MAGCAL_CLI_COMMANDS_CALIBRATE_RUN_H_
#define MAGCAL_CLI_COMMANDS_CALIBRATE_RUN_H_

#include <chrono>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "cli/commands/commands.h"
#include "cli/commands/current_check.h"
#include "cli/input.h"
#include "cli/location.h"

namespace magcal::cli {

// The wall time of the stages of CalibrateAndWrite, in the order run.
class StageTimer {
 public:
  using Clock = std::chrono::steady_clock;
  // Records the time since the last Lap (or the construction) as `stage`.
  void Lap(const std::string& stage) {
    const Clock::time_point now = Clock::now();
    timings_.emplace_back(stage,
                          std::chrono::duration<double>(now - last_).count());
    last_ = now;
  }
  // Records the stages `inner` took (measured inside them) in place of the
  // time since the last Lap, which they account for.
  void Add(const std::vector<std::pair<std::string, double>>& inner) {
    timings_.insert(timings_.end(), inner.begin(), inner.end());
    last_ = Clock::now();
  }
  const std::vector<std::pair<std::string, double>>& timings() const {
    return timings_;
  }

 private:
  Clock::time_point last_ = Clock::now();
  std::vector<std::pair<std::string, double>> timings_;
};

// One dataset calibrated (a CSV file's, or one compass of a log): the
// battery current's field taken out first with --current-compensation, the
// still intervals with --static-detect, the pipeline, its JSON and
// text (with `text_report`), and the model's field in both.
struct SeriesSlot;

struct CompassRun {
  bool static_detect = false;
  Dataset positions;  // the still intervals' means, with static_detect
  // With static_detect: the intervals found, and the log's accelerometer at
  // each reading (empty without one) with its series' name.
  StaticDetection detection;
  std::vector<Eigen::Vector3d> accel;
  std::string accel_name;
  CurrentRun current;  // --current-compensation
  CalibrateOutput out;
  // The readings: `data` (the one read), or with the current's field taken
  // out, current.corrected.
  const Dataset& Readings(const Dataset& data) const {
    return current.applied ? current.corrected : data;
  }
  // The dataset calibrated: the readings or the positions.
  const Dataset& Calibrated(const Dataset& data) const {
    return static_detect ? positions : Readings(data);
  }
  // The recording and its still intervals for the report's figure (none
  // without static_detect). Points into this run and `data`.
  StillRecording Still(const Dataset& data) const {
    if (!static_detect) return {};
    return {&Readings(data), &accel, accel_name, &detection};
  }
  // What the report adds to the run's results: the firmware file of
  // `slot`, the still intervals `still`, and the battery current's
  // coefficients as the export writes them (AddCurrentToExport;
  // `any_current`: another compass of the vehicle has its k applied, so
  // that this one's file gets zeros under the same type).
  ReportContext Context(const LogContents& log, const SeriesSlot& slot,
                        const StillRecording* still, bool any_current) const;
};

// Calibrates `data` (with --static-detect its still intervals, found with
// the log's accelerometer where `log` has one) under `options`, the model's
// field in the JSON and the report.
CompassRun RunCompass(const CalibrateInput& input,
                      const CalibrateOutputs& outputs, const Dataset& data,
                      const LogContents& log, CalibrateOptions options,
                      const ModelField& model, bool text_report,
                      StageTimer* timer);

// The model's field in the JSON (field_source), its warnings, and its line
// in the text report (after the report's first line).
void AddModelField(const ModelField& model, CalibrateOutput* out);
// A log of several magnetometer series: the JSON's log_series and the
// report's line naming the others.
void AddLogSeries(const LogContents& log, int instance, CalibrateOutput* out);

// The report folder of compass k of a log of several (--report DIR).
std::string CompassFolder(const std::string& dir, int k);

// The firmware whose log `log` is: PX4 for a ULog, ArduPilot for a
// DataFlash log; false for a CSV file.
bool LogFirmware(const LogContents& log, ExportFormat* format);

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
                   int index, std::vector<int>* taken);

// The mounting check of a log's compass (CheckLogMounting) into its JSON
// ("mounting", its warning) and report, and for PX4 the rotation found
// into the export of the log's own firmware.
void AddMounting(const CalibrateInput& input, const Dataset& data,
                 const LogContents& log, int index, const SeriesSlot& slot,
                 const ModelField& model, CalibrateOutput* out,
                 ExportCommandOptions* export_options);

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
                       StageTimer* timer);

// --model planar (cli/commands/planar.cc): one dataset's 2-D calibration
// (magcal/planar_fit.h) under the model's field and inclination, its JSON,
// text and export, each labelled planar. Exit status 0 where the fit is
// usable, else kExitNoCalibration; refuses (CLI::ValidationError) several
// compasses at once, --report, --static-detect and --method.
int CalibratePlanar(const CalibrateInput& input,
                    const CalibrateOutputs& outputs,
                    const std::vector<Dataset>& datasets,
                    const std::vector<int>& indices, const LogContents& log,
                    const CalibrateOptions& options, const ModelField& model);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_COMMANDS_CALIBRATE_RUN_H_
