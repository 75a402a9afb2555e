// The parts of the calibration report (cli/report/html_report.h) that its
// files share: number and HTML formatting, the figure type and the axes'
// units, the figures of each kind of data, the verdict and the page.
// Private to src/cli/report/.
#ifndef MAGCAL_CLI_REPORT_REPORT_PARTS_H_
#define MAGCAL_CLI_REPORT_REPORT_PARTS_H_

#include <filesystem>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <ostream>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "cli/report/html_report.h"
#include "magcal/calibration.h"
#include "magcal/pipeline.h"

namespace magcal::cli::internal {

// ---- Formatting (report_parts.cc) -----------------------------------------

std::string Num(double v);    // %.9g: the data files and scripts
std::string Short(double v);  // %.6g: captions and tables
std::string Brief(double v);  // %.3g, "-" when not finite: the verdict
// `s` escaped for HTML text and attributes.
std::string Html(const std::string& s);
// Gnuplot single-quoted string.
std::string Quote(const std::string& s);

// The data files of a report: (file name, content), in the order written.
using DataFiles = std::vector<std::pair<std::string, std::string>>;

struct Figure {
  std::string name;     // file stem: NAME.gp draws NAME.png
  std::string alt;      // the image's alternative text: what it shows
  std::string caption;  // under the figure on the page
  std::string script;   // gnuplot commands after the terminal lines
  std::string size = "1000,620";  // pixels
};

inline const char* const kChannel[3] = {"x", "y", "z"};

// The units of the axes: the readings' (raw channels) and the calibrated
// field's (the readings' units where the field magnitude was given, else
// relative to it).
struct AxisUnits {
  std::string raw;  // "uT", ..., or "raw"
  std::string cal;  // the same with a given field, else "relative to F"
  std::string Raw(const std::string& what) const { return what + " (" + raw + ")"; }
  std::string Cal(const std::string& what) const { return what + " (" + cal + ")"; }
};

AxisUnits UnitsOf(const Dataset& data, const CalibrateResults& results);

// The lines every figure starts with: readable tick labels and a grid.
inline constexpr const char* kCommon =
    "set format x '%g'\nset format y '%g'\nset grid lc rgb '#dddddd'\n"
    "set border lc rgb '#444444'\n";

// The largest |coordinate| of points and circles, for a common symmetric
// scale, with a margin.
double Extent(std::initializer_list<double> values);
// The circle of radius R about the origin, as a parametric gnuplot term.
std::string Circle(double r, const std::string& title);
// The x and y ranges [-L:L] of a square plot.
std::string SquareRange(double L);
// The +-`floor` lines of the noise floor after a plot's terms (none when
// `floor` is not finite).
std::string NoiseFloorLines(double floor);
// The gnuplot script of `f` drawing into `output`.
std::string GnuplotScript(const Figure& f, const std::string& output);

// ---- Figures ----------------------------------------------------------------

// figures_turntable.cc: per sweep, its channels, Lissajous figures and
// deviation from the circle; the norm of every step.
void TurntableFigures(const Dataset& data, const CalibrateResults& results,
                      const Calibration& cal, const NonlinearityResult& nonlinearity,
                      const AxisUnits& units, DataFiles* files,
                      std::vector<Figure>* figures);
// figures_turntable.cc: the known-angle fit's residual per step and sweep.
void KnownAngleResidualFigure(const Dataset& data, const CalibrateResults& results,
                              const AxisUnits& units, DataFiles* files,
                              std::vector<Figure>* figures);
// figures_free_rotation.cc: the projections, the norm and the coverage map.
void FreeRotationFigures(const Dataset& data, const CalibrateResults& results,
                         const Calibration& cal, const AxisUnits& units,
                         DataFiles* files, std::vector<Figure>* figures);
// figures_free_rotation.cc: the hand turns without angles.
void PolarSweepFigures(const Dataset& data, const CalibrateResults& results,
                       const Calibration& cal, const AxisUnits& units,
                       DataFiles* files, std::vector<Figure>* figures);
// figures_still.cc: the still intervals over the whole recording (none
// without one).
void StillIntervalsFigure(const StillRecording& still, const AxisUnits& units,
                          DataFiles* files, std::vector<Figure>* figures);
// figures_allan.cc: the Allan deviation of the static record.
void AllanFigure(const AllanResult& allan, const AxisUnits& units, DataFiles* files,
                 std::vector<Figure>* figures);

// ---- The verdict (verdict.cc) ----------------------------------------------

// The estimator `m` in words.
const char* MethodInWords(CalibrationMethod m);

// Writes the verdict section: the verdict, the failures and warnings with
// what to do, and the evidence.
void VerdictSection(const Dataset& data, const CalibrateResults& results,
                    const nlohmann::json& result, const Calibration& cal,
                    const AxisUnits& units, const VerdictLimits& limits,
                    std::ostream& h);

// ---- The page (page.cc) -----------------------------------------------------

// vehicle_section.cc: the compass in its vehicle (the log's series, the
// firmware slot, the model's field, the mounting rotation, the battery
// current's field, the still intervals), from the run's JSON; nothing where
// it holds none of them.
void VehicleSection(const nlohmann::json& result, std::ostream& h);

struct PageInputs {
  const Dataset* data;
  const CalibrateResults* results;
  const nlohmann::json* json;
  const std::vector<Figure>* figures;
  const ReportFiles* files;
  AxisUnits units;
  Calibration cal;
  std::vector<std::pair<std::string, std::string>> firmware;  // file, label
  std::string firmware_note;
  std::string key_figure;  // the figure on the first screen
  VerdictLimits limits;
};

std::string Page(const PageInputs& in);

// The pages' style sheet, and a figure as the page shows it (its image, or
// the script to draw it where gnuplot was not found).
extern const char* const kStyle;
std::string FigureHtml(const Figure& f, const ReportFiles& files,
                       const char* id = nullptr);

// ---- The folder (files.cc) --------------------------------------------------

// The files of an earlier report in `dir` (its manifest's, named as a
// report names them).
std::set<std::string> EarlierReportFiles(const std::filesystem::path& dir);
// Draws `figures` in `dir` with gnuplot into out->figures; throws
// std::runtime_error where gnuplot fails.
void DrawFigures(const std::filesystem::path& dir,
                 const std::vector<Figure>& figures,
                 const ReportOptions& options, ReportFiles* out);
// Why the figures were not drawn, and how to draw them.
std::string NotDrawnNote(bool draw_figures);
// The manifest of what this report owns; the earlier report's other files
// removed.
void ReplaceEarlierReport(const std::filesystem::path& dir,
                          const DataFiles& files, const ReportFiles& out,
                          const std::set<std::string>& earlier);

}  // namespace magcal::cli::internal

#endif  // MAGCAL_CLI_REPORT_REPORT_PARTS_H_
