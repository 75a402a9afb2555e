// The report's small shared parts: numbers and strings formatted for the
// data files, the gnuplot scripts and the page; the axes' units; the
// scales, circles and noise-floor lines the figures share.
#include "cli/report/report_parts.h"

#include <algorithm>
#include <cmath>

#include "cli/views/format.h"
#include "magcal/units.h"

namespace magcal::cli::internal {

std::string Num(double v) { return Fmt("%.9g", v); }
std::string Short(double v) { return Fmt("%.6g", v); }
std::string Brief(double v) { return std::isfinite(v) ? Fmt("%.3g", v) : "-"; }

std::string Html(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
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

AxisUnits UnitsOf(const Dataset& data, const CalibrateResults& results) {
  AxisUnits u;
  u.raw = ToString(data.units);
  const bool given = results.calibration && results.calibration->field_given;
  u.cal = !results.calibration ? u.raw : given ? u.raw : "relative to F";
  return u;
}

// The largest |coordinate| of points and circles, for a common symmetric
// scale, with a margin.
double Extent(std::initializer_list<double> values) {
  double m = 0.0;
  for (double v : values) {
    if (std::isfinite(v)) m = std::max(m, std::abs(v));
  }
  return m > 0.0 ? 1.08 * m : 1.0;
}

// The circle of radius R about the origin, as a parametric gnuplot term.
std::string Circle(double r, const std::string& title) {
  return Num(r) + "*cos(t), " + Num(r) + "*sin(t) w l dt 2 lw 1.5 lc rgb 'black' " +
         (title.empty() ? std::string("notitle") : "t " + Quote(title));
}

std::string SquareRange(double L) {
  return "set xrange [" + Num(-L) + ":" + Num(L) + "]\nset yrange [" + Num(-L) + ":" +
         Num(L) + "]\n";
}

std::string NoiseFloorLines(double floor) {
  return std::isfinite(floor) ? ", " + Num(floor) +
                                    " w l dt 2 lw 1.5 lc rgb 'gray40' t 'noise floor', -" +
                                    Num(floor) + " w l dt 2 lw 1.5 lc rgb 'gray40' notitle"
                              : std::string();
}

std::string GnuplotScript(const Figure& f, const std::string& output) {
  return "set terminal pngcairo size " + f.size + " font ',11' noenhanced\nset output " +
         Quote(output) + "\n" + f.script + "unset output\n";
}

}  // namespace magcal::cli::internal
