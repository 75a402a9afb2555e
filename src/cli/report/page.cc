// The report's HTML page: what was calibrated, the verdict and the
// calibration with the key figure on the first screen, then the figures
// and every estimator's results folded as tables.
#include <algorithm>
#include <iterator>
#include <set>
#include <sstream>

#include "cli/report/report_parts.h"
#include "cli/views/format.h"

namespace magcal::cli::internal {
namespace {

// Readable names of the JSON's keys for the folded tables, with their units
// ({U}: the readings', {C}: the calibrated field's).
const std::pair<const char*, const char*> kNames[] = {
    {"matrix", "matrix M"},
    {"offset", "offset o ({U})"},
    {"bias", "b0 = -M o ({C})"},
    {"offset_std", "offset standard error ({U})"},
    {"field", "field magnitude F"},
    {"field_given", "field magnitude given"},
    {"field_magnitude", "field magnitude F"},
    {"sensitivity", "sensitivity ({U} per field unit)"},
    {"sensitivity_std", "sensitivity standard error"},
    {"nonorthogonality_deg", "non-orthogonality (deg)"},
    {"nonorthogonality_std_deg", "non-orthogonality standard error (deg)"},
    {"misalignment_deg", "misalignment (deg)"},
    {"misalignment_std_deg", "misalignment standard error (deg)"},
    {"residual_rms", "norm residual RMS ({C})"},
    {"residual_max", "norm residual max ({C})"},
    {"residual_rms_start", "norm residual RMS at the start ({C})"},
    {"residual_max_start", "norm residual max at the start ({C})"},
    {"reduced_chi_square", "reduced chi-square"},
    {"reduced_chi2", "reduced chi-square"},
    {"loss_scale", "robust loss scale"},
    {"termination", "solver termination"},
    {"bias_correction", "bias correction"},
    {"max_deviation", "max deviation ({C})"},
    {"max_deviation_percent", "max deviation (% of radius)"},
    {"rms_deviation", "RMS deviation ({C})"},
    {"noise_floor", "noise floor ({C})"},
    {"radial_noise", "radial noise of a point ({C})"},
    {"radius", "radius ({C})"},
    {"centre", "centre ({C})"},
    {"angle_deg_at_max", "table angle at max (deg)"},
    {"polar_angle_deg_at_max", "polar angle at max (deg)"},
    {"axial_stddev", "axial channel std ({C})"},
    {"per_channel", "noise per sample, 1 sigma ({U})"},
    {"noise_used", "noise per sample used ({U})"},
    {"additive", "additive constants b0 (eq 8, {U})"},
    {"multiplicative", "multiplicative constants m (eq 11)"},
    {"amplitude", "amplitude ({U})"},
    {"span_deg", "angle span (deg)"},
    {"field_elevation_deg", "field elevation (deg)"},
    {"field_elevation_deg_std", "field elevation standard error (deg)"},
    {"angle_zero_deg", "angle zero (deg)"},
    {"residual_rms_per_sweep", "residual RMS per sweep ({U})"},
    {"step_noise_per_sweep", "step noise per sweep ({U})"},
    {"sensor_matrix", "sensor matrix W"},
    {"design_std_ratio", "offset error over a full sphere's"},
    {"cell_fraction", "fraction of cells covered"},
    {"closed_form", "closed forms (the paper's eqs 6-11)"},
    {"fit", "norm fit"},
    {"turntable", "known-angle turntable fit"},
    {"ellipsoid", "ellipsoid fit"},
    {"nonlinearity", "nonlinearity"},
    {"noise", "noise"},
};

struct Names {
  std::string raw, cal;
  std::string operator()(const std::string& key) const {
    for (const auto& [k, v] : kNames) {
      if (key != k) continue;
      std::string s = v;
      for (const auto& [from, to] : {std::pair<std::string, std::string>{"{U}", raw},
                                     {"{C}", cal}}) {
        for (std::size_t at; (at = s.find(from)) != std::string::npos;) {
          s.replace(at, from.size(), to);
        }
      }
      return s;
    }
    std::string s = key;
    std::replace(s.begin(), s.end(), '_', ' ');
    return s;
  }
};

// Renders any JSON value as HTML: numbers to 6 digits, vectors inline,
// matrices and objects as tables.
std::string Render(const nlohmann::json& v, const Names& names) {
  if (v.is_null()) return "<i>none</i>";
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_number()) return Short(v.get<double>());
  if (v.is_string()) return Html(v.get<std::string>());
  if (v.is_array()) {
    if (!v.empty() && v[0].is_array()) {
      std::string s = "<table class='matrix'>";
      for (const auto& row : v) {
        s += "<tr>";
        for (const auto& x : row) s += "<td>" + Render(x, names) + "</td>";
        s += "</tr>";
      }
      return s + "</table>";
    }
    if (!v.empty() && (v[0].is_string() || v[0].is_object())) {
      std::string s = "<ul>";
      for (const auto& x : v) s += "<li>" + Render(x, names) + "</li>";
      return s + "</ul>";
    }
    std::string s;
    for (std::size_t i = 0; i < v.size(); ++i) {
      s += (i ? ", " : "") + Render(v[i], names);
    }
    return "[" + s + "]";
  }
  std::string s = "<table>";
  for (const auto& [key, value] : v.items()) {
    s += "<tr><th title='" + Html(key) + "'>" + Html(names(key)) + "</th><td>" +
         Render(value, names) + "</td></tr>";
  }
  return s + "</table>";
}

}  // namespace

const char* const kStyle =
    "*{box-sizing:border-box}"
    "body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;"
    "max-width:1240px;margin:0 auto;padding:.8em "
    "1.2em;color:#222;line-height:1.35}"
    "h1{font-size:1.35em;margin:.2em "
    "0;overflow-wrap:anywhere}h2{font-size:1.15em;margin:.6em 0 .3em}"
    "h2.section{border-bottom:1px solid #ccc;margin-top:1.6em}"
    "p.what{margin:.2em 0 .6em;color:#444}"
    ".first{display:grid;grid-template-columns:minmax(0,1fr) minmax(0,1.05fr);"
    "gap:1.2em;align-items:start}"
    ".verdict{border-left:6px solid #2e7d32;background:#f1f8f1;padding:.4em "
    ".9em}"
    ".verdict.check{border-color:#c77c00;background:#fff8e6}"
    ".verdict.fail{border-color:#c62828;background:#fdecec}"
    ".verdict ul{margin:.3em 0;padding-left:1.2em}.verdict li{margin:.15em 0}"
    "li.check::marker{color:#c77c00}li.fail::marker{color:#c62828}"
    ".alerts li{font-weight:600}.alerts .todo{font-weight:normal;color:#444}"
    ".cal{background:#f7f7f7;padding:.4em .8em;border:1px solid #e4e4e4}"
    ".cal pre{margin:.2em 0;font-size:.9em;overflow-x:auto}"
    ".cal p{margin:.25em 0;font-size:.92em}"
    "table{border-collapse:collapse;margin:.3em 0}"
    "td,th{border:1px solid #ddd;padding:.2em .5em;text-align:left;"
    "vertical-align:top;font-size:.9em}th{background:#f4f4f4;font-weight:600}"
    "table.matrix td{border:none;text-align:right;font-family:monospace}"
    "figure{margin:.8em 0}img{max-width:100%;height:auto;border:1px solid #eee}"
    "figcaption{font-size:.88em;color:#444}"
    "#key-figure{margin:.5em 0 0}#key-figure img{max-height:500px;width:auto}"
    "details{margin:.4em 0}summary{cursor:pointer;font-weight:600}"
    ".details-body{overflow-x:auto}"
    "@media (max-width:900px){.first{display:block}body{padding:.5em .7em}}"
    "@media print{body{max-width:none;padding:0}"
    "figure{break-inside:avoid;page-break-inside:avoid}"
    "figcaption{break-before:avoid}h2{break-after:avoid}"
    "a{color:inherit;text-decoration:none}"
    ".first{display:block}img{max-height:45vh}}";

std::string FigureHtml(const Figure& f, const ReportFiles& files,
                       const char* id) {
  std::string h = "<figure";
  h +=
      " id='" + (id != nullptr ? std::string(id) : "fig-" + Html(f.name)) + "'";
  h += ">";
  if (files.figures_drawn) {
    h += "<img src='" + Html(f.name) + ".png' alt='" + Html(f.alt) + "'>";
  } else {
    h += "<p class='warn'>(figure not drawn: <code>" + Html(f.name) + ".gp</code>)</p>";
  }
  return h + "<figcaption>" + Html(f.caption) + "</figcaption></figure>\n";
}

namespace {

std::string MatrixText(const Eigen::Matrix3d& m) {
  std::string s;
  for (int i = 0; i < 3; ++i) {
    s += (i == 1 ? "M  = " : "     ");
    for (int j = 0; j < 3; ++j) s += Fmt("%13.6g", m(i, j));
    s += "\n";
  }
  return s;
}

std::string VectorText(const char* name, const Eigen::Vector3d& v) {
  std::string s = name;
  for (int j = 0; j < 3; ++j) s += Fmt("%13.6g", v(j));
  return s + "\n";
}

// The page's head and header: what was calibrated.
void WriteHead(const Dataset& data, const AxisUnits& units, std::ostream& h) {
  h << "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
    << "<meta name='viewport' content='width=device-width, initial-scale=1'>"
    << "<title>magcal report: " << Html(data.source) << "</title><style>"
    << kStyle << "</style></head><body>\n";
  // What was calibrated.
  h << "<header><h1>Magnetometer calibration: <code>" << Html(data.source)
    << "</code></h1>\n<p class='what' id='what'>"
    << (data.kind == DataKind::kTurntable ? "Turntable data" : "Free rotation") << ", "
    << data.SampleCount() << " samples";
  if (data.kind == DataKind::kTurntable) {
    h << " in " << data.steps.size() << " steps, sweeps";
    for (Sweep k : data.SweepsPresent()) h << ' ' << ToString(k);
  } else {
    std::set<std::string> sweeps;
    for (const Sample& s : data.samples) {
      if (s.sweep != Sweep::kNone) sweeps.insert(ToString(s.sweep));
    }
    if (!sweeps.empty()) {
      h << ", hand turns about";
      for (const std::string& s : sweeps) h << ' ' << s;
    }
  }
  h << "; readings in " << Html(units.raw == "raw" ? "raw units (not given: --units)"
                                                   : units.raw)
    << ".</p></header>\n";
}

// The calibration in the form it is used.
void WriteCalibrationSection(const PageInputs& in, std::ostream& h) {
  const CalibrateResults& results = *in.results;
  const AxisUnits& units = in.units;
  h << "<section id='calibration' class='cal'>\n";
  if (results.calibration) {
    const ChosenCalibration& c = *results.calibration;
    h << "<h2>Calibration: " << Html(MethodInWords(c.method)) << "</h2>\n<p>Chosen: "
      << Html(c.reason) << ".</p>\n"
      << "<p>B = M (b - o) = M b + b0, b in " << Html(units.raw) << ", B "
      << Html(c.field_given ? "in " + units.cal : units.cal)
      << (c.field_given ? " (F = " + Short(c.field_magnitude) + " given)"
                        : std::string(" (|B| = 1 at the local field; --field F gives "
                                      "absolute units)"))
      << ":</p>\n<pre>" << Html(MatrixText(c.calibration.matrix))
      << Html(VectorText("o  = ", c.calibration.offset))
      << Html(VectorText("b0 = ", c.calibration.Bias())) << "</pre>\n<p>";
    if (!in.firmware.empty()) {
      h << "Firmware parameters:";
      for (std::size_t i = 0; i < in.firmware.size(); ++i) {
        h << (i ? ", " : " ") << "<a href='" << Html(in.firmware[i].first) << "'>"
          << Html(in.firmware[i].second) << "</a>";
      }
      h << ".";
      if (!in.firmware_note.empty()) h << ' ' << Html(in.firmware_note);
    } else {
      h << Html(in.firmware_note);
    }
    h << " All values: <a href='result.json'>result.json</a>.</p>\n";
  } else {
    h << "<h2>Calibration: none</h2>\n<p>" << Html(results.no_calibration_reason)
      << "</p><p>The figures show the raw readings. All values: <a "
         "href='result.json'>result.json</a>.</p>\n";
  }
  h << "</section>\n";
}

// The details, folded: every estimator's results as tables.
void WriteDetails(const nlohmann::json& result, const AxisUnits& units, std::ostream& h) {
  const Names names{units.raw, units.cal};
  h << "<h2 class='section' id='details'>Details</h2>\n<p>Every estimator's "
       "results, folded; the raw JSON is <a href='result.json'>result.json</a> (the "
       "output of <code>magcal calibrate --json</code>).</p>\n";
  const char* order[] = {"calibration", "fit", "turntable", "closed_form",
                         "ellipsoid", "nonlinearity", "noise"};
  auto section = [&](const std::string& key) {
    h << "<details><summary>" << Html(names(key)) << "</summary><div class='details-body'>";
    if (key == "closed_form") {
      h << "<p>The paper's constants: <b>literal</b> eqs 6-11 as written "
           "(amplitude = RMS about the mean), <b>sine_fit</b> the least-squares "
           "sine fit per sweep (amplitude = A).</p>";
    }
    h << Render(result[key], names) << "</div></details>\n";
  };
  for (const char* key : order) {
    if (result.contains(key)) section(key);
  }
  for (const auto& [key, value] : result.items()) {
    if (std::find(std::begin(order), std::end(order), key) != std::end(order)) continue;
    section(key);
  }
}

}  // namespace

std::string Page(const PageInputs& in) {
  const Dataset& data = *in.data;
  const CalibrateResults& results = *in.results;
  const nlohmann::json& result = *in.json;
  const AxisUnits& units = in.units;
  std::ostringstream h;
  WriteHead(data, units, h);

  // The verdict.
  h << "<div class='first'>\n";
  VerdictSection(data, results, result, in.cal, units, in.limits, h);
  h << "<div>\n";
  WriteCalibrationSection(in, h);
  VehicleSection(result, h);
  for (const Figure& f : *in.figures) {
    if (f.name == in.key_figure) h << FigureHtml(f, *in.files, "key-figure");
  }
  h << "</div>\n</div>\n";

  // The figures.
  h << "<h2 class='section' id='figures'>Figures</h2>\n";
  if (!in.files->figures_drawn) h << "<p class='warn'>" << Html(in.files->note) << "</p>\n";
  for (const Figure& f : *in.figures) {
    if (f.name != in.key_figure) h << FigureHtml(f, *in.files);
  }

  WriteDetails(result, units, h);
  h << "</body></html>\n";
  return h.str();
}

}  // namespace magcal::cli::internal
