// The calibration report: figures like the paper's (drawn by gnuplot) and one
// HTML page with the tables of constants, warnings and failure reasons, a
// pure view of the pipeline's results.
#ifndef MAGCAL_CLI_REPORT_HTML_REPORT_H_
#define MAGCAL_CLI_REPORT_HTML_REPORT_H_

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli/io.h"
#include "magcal/csv.h"
#include "magcal/firmware_export.h"
#include "magcal/pipeline.h"
#include "magcal/static_detect.h"
#include "magcal/sweep_data.h"

namespace magcal::cli {

// What the verdict holds its evidence to: above either ratio a finding asks
// for a check.
struct VerdictLimits {
  // The calibrated norm's RMS over what noise alone gives. The RMS of N
  // residuals scatters by 1 / sqrt(2 N) (2 % for 1000): a quarter above the
  // noise is not chance.
  double norm_to_noise = 1.25;
  // A sweep's largest deviation from its circle over its noise floor (the
  // floor is what noise alone makes of the maximum, docs/MATH.md section 6.2).
  double nonlinearity_to_floor = 1.5;
};

// The recording behind --static-detect's positions, for the report's figure
// of the still intervals over it (none where `recording` is null).
struct StillRecording {
  const Dataset* recording = nullptr;  // every sample, in order
  // The accelerometer at each sample (AccelerometerAt; null or empty:
  // none) and its series' name.
  const std::vector<Eigen::Vector3d>* accel = nullptr;
  std::string accel_name;
  const StaticDetection* detection = nullptr;
};

struct ReportOptions {
  std::string out_dir;           // created if absent
  std::string gnuplot = "gnuplot";  // the program that draws the figures
  bool draw_figures = true;      // false: write data, scripts and page only
  // Called after each figure drawn (done, total), for a progress display.
  std::function<void(int, int)> progress;
  VerdictLimits limits;
  // The run's JSON (`calibrate --json`), written as result.json: the
  // program's keys beyond the pipeline's (static_detect, field_source)
  // with it. Null: ToJson(results).
  const nlohmann::json* result = nullptr;
  // The slots (and device IDs) of the report's px4.params and
  // ardupilot.parm: slot 0 unless a log's compass owns another.
  ExportOptions px4{ExportFormat::kPx4};
  ExportOptions ardupilot{ExportFormat::kArduPilot};
  // The battery current's field taken out before the calibration
  // (ExportInput::current_per_amp), for those files.
  bool has_current_compensation = false;
  Eigen::Vector3d current_per_amp = Eigen::Vector3d::Zero();
  int current_compensation_type = 2;  // ExportInput's
  // With --static-detect: the recording and its still intervals.
  StillRecording still;
};

struct ReportFiles {
  std::string page;                  // DIR/index.html
  std::vector<std::string> figures;  // figure files drawn (PNG), in DIR
  std::vector<std::string> scripts;  // gnuplot scripts written, in DIR
  bool figures_drawn = false;        // false when gnuplot was not available
  std::string note;                  // why not, and how to get them
};

// Writes the report of `data` calibrated as `results` (of Calibrate; the
// Allan deviation figure where results.allan is present) into
// options.out_dir. Every file is written to a temporary name and renamed.
// Throws std::runtime_error when DIR cannot be written.
ReportFiles WriteReport(const Dataset& data, const CalibrateResults& results,
                        const ReportOptions& options);

// Writes the report of the joint fit (`magcal calibrate --method imu`)
// from its JSON `result` into options.out_dir: the page, result.json and,
// with a calibration, the figures of the dip at every pose, the predicted
// heading error against heading and each roll's azimuths. As WriteReport.
ReportFiles WriteImuReport(const nlohmann::json& result,
                           const ReportOptions& options);

// True when `name` is one a report writes in its folder (the page, its
// JSON and parameter files, figures, their data and scripts, the manifest
// and the figures' temporaries): the names a report may replace or remove.
bool IsReportFileName(const std::string& name);
// The report folder `dir` of option `option`, for RefuseOverwritingInputs.
OutputFolder ReportFolder(const std::string& option, const std::string& dir);

// True when `gnuplot` runs and has the pngcairo terminal.
bool GnuplotAvailable(const std::string& gnuplot);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_REPORT_HTML_REPORT_H_
