// The report's files: WriteReport collects the figures, the data files,
// result.json and the firmware parameters, writes them and the scripts,
// draws the figures with gnuplot, writes the page, and keeps the folder's
// manifest, removing the files an earlier report wrote and this one did not.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <set>
#include <stdexcept>

#include "cli/commands/commands.h"
#include "cli/io.h"
#include "cli/report/html_report.h"
#include "cli/report/report_parts.h"
#include "cli/views/json_view.h"
#include "magcal/firmware_export.h"

namespace magcal::cli {
namespace {

namespace fs = std::filesystem;
using internal::AxisUnits;
using internal::DataFiles;
using internal::Figure;

// `s` as one word of the shell: single-quoted, each ' written '\''.
std::string ShellQuoted(const std::string& s) {
  std::string q = "'";
  for (char ch : s) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return q + "'";
}

// The list of the files a report wrote, beside them: a rerun removes those
// of the earlier run it does not write again.
constexpr const char* kManifest = ".magcal-report-files";

// The files of an earlier report in `dir`: those its manifest lists that
// are named as a report names them. A file the manifest does not list is
// never removed, whatever its name.
}  // namespace

namespace internal {

std::set<std::string> EarlierReportFiles(const fs::path& dir) {
  std::set<std::string> out;
  std::ifstream manifest(dir / kManifest);
  for (std::string line; std::getline(manifest, line);) {
    if (IsReportFileName(line)) out.insert(line);
  }
  return out;
}

}  // namespace internal

namespace {

// The figures of `data` calibrated as `cal` and their data files.
void AddFigures(const Dataset& data, const CalibrateResults& results,
                const Calibration& cal, const AxisUnits& units,
                const StillRecording& still, DataFiles* files,
                std::vector<Figure>* figures) {
  if (data.kind == DataKind::kTurntable) {
    const std::optional<NonlinearityResult>& nonlinearity =
        results.calibration ? results.nonlinearity : results.uncalibrated_nonlinearity;
    internal::TurntableFigures(data, results, cal,
                               nonlinearity ? *nonlinearity : NonlinearityResult(), units,
                               files, figures);
    internal::KnownAngleResidualFigure(data, results, units, files, figures);
  } else {
    internal::FreeRotationFigures(data, results, cal, units, files, figures);
    internal::PolarSweepFigures(data, results, cal, units, files, figures);
    internal::StillIntervalsFigure(still, units, files, figures);
  }
  if (results.allan) internal::AllanFigure(*results.allan, units, files, figures);
}

// The firmware parameters, where the units allow an export: their files,
// (file, label) of each in *firmware, and what to know about them in *note.
void AddFirmwareFiles(
    const Dataset& data, const CalibrateResults& results,
    const ReportOptions& options, DataFiles* files,
    std::vector<std::pair<std::string, std::string>>* firmware,
    std::string* firmware_note) {
  if (!results.calibration) return;
  ExportInput e =
      ExportInputOf(*results.calibration, results.units, data.source);
  e.has_current_compensation = options.has_current_compensation;
  e.current_per_amp = options.current_per_amp;
  e.current_compensation_type = options.current_compensation_type;
  if (results.units == FieldUnits::kRaw) {
    *firmware_note =
        "Firmware parameters (PX4, ArduPilot) need the readings' units: rerun with "
        "--units gauss|mG|uT|nT.";
    return;
  }
  const std::pair<ExportFormat, std::pair<const char*, const char*>> formats[] = {
      {ExportFormat::kPx4, {"px4.params", "PX4 (QGroundControl file)"}},
      {ExportFormat::kArduPilot, {"ardupilot.parm", "ArduPilot (.parm)"}}};
  for (const auto& [format, file] : formats) {
    try {
      const ExportOptions& o =
          format == ExportFormat::kPx4 ? options.px4 : options.ardupilot;
      const ExportResult r = ExportCalibration(e, o);
      files->emplace_back(file.first, r.text);
      firmware->emplace_back(file.first, file.second);
      if (!r.within_limits) {
        *firmware_note += std::string(file.second) + ": outside the firmware's "
                          "limits (see the file's comments). ";
      }
    } catch (const std::invalid_argument& err) {
      *firmware_note += std::string(file.second) + ": " + err.what() + ". ";
    }
  }
}

}  // namespace

namespace internal {

// Draws `figures` in `dir` with gnuplot, each to a temporary name renamed
// after, into out->figures. Throws std::runtime_error where gnuplot fails.
void DrawFigures(const fs::path& dir, const std::vector<Figure>& figures,
                 const ReportOptions& options, ReportFiles* out) {
  std::error_code ec;
  for (const Figure& f : figures) {
    // Drawn to a temporary name and renamed, like every other file.
    const fs::path tmp_png = dir / (f.name + ".png.tmp");
    const fs::path tmp_gp = dir / (f.name + ".gp.tmp");
    const TemporaryFile script_guard(tmp_gp.string()), png_guard(tmp_png.string());
    WriteFileAtomic(tmp_gp.string(),
                    internal::GnuplotScript(f, tmp_png.filename().string()));
    const std::string run = "cd " + ShellQuoted(dir.string()) + " && " +
                            ShellQuoted(options.gnuplot) + " " +
                            ShellQuoted(tmp_gp.filename().string()) +
                            " >/dev/null 2>&1 </dev/null";
    const int rc = std::system(run.c_str());
    fs::remove(tmp_gp, ec);
    if (rc != 0 || !fs::exists(tmp_png)) {
      fs::remove(tmp_png, ec);
      throw std::runtime_error(options.out_dir + ": gnuplot failed on " + f.name +
                               ".gp");
    }
    fs::rename(tmp_png, dir / (f.name + ".png"));
    out->figures.push_back(f.name + ".png");
    if (options.progress) {
      options.progress(static_cast<int>(out->figures.size()),
                       static_cast<int>(figures.size()));
    }
  }
}

// Why the figures were not drawn, and how to draw them.
std::string NotDrawnNote(bool draw_figures) {
  return draw_figures ? "The figures were not drawn: gnuplot with the pngcairo "
                        "terminal was not found. Install it (apt-get install "
                        "gnuplot-nox) and run 'gnuplot NAME.gp' for each script in "
                        "this folder."
                      : "Figures not requested; run 'gnuplot NAME.gp' for each "
                        "script in this folder.";
}

// What this report owns now, in the manifest of `dir`; the earlier
// report's other files go.
void ReplaceEarlierReport(const fs::path& dir, const DataFiles& files,
                          const ReportFiles& out, const std::set<std::string>& earlier) {
  std::error_code ec;
  std::set<std::string> owned = {"index.html", kManifest};
  for (const auto& f : files) owned.insert(f.first);
  for (const std::string& f : out.figures) owned.insert(f);
  std::string manifest;
  for (const std::string& f : owned) {
    if (f != kManifest) manifest += f + "\n";
  }
  WriteFileAtomic((dir / kManifest).string(), manifest);
  for (const std::string& f : earlier) {
    if (owned.count(f) == 0) fs::remove(dir / f, ec);
  }
}

}  // namespace internal

bool IsReportFileName(const std::string& name) {
  static const std::regex owned(
      "(index\\.html|result\\.json|px4\\.params|ardupilot\\.parm|"
      "(sweep_[xyz](_channels|_lissajous|_deviation)?|hand_[xyz]|norm|samples|"
      "projections|coverage|allan|known_angle|dip|heading_error|rolls|"
      "still_intervals)"
      "\\.(png|gp|dat)|"
      "[a-z_]+\\.(png|gp)\\.tmp)");
  return name == kManifest || std::regex_match(name, owned);
}

OutputFolder ReportFolder(const std::string& option, const std::string& dir) {
  return OutputFolder{option, dir, IsReportFileName};
}

bool GnuplotAvailable(const std::string& gnuplot) {
  const std::string cmd =
      ShellQuoted(gnuplot) +
      " -e \"set terminal pngcairo\" >/dev/null 2>&1 </dev/null";
  return std::system(cmd.c_str()) == 0;
}

ReportFiles WriteReport(const Dataset& data, const CalibrateResults& results,
                        const ReportOptions& options) {
  if (options.out_dir.empty()) throw std::invalid_argument("WriteReport: no folder");
  const fs::path dir(options.out_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) {
    throw std::runtime_error(options.out_dir + ": cannot create the report folder");
  }
  const std::set<std::string> earlier = internal::EarlierReportFiles(dir);
  // Without a calibration the figures show the raw readings (the identity),
  // as the JSON's calibration "none" does.
  const Calibration cal =
      results.calibration ? results.calibration->calibration : Calibration();
  const AxisUnits units = internal::UnitsOf(data, results);
  DataFiles files;
  std::vector<Figure> figures;
  AddFigures(data, results, cal, units, options.still, &files, &figures);

  const nlohmann::json json =
      options.result != nullptr ? *options.result : ToJson(results);
  files.emplace_back("result.json", json.dump(2) + "\n");
  std::vector<std::pair<std::string, std::string>> firmware;
  std::string firmware_note;
  AddFirmwareFiles(data, results, options, &files, &firmware, &firmware_note);

  ReportFiles out;
  for (const Figure& f : figures) {
    files.emplace_back(f.name + ".gp", internal::GnuplotScript(f, f.name + ".png"));
    out.scripts.push_back(f.name + ".gp");
  }
  for (const auto& [name, content] : files) {
    WriteFileAtomic((dir / name).string(), content);
  }
  if (options.draw_figures && GnuplotAvailable(options.gnuplot)) {
    out.figures_drawn = true;
    internal::DrawFigures(dir, figures, options, &out);
  } else {
    out.note = internal::NotDrawnNote(options.draw_figures);
  }
  internal::PageInputs page{&data,         &results, &json,         &figures,
                            &out,          units,    cal,           firmware,
                            firmware_note, "norm",   options.limits};
  out.page = (dir / "index.html").string();
  WriteFileAtomic(out.page, internal::Page(page));

  internal::ReplaceEarlierReport(dir, files, out, earlier);
  return out;
}

}  // namespace magcal::cli
