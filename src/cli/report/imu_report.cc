// The joint fit's report (html_report.h, WriteImuReport): a view of the
// JSON of `magcal calibrate --method imu`, its figures drawn by gnuplot:
// each pose's dip as recorded and calibrated, the predicted heading error
// against heading, and each roll's azimuths about its target.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli/io.h"
#include "cli/report/html_report.h"
#include "cli/report/report_parts.h"

namespace magcal::cli {
namespace {

namespace fs = std::filesystem;
using internal::Brief;
using internal::DataFiles;
using internal::Figure;
using internal::Html;
using internal::Num;

// A number of the JSON, NaN where it is null or absent.
double At(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>()
                                               : std::nan("");
}

// The dip at every pose, as recorded and calibrated, about the fitted dip.
void DipFigure(const nlohmann::json& j, DataFiles* files,
               std::vector<Figure>* figures) {
  std::string dat = "# pose dip_as_recorded_deg dip_calibrated_deg line\n";
  int n = 0;
  for (const nlohmann::json& p : j["dip_per_pose"]) {
    dat += std::to_string(++n) + " " + Num(At(p, "raw_deg")) + " " +
           Num(At(p, "deg")) + " " + std::to_string(p["line"].get<long>()) +
           "\n";
  }
  files->emplace_back("dip.dat", dat);
  const double dip = At(j, "dip_deg"), sd = At(j, "dip_std_deg");
  Figure f;
  f.name = "dip";
  f.alt = "The dip at every pose, as recorded and calibrated";
  f.caption =
      "The angle of the field below the horizontal (the dip) at each "
      "pose, from its own readings: as recorded (spread " +
      Brief(At(j, "dip_spread_raw_deg")) +
      " deg) and with both sensors calibrated (spread " +
      Brief(At(j, "dip_spread_deg")) + " deg). The line is the fitted dip, " +
      Brief(dip) + " +- " + Brief(sd) +
      " deg: a calibration that holds the dip constant holds the "
      "angle between the two sensors.";
  f.script = std::string(internal::kCommon) +
             "set xlabel 'pose'\nset ylabel 'dip (deg)'\nset key outside "
             "top center horizontal\n"
             "plot 'dip.dat' using 1:2 with points pt 6 ps 1.2 lc rgb "
             "'#999999' title 'as recorded', \\\n"
             "     'dip.dat' using 1:3 with linespoints pt 7 lc rgb '#1f77b4' "
             "title 'calibrated', \\\n     " +
             Num(dip) +
             " with lines lc rgb '#d62728' dt 2 title 'fitted dip'\n";
  figures->push_back(f);
}

// The predicted heading error (1 sigma) of a level vehicle at every heading.
void HeadingFigure(const nlohmann::json& j, DataFiles* files,
                   std::vector<Figure>* figures) {
  const nlohmann::json& h = j["heading"];
  std::string dat = "# heading_deg predicted_error_deg\n";
  int psi = 0;
  for (const nlohmann::json& e : h["error_by_heading_deg"]) {
    dat += std::to_string(psi++) + " " +
           Num(e.is_number() ? e.get<double>() : std::nan("")) + "\n";
  }
  files->emplace_back("heading_error.dat", dat);
  Figure f;
  f.name = "heading_error";
  f.alt = "The predicted heading error against heading";
  f.caption =
      "The heading error (1 sigma) that the calibration's own "
      "uncertainty leaves a level vehicle, at every heading: RMS " +
      Brief(At(h, "error_rms_deg")) + " deg, largest " +
      Brief(At(h, "error_max_deg")) +
      " deg (from the fit's covariance, docs/MATH.md section 10).";
  f.script = std::string(internal::kCommon) +
             "set xlabel 'heading (deg east of magnetic north)'\n"
             "set ylabel 'predicted heading error, 1 sigma (deg)'\n"
             "set xrange [0:360]\nset xtics 45\nset yrange [0:*]\nunset key\n"
             "plot 'heading_error.dat' using 1:2 with lines lw 2 lc rgb "
             "'#1f77b4'\n";
  figures->push_back(f);
}

// Each roll's shots: the axis' azimuth and inclination about the roll's
// target, from each shot's readings.
void RollsFigure(const nlohmann::json& j, DataFiles* files,
                 std::vector<Figure>* figures) {
  const nlohmann::json& h = j["heading"];
  if (!h.contains("rolls") || !h.contains("per_pose")) return;
  std::string dat =
      "# per roll (gnuplot index): pose azimuth_minus_target_deg "
      "inclination_minus_target_deg\n";
  std::string plot;
  int k = 0;
  for (const nlohmann::json& roll : h["rolls"]) {
    const long first = roll["poses"][0].get<long>();
    const long last = roll["poses"][1].get<long>();
    const double az = At(roll, "azimuth_deg"),
                 inc = At(roll, "inclination_deg");
    if (k > 0) dat += "\n\n";
    for (long i = first; i <= last; ++i) {
      if (i < 1 || static_cast<std::size_t>(i) > h["per_pose"].size()) {
        throw std::invalid_argument("WriteImuReport: roll pose " +
                                    std::to_string(i) + " is not in per_pose");
      }
      const nlohmann::json& p = h["per_pose"][static_cast<std::size_t>(i - 1)];
      dat += std::to_string(i) + " " +
             Num(std::remainder(At(p, "azimuth_deg") - az, 360.0)) + " " +
             Num(At(p, "inclination_deg") - inc) + "\n";
    }
    plot += std::string(k ? ", \\\n     " : "") + "'rolls.dat' index " +
            std::to_string(k) +
            " using 1:2 with linespoints pt 7 title 'roll " +
            std::to_string(k + 1) + ": azimuth " + Brief(az) + " deg, spread " +
            Brief(At(roll, "azimuth_spread_deg")) + "', 'rolls.dat' index " +
            std::to_string(k) + " using 1:3 with points pt 6 title 'roll " +
            std::to_string(k + 1) + ": inclination, spread " +
            Brief(At(roll, "inclination_spread_deg")) + "'";
    ++k;
  }
  files->emplace_back("rolls.dat", dat);
  Figure f;
  f.name = "rolls";
  f.alt = "Each roll's azimuths and inclinations about its target";
  f.caption = "The pointing axis (" + Html(h.value("axis", std::string())) +
              " nominal, fitted in the body) at each shot of each roll, from "
              "the shot's own readings, less the roll's target: the spread "
              "is what the instrument shows its user when it rolls about a "
              "fixed aim.";
  f.script = std::string(internal::kCommon) +
             "set xlabel 'pose'\nset ylabel 'about the target (deg)'\n"
             "set key outside top center horizontal\nplot " +
             plot + "\n";
  figures->push_back(f);
}

void Row(std::ostream& h, const std::string& what, const std::string& value) {
  h << "<tr><th>" << Html(what) << "</th><td>" << Html(value) << "</td></tr>\n";
}

std::string Page(const nlohmann::json& j, const std::vector<Figure>& figures,
                 const ReportFiles& files) {
  const std::string source = j.value("source", std::string());
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
    << "<meta name='viewport' content='width=device-width, initial-scale=1'>"
    << "<title>magcal report: " << Html(source) << "</title><style>"
    << internal::kStyle << "</style></head><body>\n"
    << "<header><h1>Magnetometer with its accelerometer: <code>" << Html(source)
    << "</code></h1>\n<p class='what' id='what'>" << j.value("poses", 0)
    << " poses (" << Html(j.value("poses_from", ""))
    << "), the joint fit of both sensors (docs/MATH.md section 10).</p>"
    << "</header>\n";
  const bool usable = j.value("status", "") == "success";
  h << "<h2 class='section' id='verdict'>"
    << (usable ? "Calibrated" : "No calibration") << "</h2>\n";
  if (!usable) {
    h << "<p class='warn'>" << Html(j.value("status", "")) << ": "
      << Html(j["failure"].is_string() ? j["failure"].get<std::string>() : "")
      << "</p>\n";
  }
  for (const nlohmann::json& w : j["warnings"]) {
    h << "<p class='warn'>Warning: " << Html(w.get<std::string>()) << "</p>\n";
  }
  if (usable) {
    const nlohmann::json& a = j["alignment"];
    const nlohmann::json& hd = j["heading"];
    h << "<table>\n";
    Row(h, "rotation of the magnetometer to the accelerometer",
        Brief(At(a, "angle_deg")) + " +- " + Brief(At(a, "angle_std_deg")) +
            " deg");
    Row(h, "dip",
        Brief(At(j, "dip_deg")) + " +- " + Brief(At(j, "dip_std_deg")) +
            " deg");
    Row(h, "dip spread over the poses, as recorded and calibrated",
        Brief(At(j, "dip_spread_raw_deg")) + " and " +
            Brief(At(j, "dip_spread_deg")) + " deg");
    Row(h, "norm spread, magnetometer and accelerometer",
        Brief(100.0 * At(j["calibration"], "norm_spread")) + " % and " +
            Brief(100.0 * At(j["accelerometer"], "norm_spread")) + " %");
    Row(h, "predicted heading error (level, 1 sigma), RMS and largest",
        Brief(At(hd, "error_rms_deg")) + " and " +
            Brief(At(hd, "error_max_deg")) + " deg");
    std::vector<double> e;
    if (hd.contains("error_at_poses_deg")) {
      for (const nlohmann::json& x : hd["error_at_poses_deg"]) {
        if (x.is_number()) e.push_back(x.get<double>());
      }
    }
    if (!e.empty()) {
      std::sort(e.begin(), e.end());
      const std::size_t m = e.size() / 2;
      const double median = e.size() % 2 == 1 ? e[m] : 0.5 * (e[m - 1] + e[m]);
      Row(h,
          "predicted azimuth error at the poses (1 sigma), median and largest",
          Brief(median) + " and " + Brief(e.back()) + " deg");
    }
    if (hd.contains("pointing_axis")) {
      const nlohmann::json& p = hd["pointing_axis"];
      Row(h, "pointing axis, off its nominal",
          Brief(At(p, "angle_deg")) + " +- " + Brief(At(p, "std_deg")) +
              " deg");
      int k = 0;
      for (const nlohmann::json& roll : hd["rolls"]) {
        Row(h,
            "roll " + std::to_string(++k) + " (poses " +
                std::to_string(roll["poses"][0].get<long>()) + "-" +
                std::to_string(roll["poses"][1].get<long>()) + ")",
            "azimuth " + Brief(At(roll, "azimuth_deg")) + " deg (spread " +
                Brief(At(roll, "azimuth_spread_deg")) + "), inclination " +
                Brief(At(roll, "inclination_deg")) + " deg (spread " +
                Brief(At(roll, "inclination_spread_deg")) + ")");
      }
    }
    h << "</table>\n<p>The calibrations themselves (the magnetometer into the "
         "accelerometer's axes, B = M (b - o), and the accelerometer) are in "
         "<a href='result.json'>result.json</a>, the output of <code>magcal "
         "calibrate --method imu --json</code>; <code>--export</code> writes "
         "them for a firmware.</p>\n";
  }
  if (!figures.empty()) {
    h << "<h2 class='section' id='figures'>Figures</h2>\n";
    if (!files.figures_drawn)
      h << "<p class='warn'>" << Html(files.note) << "</p>\n";
    for (const Figure& f : figures) h << internal::FigureHtml(f, files);
  }
  h << "</body></html>\n";
  return h.str();
}

}  // namespace

ReportFiles WriteImuReport(const nlohmann::json& result,
                           const ReportOptions& options) {
  if (options.out_dir.empty())
    throw std::invalid_argument("WriteImuReport: no folder");
  const fs::path dir(options.out_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) {
    throw std::runtime_error(options.out_dir +
                             ": cannot create the report folder");
  }
  const std::set<std::string> earlier = internal::EarlierReportFiles(dir);
  DataFiles files;
  std::vector<Figure> figures;
  if (result.value("status", "") == "success") {
    DipFigure(result, &files, &figures);
    HeadingFigure(result, &files, &figures);
    RollsFigure(result, &files, &figures);
  }
  files.emplace_back("result.json", result.dump(2) + "\n");
  ReportFiles out;
  for (const Figure& f : figures) {
    files.emplace_back(f.name + ".gp",
                       internal::GnuplotScript(f, f.name + ".png"));
    out.scripts.push_back(f.name + ".gp");
  }
  for (const auto& [name, content] : files) {
    WriteFileAtomic((dir / name).string(), content);
  }
  if (figures.empty()) {
    // No calibration: nothing to draw, and nothing to say about gnuplot.
  } else if (options.draw_figures && GnuplotAvailable(options.gnuplot)) {
    out.figures_drawn = true;
    internal::DrawFigures(dir, figures, options, &out);
  } else {
    out.note = internal::NotDrawnNote(options.draw_figures);
  }
  out.page = (dir / "index.html").string();
  WriteFileAtomic(out.page, Page(result, figures, out));
  internal::ReplaceEarlierReport(dir, files, out, earlier);
  return out;
}

}  // namespace magcal::cli
