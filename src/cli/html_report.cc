// The calibration report: gnuplot figures and one HTML page of the results.
#include "cli/html_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>

#include "cli/format.h"
#include "cli/io.h"
#include "cli/json_view.h"
#include "magcal/calibration.h"
#include "magcal/units.h"

namespace magcal::cli {
namespace {

namespace fs = std::filesystem;
// Free-rotation figures draw at most this many points.
constexpr std::size_t kMaxPlotPoints = 20000;

std::string Num(double v) { return Fmt("%.9g", v); }
std::string Short(double v) { return Fmt("%.6g", v); }

std::string Html(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// Gnuplot single-quoted string.
std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += (c == '\'') ? std::string("''") : std::string(1, c);
  return out + "'";
}

struct Figure {
  std::string name;     // file stem: NAME.gp draws NAME.png
  std::string caption;  // under the figure on the page
  std::string script;   // gnuplot commands after the terminal lines
  std::string size = "1000,620";  // pixels
};

const char* kChannel[3] = {"x", "y", "z"};

void TurntableFigures(const Dataset& data, const Calibration& cal,
                      const NonlinearityResult& nonlinearity,
                      const std::vector<SweepConstants>& sine_fits,
                      std::vector<std::pair<std::string, std::string>>* files,
                      std::vector<Figure>* figures) {
  std::ostringstream norm;
  norm << "# step |b| raw, |M (b - o)| calibrated, sweep index\n";
  int step_index = 0;
  for (Sweep k : data.SweepsPresent()) {
    const std::vector<Step> steps = data.StepsOf(k);
    const SweepConstants* sine = nullptr;
    for (const SweepConstants& x : sine_fits) {
      if (x.sweep == k) sine = &x;
    }
    int p = 0, q = 0;
    TurningAxes(k, &p, &q);
    std::vector<Eigen::Vector2d> pts;
    for (const Step& s : steps) {
      const Eigen::Vector3d c = cal.Apply(s.mean);
      pts.emplace_back(c(p), c(q));
    }
    // The radial deviation from the sweep's best circle, as the library
    // reports the nonlinearity.
    const SweepNonlinearity* nl = nullptr;
    for (const SweepNonlinearity& x : nonlinearity.sweeps) {
      if (x.sweep == k) nl = &x;
    }
    if (nl == nullptr || sine == nullptr || !nl->circle.IsSolutionUsable() ||
        nl->circle.deviations.size() != steps.size()) {
      continue;  // no circle through this sweep: no figures of it
    }
    const double radius = nl->circle.radius;
    const std::string name = std::string("sweep_") + ToString(k);
    std::ostringstream dat;
    dat << "# angle_deg bx by bz fit_x fit_y fit_z raw_" << kChannel[p] << " raw_"
        << kChannel[q] << " comp_" << kChannel[p] << " comp_" << kChannel[q]
        << " cal_" << kChannel[p] << " cal_" << kChannel[q] << " radial_dev\n";
    const std::size_t i_max = static_cast<std::size_t>(nl->circle.index_at_max);
    const double d_max = nl->circle.max_deviation;
    for (std::size_t i = 0; i < steps.size(); ++i) {
      const Step& s = steps[i];
      const double t = s.angle_deg * kDegToRad;
      const Eigen::Vector3d fit = sine->offset + sine->cos_coefficient * std::cos(t) +
                                  sine->sin_coefficient * std::sin(t);
      const Eigen::Vector3d comp = s.mean - cal.offset;
      const double dev = nl->circle.deviations[i];
      dat << Num(s.angle_deg);
      for (int j = 0; j < 3; ++j) dat << ' ' << Num(s.mean(j));
      for (int j = 0; j < 3; ++j) dat << ' ' << Num(fit(j));
      dat << ' ' << Num(s.mean(p)) << ' ' << Num(s.mean(q)) << ' ' << Num(comp(p))
          << ' ' << Num(comp(q)) << ' ' << Num(pts[i](0)) << ' ' << Num(pts[i](1))
          << ' ' << Num(dev) << '\n';
      norm << step_index++ << ' ' << Num(s.mean.norm()) << ' '
           << Num(cal.Apply(s.mean).norm()) << ' ' << SweepIndex(k) << '\n';
    }
    files->emplace_back(name + ".dat", dat.str());
    const std::string d = Quote(name + ".dat");
    const std::string K = ToString(k);
    figures->push_back(
        {name + "_channels",
         "Sweep " + K + ": each channel against the turntable angle, with the "
         "fitted sinusoid c + u cos(theta) + v sin(theta) (the paper's Fig 3).",
         "set title 'Sweep " + K + ": channels against the angle'\n"
         "set xlabel 'turntable angle (deg)'\nset ylabel 'raw reading'\n"
         "set key outside right\nset grid\n"
         "plot " + d + " u 1:2 w p pt 7 ps 0.35 lc 1 t 'b_x', " + d +
         " u 1:5 w l lw 1.5 lc 1 t 'fit x', " + d +
         " u 1:3 w p pt 7 ps 0.35 lc 2 t 'b_y', " + d +
         " u 1:6 w l lw 1.5 lc 2 t 'fit y', " + d +
         " u 1:4 w p pt 7 ps 0.35 lc 4 t 'b_z', " + d +
         " u 1:7 w l lw 1.5 lc 4 t 'fit z'\n"});
    const std::string P = kChannel[p], Q = kChannel[q];
    figures->push_back(
        {name + "_lissajous",
         "Sweep " + K + ": the turning channels " + P + " and " + Q +
             " raw, offset-compensated and calibrated, with the ideal circle "
             "(the paper's Figs 4-6).",
         "set multiplot layout 1,3 title 'Sweep " + K + ": Lissajous figure of b_" +
             P + ", b_" + Q + "'\nset size ratio -1\nset grid\nunset key\n"
             "set xlabel 'b_" + P + "'\nset ylabel 'b_" + Q + "'\n"
             "set title 'raw'\nplot " + d + " u 8:9 w l lc 1\n"
             "set title 'offset compensated'\nplot " + d + " u 10:11 w l lc 2\n"
             "set title 'calibrated'\nset parametric\nset trange [0:2*pi]\n"
             "R = " + Num(radius) + "\nplot " + d +
             " u 12:13 w l lc 4, R*cos(t), R*sin(t) w l dt 2 lc rgb 'black'\n"
             "unset parametric\nunset multiplot\n",
         "1500,560"});
    const Step& m = steps[i_max];
    // The expected max |d| from noise alone, as +- lines.
    const double floor = nl->circle.noise_floor;
    const std::string floor_lines =
        std::isfinite(floor) ? ", " + Num(floor) +
                                   " w l dt 2 lc rgb 'gray40' t 'noise floor', -" +
                                   Num(floor) + " w l dt 2 lc rgb 'gray40' notitle"
                             : std::string();
    const double dev_max = nl->circle.deviations[i_max];
    figures->push_back(
        {name + "_deviation",
         "Sweep " + K + ": radial deviation of the calibrated points from their "
             "best circle against the angle, with the noise floor (the largest |deviation| "
             "expected from noise alone) dashed; the largest |deviation| (" +
             Short(d_max) + ", " + Short(100.0 * d_max / radius) + " % of R) at " +
             Short(m.angle_deg) + " deg is marked.",
         "set title 'Sweep " + K + ": deviation from the circle'\n"
         "set xlabel 'turntable angle (deg)'\nset ylabel 'radial deviation'\n"
         "set grid\nset key top right\n"
         "plot " + d + " u 1:14 w lp pt 7 ps 0.3 lc 1 t 'deviation', '-' u 1:2 w p "
         "pt 6 ps 2.5 lw 2 lc rgb 'red' t 'max |deviation|'" + floor_lines + "\n" +
             Num(m.angle_deg) + " " + Num(dev_max) + "\ne\n"});
  }
  files->emplace_back("norm.dat", norm.str());
  figures->push_back(
      {"norm",
       "The field magnitude of every step before (raw |b|) and after "
       "calibration (|M (b - o)|); after, it should be flat.",
       "set multiplot layout 2,1 title 'Norm before and after calibration'\n"
       "set grid\nunset key\nset xlabel 'step'\n"
       "set ylabel 'raw |b|'\nplot 'norm.dat' u 1:2 w p pt 7 ps 0.3 lc 1\n"
       "set ylabel '|M (b - o)|'\nplot 'norm.dat' u 1:3 w p pt 7 ps 0.3 lc 4\n"
       "unset multiplot\n"});
}

void FreeRotationFigures(const Dataset& data, const Calibration& cal,
                         std::vector<std::pair<std::string, std::string>>* files,
                         std::vector<Figure>* figures) {
  const std::size_t n = data.samples.size();
  const std::size_t stride = std::max<std::size_t>(1, (n + kMaxPlotPoints - 1) / kMaxPlotPoints);
  std::ostringstream dat;
  dat << "# index bx by bz cal_x cal_y cal_z |b| |cal|\n";
  for (std::size_t i = 0; i < n; i += stride) {
    const Eigen::Vector3d& b = data.samples[i].b;
    const Eigen::Vector3d c = cal.Apply(b);
    dat << i * data.sample_stride;  // the sample's index in the recording
    for (int j = 0; j < 3; ++j) dat << ' ' << Num(b(j));
    for (int j = 0; j < 3; ++j) dat << ' ' << Num(c(j));
    dat << ' ' << Num(b.norm()) << ' ' << Num(c.norm()) << '\n';
  }
  files->emplace_back("samples.dat", dat.str());
  std::string s =
      "set multiplot layout 2,3 title 'Projections before (top) and after "
      "(bottom) calibration'\nset size ratio -1\nset grid\nunset key\n";
  const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
  for (int row = 0; row < 2; ++row) {
    for (const auto& pr : pairs) {
      const int a = pr[0] + 2 + 3 * row, b = pr[1] + 2 + 3 * row;
      s += std::string("set xlabel '") + kChannel[pr[0]] + "'\nset ylabel '" +
           kChannel[pr[1]] + "'\nset title '" + (row == 0 ? "raw " : "calibrated ") +
           kChannel[pr[0]] + kChannel[pr[1]] + "'\nplot 'samples.dat' u " +
           std::to_string(a) + ":" + std::to_string(b) + " w p pt 7 ps 0.2 lc " +
           (row == 0 ? "1" : "4") + "\n";
    }
  }
  s += "unset multiplot\n";
  figures->push_back({"projections",
                      "The three projections of the samples before and after "
                      "calibration; after, each should be a disc of radius |B|.",
                      s, "1350,900"});
  figures->push_back(
      {"norm",
       "The field magnitude of every sample before (raw |b|) and after "
       "calibration (|M (b - o)|).",
       "set multiplot layout 2,1 title 'Norm before and after calibration'\n"
       "set grid\nunset key\nset xlabel 'sample'\n"
       "set ylabel 'raw |b|'\nplot 'samples.dat' u 1:8 w p pt 7 ps 0.2 lc 1\n"
       "set ylabel '|M (b - o)|'\nplot 'samples.dat' u 1:9 w p pt 7 ps 0.2 lc 4\n"
       "unset multiplot\n"});
}

// The overlapping Allan deviation of the static record (the paper's Fig 8).
void AllanFigure(const AllanResult& allan,
                 std::vector<std::pair<std::string, std::string>>* files,
                 std::vector<Figure>* figures) {
  std::ostringstream dat;
  dat << "# tau_s oadev_x oadev_y oadev_z\n";
  for (std::size_t k = 0; k < allan.tau_s.size(); ++k) {
    dat << Num(allan.tau_s[k]) << ' ' << Num(allan.oadev(0, k)) << ' '
        << Num(allan.oadev(1, k)) << ' ' << Num(allan.oadev(2, k)) << '\n';
  }
  files->emplace_back("allan.dat", dat.str());
  figures->push_back(
      {"allan",
       "Overlapping Allan deviation of the static record per channel (the "
       "paper's Fig 8); averaging stops paying where it turns up.",
       "set title 'Allan deviation of the static record'\nset logscale xy\n"
       "set xlabel 'tau (s)'\nset ylabel 'Allan deviation'\nset grid\n"
       "plot 'allan.dat' u 1:2 w lp pt 7 lc 1 t 'x', '' u 1:3 w lp pt 7 lc 2 t "
       "'y', '' u 1:4 w lp pt 7 lc 4 t 'z'\n"});
}

// Renders any JSON value as HTML: numbers to 6 digits, vectors inline,
// matrices and objects as tables.
std::string Render(const nlohmann::json& v) {
  if (v.is_null()) return "<i>none</i>";
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_number()) return Short(v.get<double>());
  if (v.is_string()) return Html(v.get<std::string>());
  if (v.is_array()) {
    if (!v.empty() && v[0].is_array()) {
      std::string s = "<table class='matrix'>";
      for (const auto& row : v) {
        s += "<tr>";
        for (const auto& x : row) s += "<td>" + Render(x) + "</td>";
        s += "</tr>";
      }
      return s + "</table>";
    }
    if (!v.empty() && v[0].is_string()) {
      std::string s = "<ul>";
      for (const auto& x : v) s += "<li>" + Render(x) + "</li>";
      return s + "</ul>";
    }
    std::string s;
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + Render(v[i]);
    return "[" + s + "]";
  }
  std::string s = "<table>";
  for (const auto& [key, value] : v.items()) {
    s += "<tr><th>" + Html(key) + "</th><td>" + Render(value) + "</td></tr>";
  }
  return s + "</table>";
}

// Failure reasons anywhere in the result: keys named "failure" that are not
// null.
void CollectFailures(const nlohmann::json& v, const std::string& path,
                     std::vector<std::string>* out) {
  if (!v.is_object()) return;
  for (const auto& [key, value] : v.items()) {
    const std::string p = path.empty() ? key : path + "." + key;
    if (key == "failure" && value.is_string()) {
      out->push_back(p + ": " + value.get<std::string>());
    } else {
      CollectFailures(value, p, out);
    }
  }
}

const char* kStyle =
    "body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
    "h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;margin-top:2em}"
    "table{border-collapse:collapse;margin:.3em 0}"
    "td,th{border:1px solid #ddd;padding:.2em .5em;text-align:left;"
    "vertical-align:top;font-size:.92em}th{background:#f4f4f4}"
    "table.matrix td{border:none;text-align:right;font-family:monospace}"
    ".warn{background:#fff6d6;padding:.5em 1em}.fail{background:#ffe1e1;"
    "padding:.5em 1em}figure{margin:1em 0}img{max-width:100%;"
    "border:1px solid #eee}figcaption{font-size:.9em;color:#555}";

std::string Page(const Dataset& data, const nlohmann::json& result,
                 const std::vector<Figure>& figures, const ReportFiles& files) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
    << "<title>magcal report: " << Html(data.source) << "</title><style>"
    << kStyle << "</style></head><body>\n";
  h << "<h1>magcal calibration report</h1>\n<p>Input: <code>" << Html(data.source)
    << "</code>, " << ToString(data.kind) << " data, " << data.SampleCount()
    << " samples";
  if (data.kind == DataKind::kTurntable) h << " in " << data.steps.size() << " steps";
  h << ", readings in " << ToString(data.units);
  h << ".</p>\n";
  std::vector<std::string> failures;
  CollectFailures(result, "", &failures);
  if (!failures.empty()) {
    h << "<div class='fail'><b>Failures</b><ul>";
    for (const auto& f : failures) h << "<li>" << Html(f) << "</li>";
    h << "</ul></div>\n";
  }
  if (result.contains("warnings") && !result["warnings"].empty()) {
    h << "<div class='warn'><b>Warnings</b>" << Render(result["warnings"])
      << "</div>\n";
  }
  if (result.contains("calibration")) {
    h << "<h2>Calibration</h2>\n<p>B = M (b - o) = M b + b0 with b0 = -M o.</p>"
      << Render(result["calibration"]) << "\n";
  }
  // The sections in a fixed order, then any others the result has.
  const char* order[] = {"fit", "turntable", "closed_form", "nonlinearity", "noise"};
  auto section = [&](const std::string& key) {
    h << "<h2>" << Html(key) << "</h2>\n";
    if (key == "closed_form") {
      h << "<p>The paper's constants: <b>literal</b> eqs 6-11 as written "
           "(amplitude = RMS about the mean), <b>sine_fit</b> the least-squares "
           "sine fit per sweep (amplitude = A).</p>";
    }
    h << Render(result[key]) << "\n";
  };
  for (const char* key : order) {
    if (result.contains(key)) section(key);
  }
  for (const auto& [key, value] : result.items()) {
    if (key == "calibration" || key == "warnings") continue;
    if (std::find(std::begin(order), std::end(order), key) != std::end(order)) continue;
    section(key);
  }
  h << "<h2>Figures</h2>\n";
  if (!files.figures_drawn) h << "<p class='warn'>" << Html(files.note) << "</p>\n";
  for (const Figure& f : figures) {
    if (files.figures_drawn) {
      h << "<figure><img src='" << Html(f.name) << ".png' alt='" << Html(f.name)
        << "'><figcaption>" << Html(f.caption) << "</figcaption></figure>\n";
    } else {
      h << "<p>" << Html(f.caption) << " (<code>" << Html(f.name)
        << ".gp</code>)</p>\n";
    }
  }
  h << "<details><summary>The result as JSON</summary><pre>"
    << Html(result.dump(2)) << "</pre></details>\n</body></html>\n";
  return h.str();
}

std::string GnuplotScript(const Figure& f, const std::string& output) {
  return "set terminal pngcairo size " + f.size + " font ',10'\nset output " +
         Quote(output) + "\n" + f.script + "unset output\n";
}

}  // namespace

bool GnuplotAvailable(const std::string& gnuplot) {
  const std::string cmd = "'" + gnuplot +
                          "' -e \"set terminal pngcairo\" >/dev/null 2>&1 </dev/null";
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
  // Without a calibration the figures show the raw readings (the identity),
  // as the JSON's calibration "none" does.
  const Calibration cal =
      results.calibration ? results.calibration->calibration : Calibration();
  std::vector<std::pair<std::string, std::string>> files;
  std::vector<Figure> figures;
  if (data.kind == DataKind::kTurntable) {
    const std::optional<NonlinearityResult>& nonlinearity =
        results.calibration ? results.nonlinearity : results.uncalibrated_nonlinearity;
    TurntableFigures(data, cal, nonlinearity ? *nonlinearity : NonlinearityResult(),
                     results.sweep_sine_fits, &files, &figures);
  } else {
    FreeRotationFigures(data, cal, &files, &figures);
  }
  if (results.allan) AllanFigure(*results.allan, &files, &figures);

  ReportFiles out;
  for (const Figure& f : figures) {
    files.emplace_back(f.name + ".gp", GnuplotScript(f, f.name + ".png"));
    out.scripts.push_back(f.name + ".gp");
  }
  for (const auto& [name, content] : files) {
    WriteFileAtomic((dir / name).string(), content);
  }
  if (options.draw_figures && GnuplotAvailable(options.gnuplot)) {
    out.figures_drawn = true;
    for (const Figure& f : figures) {
      // Drawn to a temporary name and renamed, like every other file.
      const fs::path tmp_png = dir / (f.name + ".png.tmp");
      const fs::path tmp_gp = dir / (f.name + ".gp.tmp");
      WriteFileAtomic(tmp_gp.string(), GnuplotScript(f, tmp_png.filename().string()));
      const std::string run = "cd '" + dir.string() + "' && '" + options.gnuplot +
                              "' '" + tmp_gp.filename().string() +
                              "' >/dev/null 2>&1 </dev/null";
      const int rc = std::system(run.c_str());
      fs::remove(tmp_gp, ec);
      if (rc != 0 || !fs::exists(tmp_png)) {
        fs::remove(tmp_png, ec);
        throw std::runtime_error(options.out_dir + ": gnuplot failed on " + f.name +
                                 ".gp");
      }
      fs::rename(tmp_png, dir / (f.name + ".png"));
      out.figures.push_back(f.name + ".png");
      if (options.progress) {
        options.progress(static_cast<int>(out.figures.size()),
                         static_cast<int>(figures.size()));
      }
    }
  } else {
    out.note = options.draw_figures
                   ? "The figures were not drawn: gnuplot with the pngcairo "
                     "terminal was not found. Install it (apt-get install "
                     "gnuplot-nox) and run 'gnuplot NAME.gp' for each script in "
                     "this folder."
                   : "Figures not requested; run 'gnuplot NAME.gp' for each "
                     "script in this folder.";
  }
  out.page = (dir / "index.html").string();
  WriteFileAtomic(out.page, Page(data, ToJson(results), figures, out));
  return out;
}

}  // namespace magcal::cli
