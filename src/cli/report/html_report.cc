// The calibration report: gnuplot figures and one HTML page of the results,
// the verdict and the key figure first, the tables folded below.
#include "cli/report/html_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>

#include "cli/commands/commands.h"
#include "cli/views/format.h"
#include "cli/io.h"
#include "cli/views/json_view.h"
#include "magcal/calibration.h"
#include "magcal/firmware_export.h"
#include "magcal/turntable_fit.h"
#include "magcal/turntable_model.h"
#include "magcal/units.h"

namespace magcal::cli {
namespace {

namespace fs = std::filesystem;
// Free-rotation figures draw at most this many points.
constexpr std::size_t kMaxPlotPoints = 20000;
// The list of the files a report wrote, beside them: a rerun removes those
// of the earlier run it does not write again.
constexpr const char* kManifest = ".magcal-report-files";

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

struct Figure {
  std::string name;     // file stem: NAME.gp draws NAME.png
  std::string alt;      // the image's alternative text: what it shows
  std::string caption;  // under the figure on the page
  std::string script;   // gnuplot commands after the terminal lines
  std::string size = "1000,620";  // pixels
};

const char* kChannel[3] = {"x", "y", "z"};

// The units of the axes: the readings' (raw channels) and the calibrated
// field's (the readings' units where the field magnitude was given, else
// relative to it).
struct AxisUnits {
  std::string raw;  // "uT", ..., or "raw"
  std::string cal;  // the same with a given field, else "relative to F"
  std::string Raw(const std::string& what) const { return what + " (" + raw + ")"; }
  std::string Cal(const std::string& what) const { return what + " (" + cal + ")"; }
};

AxisUnits UnitsOf(const Dataset& data, const CalibrateResults& results) {
  AxisUnits u;
  u.raw = ToString(data.units);
  const bool given = results.calibration && results.calibration->field_given;
  u.cal = !results.calibration ? u.raw : given ? u.raw : "relative to F";
  return u;
}

// The lines every figure starts with: readable tick labels and a grid.
const char* kCommon =
    "set format x '%g'\nset format y '%g'\nset grid lc rgb '#dddddd'\n"
    "set border lc rgb '#444444'\n";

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

void TurntableFigures(const Dataset& data, const CalibrateResults& results,
                      const Calibration& cal, const NonlinearityResult& nonlinearity,
                      const AxisUnits& units,
                      std::vector<std::pair<std::string, std::string>>* files,
                      std::vector<Figure>* figures) {
  const std::vector<SweepConstants>& sine_fits = results.sweep_sine_fits;
  const Eigen::Vector3d noise = results.noise.per_channel;
  const bool have_noise = noise.allFinite();
  const bool have_cal = results.calibration.has_value();
  const double field = have_cal ? results.calibration->field_magnitude : 0.0;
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
    // The radial deviation from the sweep's best circle, as the library
    // reports the nonlinearity.
    const SweepNonlinearity* nl = nullptr;
    for (const SweepNonlinearity& x : nonlinearity.sweeps) {
      if (x.sweep == k) nl = &x;
    }
    for (const Step& s : steps) {
      norm << step_index++ << ' ' << Num(s.mean.norm()) << ' '
           << Num(cal.Apply(s.mean).norm()) << ' ' << SweepIndex(k) << '\n';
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
        << " cal_" << kChannel[p] << " cal_" << kChannel[q]
        << " radial_dev res_x res_y res_z se_x se_y se_z\n";
    const std::size_t i_max = static_cast<std::size_t>(nl->circle.index_at_max);
    const double d_max = nl->circle.max_deviation;
    double raw_extent = 0.0, cal_extent = 0.0, comp_radius = 0.0;
    for (std::size_t i = 0; i < steps.size(); ++i) {
      const Step& s = steps[i];
      const double t = s.angle_deg * kDegToRad;
      const Eigen::Vector3d fit = sine->offset + sine->cos_coefficient * std::cos(t) +
                                  sine->sin_coefficient * std::sin(t);
      const Eigen::Vector3d comp = s.mean - cal.offset;
      const Eigen::Vector3d c = cal.Apply(s.mean);
      const Eigen::Vector3d res = s.mean - fit;
      const double dev = nl->circle.deviations[i];
      raw_extent = std::max({raw_extent, std::abs(s.mean(p)), std::abs(s.mean(q)),
                             std::abs(comp(p)), std::abs(comp(q))});
      cal_extent = std::max({cal_extent, std::abs(c(p)), std::abs(c(q))});
      comp_radius += std::hypot(comp(p), comp(q)) / static_cast<double>(steps.size());
      dat << Num(s.angle_deg);
      for (int j = 0; j < 3; ++j) dat << ' ' << Num(s.mean(j));
      for (int j = 0; j < 3; ++j) dat << ' ' << Num(fit(j));
      dat << ' ' << Num(s.mean(p)) << ' ' << Num(s.mean(q)) << ' ' << Num(comp(p))
          << ' ' << Num(comp(q)) << ' ' << Num(c(p)) << ' ' << Num(c(q)) << ' '
          << Num(dev);
      for (int j = 0; j < 3; ++j) dat << ' ' << Num(res(j));
      // The standard error of a step mean from the pooled noise.
      for (int j = 0; j < 3; ++j) {
        dat << ' ' << (have_noise ? Num(noise(j) / std::sqrt(std::max(1, s.count)))
                                  : std::string("NaN"));
      }
      dat << '\n';
    }
    files->emplace_back(name + ".dat", dat.str());
    const std::string d = Quote(name + ".dat");
    const std::string K = ToString(k);
    const std::string band =
        have_noise
            ? d + " u 1:(-$18):18 w filledcurves lc 1 fs transparent solid 0.15 noborder "
                  "t 'x noise (1 s.e.)', " +
                  d + " u 1:(-$19):19 w filledcurves lc 2 fs transparent solid 0.15 "
                      "noborder t 'y noise', " +
                  d + " u 1:(-$20):20 w filledcurves lc 4 fs transparent solid 0.15 "
                      "noborder t 'z noise', "
            : std::string();
    figures->push_back(
        {name + "_channels",
         "Sweep " + K + ": the three raw channels against the turntable angle with "
             "their fitted sinusoids, and below the residual of each fit with the "
             "noise band.",
         "Sweep " + K + ": each channel against the turntable angle, the step means "
             "as points over the fitted sinusoid c + u cos(theta) + v sin(theta) (the "
             "paper's Fig 3); below, each step's residual from its sinusoid, with the "
             "standard error of a step mean from the pooled within-step noise shaded" +
             (have_noise ? "." : " (not shown: the steps have one sample each)."),
         std::string(kCommon) + "set multiplot title 'Sweep " + K +
             ": channels against the angle'\nset lmargin 12\nset rmargin 22\n"
             "set key outside right top\nset autoscale xfix\n"
             "set size 1,0.64\nset origin 0,0.33\nset format x ''\nset xlabel ''\n"
             "set ylabel " + Quote(units.Raw("reading")) + "\n"
             "plot " + d + " u 1:5 w l lw 1.5 lc 1 t 'fit x', " + d +
             " u 1:6 w l lw 1.5 lc 2 t 'fit y', " + d +
             " u 1:7 w l lw 1.5 lc 4 t 'fit z', " + d +
             " u 1:2 w p pt 7 ps 0.45 lc 1 t 'b_x', " + d +
             " u 1:3 w p pt 7 ps 0.45 lc 2 t 'b_y', " + d +
             " u 1:4 w p pt 7 ps 0.45 lc 4 t 'b_z'\n"
             "set size 1,0.36\nset origin 0,0\nset format x '%g'\nset title ''\n"
             "set xlabel 'turntable angle (deg)'\n"
             "set ylabel " + Quote(units.Raw("residual")) + "\n"
             "plot " + band + d + " u 1:15 w p pt 7 ps 0.35 lc 1 t 'x', " + d +
             " u 1:16 w p pt 7 ps 0.35 lc 2 t 'y', " + d +
             " u 1:17 w p pt 7 ps 0.35 lc 4 t 'z'\nunset multiplot\n",
         "1100,760"});
    const std::string P = kChannel[p], Q = kChannel[q];
    // One scale for the three panels where raw and calibrated share units;
    // a relative calibration gets its own scale. The ideal circle: the
    // calibrated sweep's best-circle radius about the origin, and the raw
    // panels' mean radius where the units differ.
    const bool same_units = units.raw == units.cal;
    const double r_raw = same_units ? radius : comp_radius;
    const double L_raw = Extent({raw_extent, r_raw, same_units ? cal_extent : 0.0});
    const double L_cal = same_units ? L_raw : Extent({cal_extent, radius});
    const std::string range_raw =
        "set xrange [" + Num(-L_raw) + ":" + Num(L_raw) + "]\nset yrange [" +
        Num(-L_raw) + ":" + Num(L_raw) + "]\n";
    const std::string range_cal =
        "set xrange [" + Num(-L_cal) + ":" + Num(L_cal) + "]\nset yrange [" +
        Num(-L_cal) + ":" + Num(L_cal) + "]\n";
    figures->push_back(
        {name + "_lissajous",
         "Sweep " + K + ": Lissajous figures of b_" + P + " against b_" + Q +
             ", raw, offset-compensated and calibrated, each with the ideal circle.",
         "Sweep " + K + ": the turning channels " + P + " and " + Q +
             " raw, offset-compensated and calibrated (the paper's Figs 4-6), " +
             (same_units ? "on one common scale"
                         : "the raw panels on one scale, the calibrated (relative) on "
                           "its own") +
             " with equal aspect; dashed, the ideal circle about the origin (radius " +
             Short(radius) + " " + units.cal + " calibrated" +
             (same_units ? "" : ", " + Short(r_raw) + " " + units.raw + " in the raw panels") +
             ").",
         std::string(kCommon) + "set multiplot layout 1,3 title 'Sweep " + K +
             ": Lissajous figure of b_" + P + ", b_" + Q +
             "'\nset size ratio -1\nunset key\nset parametric\nset trange [0:2*pi]\n" +
             range_raw + "set xlabel " + Quote(units.Raw("b_" + P)) +
             "\nset ylabel " + Quote(units.Raw("b_" + Q)) +
             "\nset title 'raw'\nplot " + d + " u 8:9 w lp pt 7 ps 0.3 lc 1, " +
             Circle(r_raw, "") + "\nset title 'offset compensated'\nplot " + d +
             " u 10:11 w lp pt 7 ps 0.3 lc 2, " + Circle(r_raw, "") + "\n" + range_cal +
             "set xlabel " + Quote(units.Cal("B_" + P)) + "\nset ylabel " +
             Quote(units.Cal("B_" + Q)) + "\nset title 'calibrated'\nplot " + d +
             " u 12:13 w lp pt 7 ps 0.3 lc 4, " + Circle(radius, "") +
             "\nunset parametric\nunset multiplot\n",
         "1500,560"});
    const Step& m = steps[i_max];
    // The expected max |d| from noise alone, as +- lines.
    const double floor = nl->circle.noise_floor;
    const std::string floor_lines =
        std::isfinite(floor) ? ", " + Num(floor) +
                                   " w l dt 2 lw 1.5 lc rgb 'gray40' t 'noise floor', -" +
                                   Num(floor) + " w l dt 2 lw 1.5 lc rgb 'gray40' notitle"
                             : std::string();
    const double dev_max = nl->circle.deviations[i_max];
    figures->push_back(
        {name + "_deviation",
         "Sweep " + K + ": radial deviation of the calibrated points from their best "
             "circle against the angle, with the largest deviation marked and the "
             "noise floor dashed.",
         "Sweep " + K + ": radial deviation of the calibrated points from their "
             "best circle against the angle, with the noise floor (the largest |deviation| "
             "expected from noise alone) dashed; the largest |deviation| (" +
             Short(d_max) + " " + units.cal + ", " + Short(100.0 * d_max / radius) +
             " % of R) at " + Short(m.angle_deg) + " deg is marked.",
         std::string(kCommon) + "set title 'Sweep " + K +
             ": deviation from the circle'\n"
             "set xlabel 'turntable angle (deg)'\nset autoscale xfix\nset ylabel " +
             Quote(units.Cal("radial deviation")) + "\nset key top right\n"
             "plot " + d + " u 1:14 w lp pt 7 ps 0.3 lc 1 t 'deviation', '-' u 1:2 w p "
             "pt 6 ps 2.5 lw 2 lc rgb 'red' t 'max |deviation|'" + floor_lines + "\n" +
             Num(m.angle_deg) + " " + Num(dev_max) + "\ne\n"});
  }
  files->emplace_back("norm.dat", norm.str());
  const std::string field_line =
      have_cal ? ", " + Num(field) + " w l dt 2 lw 1.5 lc rgb 'black' t 'F = " +
                     Short(field) + "'"
               : std::string();
  figures->push_back(
      {"norm",
       "The field magnitude of every step before calibration (raw |b|) and after "
       "(|M (b - o)|).",
       "The field magnitude of every step before (raw |b|, top) and after "
       "calibration (|M (b - o)|, bottom; dashed, the field magnitude F it maps "
       "onto); after, it should be flat to the noise. Steps in recording order, "
       "coloured by sweep (x, y, z).",
       std::string(kCommon) +
           "set multiplot layout 2,1 title 'Norm before and after calibration'\n"
           "unset key\nset autoscale xfix\nset xlabel 'step'\nset palette defined (0 '#1f77b4', 1 "
           "'#2ca02c', 2 '#d62728')\nset cbrange [0:2]\nunset colorbox\n"
           "set ylabel " + Quote(units.Raw("|b|")) + "\nset title 'raw'\n"
           "plot 'norm.dat' u 1:2:4 w p pt 7 ps 0.4 lc palette\n"
           "set ylabel " + Quote(units.Cal("|M (b - o)|")) + "\nset title 'calibrated'\n"
           "plot 'norm.dat' u 1:3:4 w p pt 7 ps 0.4 lc palette" + field_line +
           "\nunset multiplot\n",
       "1000,700"});
}

// The known-angle fit's residual per step, b - (W R_k(-(theta + zero_k)) C_k f
// + o + d_k tau), each sweep in its own panel against the table angle, with
// the step means' noise band: where the model (angles, mounts, a linear
// sensor) holds, the residuals scatter inside it.
void KnownAngleResidualFigure(const Dataset& data, const CalibrateResults& results,
                              const AxisUnits& units,
                              std::vector<std::pair<std::string, std::string>>* files,
                              std::vector<Figure>* figures) {
  if (!results.turntable) return;
  const TurntableFitResult& t = *results.turntable;
  switch (t.summary.status) {
    case TurntableFitStatus::kNotRun:
    case TurntableFitStatus::kTooFewSweeps:
    case TurntableFitStatus::kStartFailed:
      return;  // no fitted model to compare with
    default:
      break;
  }
  const Eigen::Vector3d noise = results.noise.per_channel;
  const bool have_noise = noise.allFinite();
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> w = t.sensor_matrix;
  const double elevation = t.field_elevation_deg * kDegToRad;
  std::ostringstream dat;
  dat << "# per sweep (gnuplot index 0, 1, ...): angle_deg res_x res_y res_z se_x "
         "se_y se_z\n";
  std::vector<Sweep> drawn;
  std::string panels;
  for (Sweep k : data.SweepsPresent()) {
    const int ki = SweepIndex(k);
    if (!std::isfinite(t.residual_rms(ki)) || !std::isfinite(t.angle_zero_deg(ki))) {
      continue;
    }
    const std::vector<Step> steps = data.StepsOf(k);
    if (steps.empty()) continue;
    double lo = steps.front().angle_deg, hi = lo;
    for (const Step& s : steps) {
      lo = std::min(lo, s.angle_deg);
      hi = std::max(hi, s.angle_deg);
    }
    const double mid = 0.5 * (lo + hi);
    const Eigen::Vector3d drift = t.drift_per_turn.col(ki);
    // The fit ran on the angles as recorded or, with --reverse-angles,
    // negated: the direction whose residual RMS is the fit's own.
    auto residuals = [&](double sign, double* rms) {
      std::vector<Eigen::Vector3d> r;
      double sum = 0.0;
      for (const Step& s : steps) {
        const double angle = sign * s.angle_deg;
        const Eigen::Vector3d b = TurntableReading<double>(
            ki, w.data(), t.offset.data(), t.field_magnitude, elevation,
            angle * kDegToRad + t.angle_zero_deg(ki) * kDegToRad, drift.data(),
            (angle - sign * mid) / 360.0);
        r.push_back(s.mean - b);
        sum += r.back().squaredNorm();
      }
      *rms = std::sqrt(sum / (3.0 * static_cast<double>(steps.size())));
      return r;
    };
    double rms_fwd = 0.0, rms_rev = 0.0;
    std::vector<Eigen::Vector3d> res = residuals(1.0, &rms_fwd);
    const std::vector<Eigen::Vector3d> rev = residuals(-1.0, &rms_rev);
    if (std::abs(rms_rev - t.residual_rms(ki)) < std::abs(rms_fwd - t.residual_rms(ki))) {
      res = rev;
    }
    dat << "# sweep " << ToString(k) << "\n";
    for (std::size_t i = 0; i < steps.size(); ++i) {
      dat << Num(steps[i].angle_deg);
      for (int j = 0; j < 3; ++j) dat << ' ' << Num(res[i](j));
      for (int j = 0; j < 3; ++j) {
        dat << ' '
            << (have_noise ? Num(noise(j) / std::sqrt(std::max(1, steps[i].count)))
                           : std::string("NaN"));
      }
      dat << '\n';
    }
    dat << "\n\n";
    const std::string idx = " index " + std::to_string(drawn.size());
    const std::string d = "'known_angle.dat'" + idx;
    const std::string band =
        have_noise ? d + " u 1:(-$5):5 w filledcurves lc 1 fs transparent solid 0.15 "
                         "noborder t 'x noise (1 s.e.)', " +
                         d + " u 1:(-$6):6 w filledcurves lc 2 fs transparent solid "
                             "0.15 noborder t 'y noise', " +
                         d + " u 1:(-$7):7 w filledcurves lc 4 fs transparent solid "
                             "0.15 noborder t 'z noise', "
                   : std::string();
    panels += "set title " +
              Quote(std::string("sweep ") + ToString(k) + ": residual RMS " +
                    Brief(t.residual_rms(ki)) + " " + units.raw + ", " +
                    Brief(t.residual_ratio(ki)) + " x the step noise") +
              "\nplot " + band + d + " u 1:2 w p pt 7 ps 0.4 lc 1 t 'x', " + d +
              " u 1:3 w p pt 7 ps 0.4 lc 2 t 'y', " + d +
              " u 1:4 w p pt 7 ps 0.4 lc 4 t 'z'\n";
    drawn.push_back(k);
  }
  if (drawn.empty()) return;
  files->emplace_back("known_angle.dat", dat.str());
  const std::string n = std::to_string(drawn.size());
  figures->push_back(
      {"known_angle",
       "Known-angle turntable fit: the residual of each channel against the "
       "turntable angle, one panel per sweep, with the noise band of a step mean.",
       std::string("The known-angle fit (status ") + ToString(t.summary.status) +
           "): per sweep, each step's residual from the fitted model b = W R(-theta) "
           "C f + o against the turntable angle, with the standard error of a step "
           "mean from the pooled within-step noise shaded" +
           (have_noise ? "" : " (not shown: the steps have one sample each)") +
           ". Where the angles, the mounts and a linear sensor describe the data, "
           "the residuals stay in the band; a sinusoid left in them points to a "
           "mount or angle error, a harmonic pattern to nonlinearity.",
       std::string(kCommon) + "set multiplot layout " + n +
           ",1 title 'Known-angle fit: residuals per sweep'\n"
           "set key outside right top\nset autoscale xfix\n"
           "set xlabel 'turntable angle (deg)'\n"
           "set ylabel " + Quote(units.Raw("residual")) + "\n" + panels +
           "unset multiplot\n",
       "1100," + std::to_string(120 + 280 * static_cast<int>(drawn.size()))});
}

// The coverage map's grid: equal-area bands in the calibrated direction's
// z component (Archimedes), each cut into sectors of longitude.
constexpr int kCoverageBands = 18;
constexpr int kCoverageSectors = 36;

void FreeRotationFigures(const Dataset& data, const CalibrateResults& results,
                         const Calibration& cal, const AxisUnits& units,
                         std::vector<std::pair<std::string, std::string>>* files,
                         std::vector<Figure>* figures) {
  const std::size_t n = data.samples.size();
  const std::size_t stride = std::max<std::size_t>(1, (n + kMaxPlotPoints - 1) / kMaxPlotPoints);
  const bool have_cal = results.calibration.has_value();
  const double field = have_cal ? results.calibration->field_magnitude : 0.0;
  std::ostringstream dat;
  dat << "# index bx by bz cal_x cal_y cal_z |b| |cal|\n";
  double raw_extent = 0.0, cal_extent = 0.0;
  for (std::size_t i = 0; i < n; i += stride) {
    const Eigen::Vector3d& b = data.samples[i].b;
    const Eigen::Vector3d c = cal.Apply(b);
    raw_extent = std::max(raw_extent, b.cwiseAbs().maxCoeff());
    cal_extent = std::max(cal_extent, c.cwiseAbs().maxCoeff());
    dat << i * data.sample_stride;  // the sample's index in the recording
    for (int j = 0; j < 3; ++j) dat << ' ' << Num(b(j));
    for (int j = 0; j < 3; ++j) dat << ' ' << Num(c(j));
    dat << ' ' << Num(b.norm()) << ' ' << Num(c.norm()) << '\n';
  }
  files->emplace_back("samples.dat", dat.str());
  const bool same_units = units.raw == units.cal;
  const double L_raw = Extent({raw_extent, same_units ? cal_extent : 0.0,
                               same_units ? field : 0.0});
  const double L_cal = same_units ? L_raw : Extent({cal_extent, field});
  auto range = [](double L) {
    return "set xrange [" + Num(-L) + ":" + Num(L) + "]\nset yrange [" + Num(-L) + ":" +
           Num(L) + "]\n";
  };
  std::string s = std::string(kCommon) +
                  "set multiplot layout 2,3 title 'Projections before (top) and after "
                  "(bottom) calibration'\nset size ratio -1\nunset key\n"
                  "set parametric\nset trange [0:2*pi]\n";
  const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
  for (int row = 0; row < 2; ++row) {
    s += range(row == 0 ? L_raw : L_cal);
    for (const auto& pr : pairs) {
      const int a = pr[0] + 2 + 3 * row, b = pr[1] + 2 + 3 * row;
      const std::string X = std::string(row == 0 ? "b_" : "B_") + kChannel[pr[0]];
      const std::string Y = std::string(row == 0 ? "b_" : "B_") + kChannel[pr[1]];
      s += "set xlabel " + Quote(row == 0 ? units.Raw(X) : units.Cal(X)) +
           "\nset ylabel " + Quote(row == 0 ? units.Raw(Y) : units.Cal(Y)) +
           "\nset title '" + (row == 0 ? "raw " : "calibrated ") + kChannel[pr[0]] +
           kChannel[pr[1]] + "'\nplot 'samples.dat' u " + std::to_string(a) + ":" +
           std::to_string(b) + " w p pt 7 ps 0.2 lc " + (row == 0 ? "1" : "4") +
           (row == 1 && have_cal ? ", " + Circle(field, "") : std::string()) + "\n";
    }
  }
  s += "unset parametric\nunset multiplot\n";
  figures->push_back(
      {"projections",
       "The three projections of the samples, raw (top) and calibrated (bottom) with "
       "the reference circle of radius F.",
       "The three projections of the samples before and after calibration" +
           std::string(same_units ? ", on one common scale" : "") +
           " with equal aspect; after, each should fill a disc whose rim is the "
           "dashed circle of radius F = " +
           Short(field) + " " + units.cal + ".",
       s, "1350,900"});
  const std::string field_line =
      have_cal ? ", " + Num(field) + " w l dt 2 lw 1.5 lc rgb 'black' t 'F'"
               : std::string();
  figures->push_back(
      {"norm",
       "The field magnitude of every sample before calibration (raw |b|) and after "
       "(|M (b - o)|).",
       "The field magnitude of every sample before (raw |b|, top) and after "
       "calibration (|M (b - o)|, bottom; dashed, the field magnitude F it maps "
       "onto); after, it should be flat to the noise.",
       std::string(kCommon) +
           "set multiplot layout 2,1 title 'Norm before and after calibration'\n"
           "unset key\nset autoscale xfix\nset xlabel 'sample'\n"
           "set ylabel " + Quote(units.Raw("|b|")) + "\nset title 'raw'\n"
           "plot 'samples.dat' u 1:8 w p pt 7 ps 0.2 lc 1\n"
           "set ylabel " + Quote(units.Cal("|M (b - o)|")) + "\nset title 'calibrated'\n"
           "plot 'samples.dat' u 1:9 w p pt 7 ps 0.2 lc 4" + field_line +
           "\nunset multiplot\n",
       "1000,700"});

  // The coverage map: where on the sphere of calibrated field directions
  // the samples lie, on Lambert's cylindrical equal-area projection
  // (longitude atan2(u_y, u_x) across, u_z up), so equal areas of the map
  // are equal solid angles.
  std::vector<int> count(kCoverageBands * kCoverageSectors, 0);
  int total = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d c = cal.Apply(data.samples[i].b);
    const double r = c.norm();
    if (!(r > 0.0) || !std::isfinite(r)) continue;
    const Eigen::Vector3d u = c / r;
    const int band = std::clamp(
        static_cast<int>(std::floor((u.z() + 1.0) / 2.0 * kCoverageBands)), 0,
        kCoverageBands - 1);
    const double lon = std::atan2(u.y(), u.x()) * kRadToDeg;  // (-180, 180]
    const int sector = std::clamp(
        static_cast<int>(std::floor((lon + 180.0) / 360.0 * kCoverageSectors)), 0,
        kCoverageSectors - 1);
    ++count[band * kCoverageSectors + sector];
    ++total;
  }
  if (total == 0) return;
  int empty = 0;
  std::ostringstream cov;
  cov << "# longitude_deg u_z fraction_of_uniform (cell centres; 0: no samples)\n";
  const double uniform = static_cast<double>(total) / count.size();
  for (int b = 0; b < kCoverageBands; ++b) {
    for (int k = 0; k < kCoverageSectors; ++k) {
      const int c = count[b * kCoverageSectors + k];
      if (c == 0) ++empty;
      cov << Num(-180.0 + (k + 0.5) * 360.0 / kCoverageSectors) << ' '
          << Num(-1.0 + (b + 0.5) * 2.0 / kCoverageBands) << ' ' << Num(c / uniform)
          << '\n';
    }
    cov << '\n';
  }
  files->emplace_back("coverage.dat", cov.str());
  // The colour scale stops at 4 times a uniform cover (denser cells take
  // its darkest colour): the map is about where samples are missing.
  constexpr double top = 4.0;
  figures->push_back(
      {"coverage",
       "Coverage map: the density of the calibrated field directions on the sphere, "
       "equal-area projection, white where there are no samples.",
       "Where the samples lie on the sphere of field directions (calibrated, in the "
       "sensor's frame): Lambert's cylindrical equal-area projection, longitude "
       "atan2(B_y, B_x) across and B_z / |B| up, so equal areas are equal solid "
       "angles. Colour: samples per cell relative to a uniform cover (1 = " +
           Short(uniform) + " samples in each of the " +
           std::to_string(kCoverageBands * kCoverageSectors) +
           " cells; 4 and more take the darkest green); white: no samples (" + std::to_string(empty) + " cells, " +
           Short(100.0 * empty / count.size()) +
           " % of the sphere). The labels mark the field along the sensor's axes.",
       std::string(kCommon) +
           "set title 'Coverage of the sphere of field directions'\n"
           "set xlabel 'longitude atan2(B_y, B_x) (deg)'\n"
           "set ylabel 'B_z / |B| (sin of latitude)'\n"
           "set xrange [-180:180]\nset yrange [-1:1]\nset xtics 60\nset ytics 0.5\n"
           "set size ratio " + Num(2.0 / 360.0 * 180.0 / kPi) + "\n"
           "set cbrange [0:" + Num(top) + "]\nset cblabel 'samples per cell / uniform'\n"
           "set cbtics ('0' 0, '0.5' 0.5, '1' 1, '2' 2, '3' 3, '>= 4' 4)\n"
           "set palette defined (0 'white', 0.001 '#fde0c5', " + Num(0.5 / top) +
           " '#fdae61', " + Num(1.0 / top) + " '#66bd63', 1 '#1a5e20')\n"
           "unset key\nset grid front\n"
           "set label '+x' at 0,0 center front\nset label '-x' at 180,0 right front\n"
           "set label '-x' at -180,0 left front\nset label '+y' at 90,0 center front\n"
           "set label '-y' at -90,0 center front\nset label '+z' at 0,0.93 center front\n"
           "set label '-z' at 0,-0.93 center front\n"
           "plot 'coverage.dat' u 1:2:(" + Num(top) + " < $3 ? " + Num(top) +
           " : $3) w image\n",
       "1100,470"});
}

// The known-angle and free-rotation sweeps of hand turns without angles
// (sweep,bx,by,bz): each sweep's radial deviation against the polar angle
// of the point itself, where the library fitted a circle.
void PolarSweepFigures(const Dataset& data, const CalibrateResults& results,
                       const Calibration& cal, const AxisUnits& units,
                       std::vector<std::pair<std::string, std::string>>* files,
                       std::vector<Figure>* figures) {
  const std::optional<NonlinearityResult>& nonlinearity =
      results.calibration ? results.nonlinearity : results.uncalibrated_nonlinearity;
  if (!nonlinearity) return;
  for (const SweepNonlinearity& nl : nonlinearity->sweeps) {
    if (nl.has_angles || !nl.circle.IsSolutionUsable()) continue;
    std::vector<Eigen::Vector3d> points;
    for (const Sample& s : data.samples) {
      if (s.sweep == nl.sweep) points.push_back(cal.Apply(s.b));
    }
    if (points.size() != nl.circle.deviations.size() || points.empty()) continue;
    const int p = nl.p, q = nl.q;
    const std::string K = ToString(nl.sweep);
    const std::string name = "hand_" + K;
    std::ostringstream dat;
    dat << "# polar_angle_deg cal_" << kChannel[p] << " cal_" << kChannel[q]
        << " radial_dev\n";
    std::vector<std::pair<double, std::size_t>> order;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const double phi = std::atan2(points[i](q) - nl.circle.centre(q),
                                    points[i](p) - nl.circle.centre(p)) * kRadToDeg;
      order.emplace_back(phi, i);
    }
    std::sort(order.begin(), order.end());
    for (const auto& [phi, i] : order) {
      dat << Num(phi) << ' ' << Num(points[i](p)) << ' ' << Num(points[i](q)) << ' '
          << Num(nl.circle.deviations[i]) << '\n';
    }
    files->emplace_back(name + ".dat", dat.str());
    const double floor = nl.circle.noise_floor;
    const std::string floor_lines =
        std::isfinite(floor) ? ", " + Num(floor) +
                                   " w l dt 2 lw 1.5 lc rgb 'gray40' t 'noise floor', -" +
                                   Num(floor) + " w l dt 2 lw 1.5 lc rgb 'gray40' notitle"
                             : std::string();
    const std::string d = Quote(name + ".dat");
    const std::string P = kChannel[p], Q = kChannel[q];
    const double L = Extent({nl.circle.radius + std::abs(nl.circle.centre(p)),
                             nl.circle.radius + std::abs(nl.circle.centre(q))});
    figures->push_back(
        {name,
         "Hand turns about " + K + ": the calibrated turning channels with their "
             "best circle, and the radial deviation against each point's polar angle.",
         "Hand turns about " + K + " (no table angles): left, the calibrated channels " +
             P + " and " + Q + " with their best circle (dashed); right, each point's radial "
             "deviation from the best circle against its own polar angle about the "
             "circle's centre (max " + Short(nl.circle.max_deviation) + " " + units.cal +
             (std::isfinite(floor) ? ", noise floor " + Short(floor) : std::string()) +
             ").",
         std::string(kCommon) + "set multiplot layout 1,2 title 'Hand turns about " +
             K + "'\nunset key\nset size ratio -1\nset parametric\nset trange [0:2*pi]\n"
             "set xrange [" + Num(-L) + ":" + Num(L) + "]\nset yrange [" + Num(-L) +
             ":" + Num(L) + "]\nset xlabel " + Quote(units.Cal("B_" + P)) +
             "\nset ylabel " + Quote(units.Cal("B_" + Q)) +
             "\nset title 'calibrated'\nplot " + d + " u 2:3 w p pt 7 ps 0.3 lc 4, " +
             Num(nl.circle.centre(p)) + "+" + Num(nl.circle.radius) + "*cos(t), " +
             Num(nl.circle.centre(q)) + "+" + Num(nl.circle.radius) +
             "*sin(t) w l dt 2 lw 1.5 lc rgb 'black' notitle" +
             "\nunset parametric\nset size noratio\nset autoscale\nset key top right\n"
             "set xrange [-180:180]\nset xtics 90\n"
             "set xlabel 'polar angle (deg)'\nset ylabel " +
             Quote(units.Cal("radial deviation")) + "\nset title 'deviation'\nplot " + d +
             " u 1:4 w p pt 7 ps 0.3 lc 1 t 'deviation'" + floor_lines +
             "\nunset multiplot\n",
         "1400,600"});
  }
}

// The overlapping Allan deviation of the static record (the paper's Fig 8),
// with its confidence, the white-noise line and the recommended tau.
void AllanFigure(const AllanResult& allan, const AxisUnits& units,
                 std::vector<std::pair<std::string, std::string>>* files,
                 std::vector<Figure>* figures) {
  std::ostringstream dat;
  // The relative 1-sigma uncertainty of the deviation at averaging factor m:
  // about 1 / sqrt(2 (n - 1)) with n = floor(M / m) clusters (IEEE Std 952
  // annex C; the grid's bound, AllanOptions::min_clusters).
  dat << "# tau_s oadev_x oadev_y oadev_z relative_error\n";
  for (std::size_t k = 0; k < allan.tau_s.size(); ++k) {
    const double clusters =
        std::floor(static_cast<double>(allan.samples) / static_cast<double>(allan.m[k]));
    const double rel =
        clusters > 1.0 ? std::min(0.9, 1.0 / std::sqrt(2.0 * (clusters - 1.0))) : 0.9;
    dat << Num(allan.tau_s[k]) << ' ' << Num(allan.oadev(0, k)) << ' '
        << Num(allan.oadev(1, k)) << ' ' << Num(allan.oadev(2, k)) << ' ' << Num(rel)
        << '\n';
  }
  files->emplace_back("allan.dat", dat.str());
  const double tau0 = allan.rate_hz > 0.0 ? 1.0 / allan.rate_hz : 1.0;
  std::string lines;
  for (int j = 0; j < 3; ++j) {
    if (!std::isfinite(allan.white_noise(j))) continue;
    lines += ", " + Num(allan.white_noise(j)) + "*sqrt(" + Num(tau0) + "/x) w l dt 2 lc " +
             std::to_string(j == 2 ? 4 : j + 1) + " t 'white noise " + kChannel[j] +
             " (slope -1/2)'";
  }
  const double tau_rec = static_cast<double>(allan.recommended_samples_per_step) * tau0;
  std::string mark;
  std::string rec_text;
  if (allan.recommended_samples_per_step > 0) {
    rec_text = std::string(allan.minimum_found ? "" : ">= ") + Short(tau_rec) + " s (" +
               std::to_string(allan.recommended_samples_per_step) + " samples per step)";
    // The label on the side of the line with room for it: right of a tau
    // in the grid's lower half (on the log scale), else left.
    const double lo = allan.tau_s.empty() ? tau_rec : allan.tau_s.front();
    const double hi = allan.tau_s.empty() ? tau_rec : allan.tau_s.back();
    const bool right = tau_rec * tau_rec <= lo * hi;
    mark = "set arrow from " + Num(tau_rec) + ", graph 0 to " + Num(tau_rec) +
           ", graph 1 nohead lw 2 lc rgb '#aa0000' front\nset label " +
           Quote("recommended tau " + rec_text) + " at " + Num(tau_rec) +
           (right ? ", graph 0.95 left offset 0.5,0" : ", graph 0.95 right offset -0.5,0") +
           " tc rgb '#aa0000' front\n";
  }
  figures->push_back(
      {"allan",
       "Allan deviation of the static record per channel against tau, log-log, with "
       "error bars, the white-noise slope of -1/2 and the recommended tau marked.",
       "Overlapping Allan deviation of the static record per channel (the paper's Fig "
       "8), with 1-sigma error bars (relative error 1 / sqrt(2 (n - 1)), n = M / m "
       "clusters); dashed, the white-noise line sigma(tau0) sqrt(tau0 / tau) of slope "
       "-1/2; averaging pays while the curves follow it and stops where they turn up" +
           (rec_text.empty() ? std::string(".")
                             : "; the recommended tau, at the minimum of the summed "
                               "variance, is " + rec_text + "."),
       std::string(kCommon) + "set title 'Allan deviation of the static record'\n"
           "set logscale xy\nset format x '%g'\nset format y '%g'\n"
           "set xlabel 'tau (s)'\nset ylabel " +
           Quote(units.Raw("Allan deviation")) + "\nset key bottom left\n" + mark +
           "plot 'allan.dat' u 1:2:($2*(1-$5)):($2*(1+$5)) w yerrorlines pt 7 lc 1 t "
           "'x', '' u 1:3:($3*(1-$5)):($3*(1+$5)) w yerrorlines pt 7 lc 2 t 'y', '' u "
           "1:4:($4*(1-$5)):($4*(1+$5)) w yerrorlines pt 7 lc 4 t 'z'" + lines + "\n"});
}

// ---- The page -------------------------------------------------------------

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

const char* MethodInWords(CalibrationMethod m) {
  switch (m) {
    case CalibrationMethod::kFit:
      return "the norm fit (least squares of |M (b - o)| = F)";
    case CalibrationMethod::kSineFit:
      return "the paper's closed form with a sine fit per sweep";
    case CalibrationMethod::kLiteral:
      return "the paper's closed form, eqs 6-11 as written";
    case CalibrationMethod::kEllipsoid:
      return "the algebraic ellipsoid fit";
    case CalibrationMethod::kTurntable:
      return "the known-angle turntable fit";
    case CalibrationMethod::kAll:
      break;
  }
  return "?";
}

// What to do about a failed estimator, by its named reason.
std::string Advice(const std::string& failure) {
  const std::pair<const char*, const char*> advice[] = {
      {"too_few_points", "record more orientations (steps or samples)"},
      {"single_sweep", "record turns about a second and a third axis"},
      {"coplanar", "the data lie in one plane: turn the sensor about other axes too"},
      {"start_failed", "check the data for outliers or a sensor that saturates"},
      {"not_positive_definite",
       "the data do not determine an ellipsoid: cover more directions"},
      {"no_convergence", "check for outliers; try --robust huber"},
      {"too_few_sweeps", "the known-angle fit needs at least two sweeps with angles"},
      {"angles_reversed", "the table turns the other way: rerun with --reverse-angles"},
      {"large_residuals",
       "the residuals exceed the noise: check the angles and the fixture"},
  };
  for (const auto& [key, what] : advice) {
    if (failure.find(key) != std::string::npos) return what;
  }
  return "";
}

// What to do about a warning, by what it is about.
std::string WarningAdvice(const std::string& warning) {
  const std::pair<const char*, const char*> advice[] = {
      {"coverage:", "turn the sensor towards the white areas of the coverage map and "
                    "record again"},
      {"recording:", "calibrate the still positions alone (--static-detect) or the "
                     "motion alone"},
      {"noise unknown", "record several samples in each orientation (turntable "
                        "steps, or still positions with --static-detect), so that the "
                        "noise floors can be computed"},
      {"do not determine the full model", "cover more directions (see the coverage "
                                          "map): the full model needs them"},
      {"angles_reversed", "the table turns the other way: rerun with --reverse-angles"},
  };
  for (const auto& [key, what] : advice) {
    if (warning.find(key) != std::string::npos) return what;
  }
  return Advice(warning);
}

enum class Level { kGood, kCheck, kFail };

struct Finding {
  Level level;
  std::string text;  // HTML
};

// The evidence of the verdict: each with its level; *noise_known false
// where no noise apart from the fit's residuals is known (free rotation
// without a static record).
std::vector<Finding> Evidence(const Dataset& data, const CalibrateResults& results,
                              const Calibration& cal, const AxisUnits& units,
                              bool* noise_known) {
  std::vector<Finding> out;
  *noise_known = true;
  if (!results.calibration) return out;
  const ChosenCalibration& chosen = *results.calibration;
  const double F = chosen.field_magnitude;
  // The calibrated norm against F, over the points the figures show.
  double sum2 = 0.0, worst = 0.0;
  std::size_t count = 0;
  if (data.kind == DataKind::kTurntable) {
    for (const Step& s : data.steps) {
      const double r = cal.Apply(s.mean).norm() - F;
      sum2 += r * r;
      worst = std::max(worst, std::abs(r));
      ++count;
    }
  } else {
    for (const Sample& s : data.samples) {
      const double r = cal.Apply(s.b).norm() - F;
      sum2 += r * r;
      worst = std::max(worst, std::abs(r));
      ++count;
    }
  }
  if (count > 0) {
    const double rms = std::sqrt(sum2 / static_cast<double>(count));
    double noise = results.nonlinearity ? results.nonlinearity->sphere.radial_noise : NAN;
    // Free rotation has no repeated samples; a static record's white noise
    // sigma_j per sample (the Allan deviation's level at tau0) gives what
    // noise alone does to the norm: at a calibrated direction u,
    // |M (b + e - o)| - |M (b - o)| = u . M e to first order, of variance
    // sum_j (M^T u)_j^2 sigma_j^2, averaged over the samples.
    std::string noise_source = "noise alone";
    if (!(std::isfinite(noise) && noise > 0.0) && data.kind != DataKind::kTurntable &&
        results.allan && results.allan->white_noise.allFinite()) {
      const Eigen::Vector3d var = results.allan->white_noise.cwiseAbs2();
      double sum = 0.0;
      std::size_t used = 0;
      for (const Sample& s : data.samples) {
        const Eigen::Vector3d c = cal.Apply(s.b);
        if (!(c.norm() > 0.0)) continue;
        const Eigen::Vector3d g = cal.matrix.transpose() * (c / c.norm());
        sum += g.cwiseAbs2().dot(var);
        ++used;
      }
      if (used > 0) {
        noise = std::sqrt(sum / static_cast<double>(used));
        noise_source = "the static record's white noise alone";
      }
    }
    std::string t = "Calibrated norm: |M (b - o)| - F has RMS " + Brief(rms) + " " +
                    units.cal + " (" + Brief(100.0 * rms / F) + " % of F), max " +
                    Brief(worst) + " over " + std::to_string(count) +
                    (data.kind == DataKind::kTurntable ? " steps" : " samples");
    Level level = Level::kGood;
    if (std::isfinite(noise) && noise > 0.0) {
      const double ratio = rms / noise;
      t += "; " + noise_source + " gives " + Brief(noise) + " (ratio " + Brief(ratio) +
           ")";
      // The RMS of many residuals scatters by 1 / sqrt(2 N) (2 % for 1000):
      // a quarter above the noise is not chance.
      if (ratio > 1.25) {
        level = Level::kCheck;
        t += ": more than the noise explains (nonlinearity, interference, the "
             "sensor moving within steps, or a noise record from elsewhere)";
      } else {
        t += ": consistent with the noise";
      }
    } else {
      // No noise apart from the fit: the residuals are the noise's estimate,
      // which says nothing against the calibration.
      *noise_known = false;
      t += "; the per-sample noise is not measured apart from the fit (free rotation "
           "without repeated samples), so this RMS is itself its estimate: give a "
           "static record of the sensor with --static to compare it with an "
           "independent one";
    }
    out.push_back({level, Html(t) + "."});
  }
  if (results.nonlinearity) {
    for (const SweepNonlinearity& s : results.nonlinearity->sweeps) {
      const ShapeDeviation& c = s.circle;
      if (!c.IsSolutionUsable()) continue;
      std::string t = std::string("Sweep ") + ToString(s.sweep) +
                      " nonlinearity: max deviation from the circle " +
                      Brief(c.max_deviation) + " " + units.cal + " (" +
                      Brief(c.max_deviation_percent) + " % of R)";
      if (std::isfinite(c.angle_deg_at_max)) t += " at " + Brief(c.angle_deg_at_max) + " deg";
      Level level = Level::kGood;
      if (std::isfinite(c.noise_floor) && c.noise_floor > 0.0) {
        const double ratio = c.max_deviation / c.noise_floor;
        t += ", noise floor " + Brief(c.noise_floor);
        if (ratio > 1.0) {
          level = ratio > 1.5 ? Level::kCheck : Level::kGood;
          t += " (" + Brief(ratio) + " times: " +
               (ratio > 1.5 ? "a deviation the linear model does not remove"
                            : "at the noise") + ")";
        } else {
          t += " (within it)";
        }
      }
      out.push_back({level, Html(t) + "."});
    }
  }
  // Coverage.
  if (data.kind == DataKind::kTurntable) {
    std::string t = "Coverage: sweeps";
    for (Sweep k : data.SweepsPresent()) {
      const std::vector<Step> steps = data.StepsOf(k);
      double lo = 1e300, hi = -1e300;
      for (const Step& s : steps) {
        lo = std::min(lo, s.angle_deg);
        hi = std::max(hi, s.angle_deg);
      }
      t += std::string(" ") + ToString(k) + " (" + std::to_string(steps.size()) +
           " steps over " + Brief(hi - lo) + " deg)";
    }
    const bool all3 = data.SweepsPresent().size() == 3;
    out.push_back({all3 ? Level::kGood : Level::kCheck,
                   Html(t + (all3 ? "" : ": turns about all three axes determine the "
                                         "whole matrix")) + "."});
  } else if (results.coverage && results.coverage->analyzed) {
    const SphereCoverage& c = *results.coverage;
    std::string t = "Coverage: " + Brief(100.0 * c.cell_fraction) + " % of " +
                    std::to_string(c.cell_counts.size()) +
                    " equal-area cells of the sphere hold samples (the coverage map "
                    "below uses finer cells)";
    if (!c.hints.empty()) t += "; " + c.Summary();
    out.push_back({c.hints.empty() ? Level::kGood : Level::kCheck, Html(t) + "."});
  }
  // The offset's standard errors from the chosen estimator.
  const Eigen::Vector3d* se = nullptr;
  if (chosen.method == CalibrationMethod::kFit && results.fit && results.fit->covariance_ok) {
    se = &results.fit->offset_std;
  } else if (chosen.method == CalibrationMethod::kTurntable && results.turntable) {
    se = &results.turntable->offset_std;
  }
  if (se != nullptr && se->allFinite()) {
    out.push_back({Level::kGood, Html("Offset standard errors: " + Brief((*se)(0)) + ", " +
                                      Brief((*se)(1)) + ", " + Brief((*se)(2)) + " " +
                                      units.raw + " (x, y, z).")});
  } else {
    out.push_back({Level::kGood,
                   Html(std::string("Offset standard errors: none from ") +
                        MethodInWords(chosen.method) +
                        " (--method fit or turntable gives them).")});
  }
  // Observability.
  if (results.fit) {
    const FitResult& f = *results.fit;
    if (std::isfinite(f.design_std_ratio) && f.design_std_ratio > 30.0) {
      out.push_back({Level::kCheck,
                     Html("Observability: the offset's standard error is " +
                          Brief(f.design_std_ratio) +
                          " times what as many points over the whole sphere would give: "
                          "cover more directions.")});
    }
    if (!f.model_reason.empty()) {
      out.push_back({Level::kCheck,
                     Html(std::string("Observability: the norm fit used the ") +
                          ToString(f.model) + " model: " + f.model_reason + ".")});
    }
  }
  return out;
}

const char* kStyle =
    "*{box-sizing:border-box}"
    "body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;"
    "max-width:1240px;margin:0 auto;padding:.8em 1.2em;color:#222;line-height:1.35}"
    "h1{font-size:1.35em;margin:.2em 0;overflow-wrap:anywhere}h2{font-size:1.15em;margin:.6em 0 .3em}"
    "h2.section{border-bottom:1px solid #ccc;margin-top:1.6em}"
    "p.what{margin:.2em 0 .6em;color:#444}"
    ".first{display:grid;grid-template-columns:minmax(0,1fr) minmax(0,1.05fr);"
    "gap:1.2em;align-items:start}"
    ".verdict{border-left:6px solid #2e7d32;background:#f1f8f1;padding:.4em .9em}"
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
};

std::string FigureHtml(const Figure& f, const ReportFiles& files, const char* id = nullptr) {
  std::string h = "<figure";
  if (id != nullptr) h += std::string(" id='") + id + "'";
  h += ">";
  if (files.figures_drawn) {
    h += "<img src='" + Html(f.name) + ".png' alt='" + Html(f.alt) + "'>";
  } else {
    h += "<p class='warn'>(figure not drawn: <code>" + Html(f.name) + ".gp</code>)</p>";
  }
  return h + "<figcaption>" + Html(f.caption) + "</figcaption></figure>\n";
}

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

std::string Page(const PageInputs& in) {
  const Dataset& data = *in.data;
  const CalibrateResults& results = *in.results;
  const nlohmann::json& result = *in.json;
  const AxisUnits& units = in.units;
  std::ostringstream h;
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

  // The verdict.
  bool noise_known = true;
  std::vector<Finding> evidence = Evidence(data, results, in.cal, units, &noise_known);
  std::vector<std::string> failures;
  CollectFailures(result, "", &failures);
  Level level = !results.calibration ? Level::kFail : Level::kGood;
  for (const Finding& f : evidence) {
    if (f.level == Level::kCheck && level == Level::kGood) level = Level::kCheck;
  }
  if (level == Level::kGood && !results.warnings.empty()) level = Level::kCheck;
  const char* cls = level == Level::kGood ? "good" : level == Level::kCheck ? "check" : "fail";
  h << "<div class='first'>\n<section id='verdict' class='verdict " << cls << "'>\n<h2>";
  if (level == Level::kFail) {
    h << "Verdict: no calibration";
  } else if (level == Level::kCheck) {
    h << "Verdict: calibrated, with points to check";
  } else if (noise_known) {
    h << "Verdict: good calibration, consistent with the noise";
  } else {
    h << "Verdict: good calibration (the noise estimated from its residuals)";
  }
  h << "</h2>\n";
  // Failures and warnings first, in words, with what to do.
  if (!results.calibration || !failures.empty() || !results.warnings.empty()) {
    h << "<ul class='alerts'>";
    if (!results.calibration) {
      h << "<li class='fail'>No estimator gave a usable calibration: "
        << Html(results.no_calibration_reason) << "</li>";
    }
    for (const std::string& f : failures) {
      const std::string todo = Advice(f);
      h << "<li class='" << (results.calibration ? "check" : "fail") << "'>Failed: "
        << Html(f) << (todo.empty() ? "" : " <span class='todo'>What to do: " +
                                               Html(todo) + ".</span>")
        << "</li>";
    }
    constexpr std::size_t kShown = 4;
    for (std::size_t i = 0; i < results.warnings.size() && i < kShown; ++i) {
      const std::string todo = WarningAdvice(results.warnings[i]);
      h << "<li class='check'>Warning: " << Html(results.warnings[i])
        << (todo.empty() ? "" : " <span class='todo'>What to do: " + Html(todo) +
                                    ".</span>")
        << "</li>";
    }
    if (results.warnings.size() > kShown) {
      h << "<li class='check'><details><summary>" << results.warnings.size() - kShown
        << " more warnings</summary><ul>";
      for (std::size_t i = kShown; i < results.warnings.size(); ++i) {
        h << "<li>" << Html(results.warnings[i]) << "</li>";
      }
      h << "</ul></details></li>";
    }
    h << "</ul>\n";
  }
  if (!evidence.empty()) {
    h << "<h2>Evidence</h2><ul class='evidence'>";
    for (const Finding& f : evidence) {
      h << "<li class='" << (f.level == Level::kGood ? "good" : "check") << "'>"
        << f.text << "</li>";
    }
    h << "</ul>\n";
  }
  h << "</section>\n<div>\n";
  // The calibration in the form it is used.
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

  // The details, folded.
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
  h << "</body></html>\n";
  return h.str();
}

std::string GnuplotScript(const Figure& f, const std::string& output) {
  return "set terminal pngcairo size " + f.size + " font ',11' noenhanced\nset output " +
         Quote(output) + "\n" + f.script + "unset output\n";
}

// The files of an earlier report in `dir`: those its manifest lists that
// are named as a report names them. A file the manifest does not list is
// never removed, whatever its name.
std::set<std::string> EarlierReportFiles(const fs::path& dir) {
  std::set<std::string> out;
  std::ifstream manifest(dir / kManifest);
  for (std::string line; std::getline(manifest, line);) {
    if (IsReportFileName(line)) out.insert(line);
  }
  return out;
}

}  // namespace

bool IsReportFileName(const std::string& name) {
  static const std::regex owned(
      "(index\\.html|result\\.json|px4\\.params|ardupilot\\.parm|"
      "(sweep_[xyz](_channels|_lissajous|_deviation)?|hand_[xyz]|norm|samples|"
      "projections|coverage|allan|known_angle)\\.(png|gp|dat)|"
      "[a-z_]+\\.(png|gp)\\.tmp)");
  return name == kManifest || std::regex_match(name, owned);
}

OutputFolder ReportFolder(const std::string& option, const std::string& dir) {
  return OutputFolder{option, dir, IsReportFileName};
}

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
  const std::set<std::string> earlier = EarlierReportFiles(dir);
  // Without a calibration the figures show the raw readings (the identity),
  // as the JSON's calibration "none" does.
  const Calibration cal =
      results.calibration ? results.calibration->calibration : Calibration();
  const AxisUnits units = UnitsOf(data, results);
  std::vector<std::pair<std::string, std::string>> files;
  std::vector<Figure> figures;
  if (data.kind == DataKind::kTurntable) {
    const std::optional<NonlinearityResult>& nonlinearity =
        results.calibration ? results.nonlinearity : results.uncalibrated_nonlinearity;
    TurntableFigures(data, results, cal,
                     nonlinearity ? *nonlinearity : NonlinearityResult(), units, &files,
                     &figures);
    KnownAngleResidualFigure(data, results, units, &files, &figures);
  } else {
    FreeRotationFigures(data, results, cal, units, &files, &figures);
    PolarSweepFigures(data, results, cal, units, &files, &figures);
  }
  if (results.allan) AllanFigure(*results.allan, units, &files, &figures);

  const nlohmann::json json = ToJson(results);
  files.emplace_back("result.json", json.dump(2) + "\n");
  // The firmware parameters, where the units allow an export.
  std::vector<std::pair<std::string, std::string>> firmware;
  std::string firmware_note;
  if (results.calibration) {
    const ExportInput e = ExportInputOf(*results.calibration, results.units, data.source);
    if (results.units == FieldUnits::kRaw) {
      firmware_note =
          "Firmware parameters (PX4, ArduPilot) need the readings' units: rerun with "
          "--units gauss|mG|uT|nT.";
    } else {
      const std::pair<ExportFormat, std::pair<const char*, const char*>> formats[] = {
          {ExportFormat::kPx4, {"px4.params", "PX4 (QGroundControl file)"}},
          {ExportFormat::kArduPilot, {"ardupilot.parm", "ArduPilot (.parm)"}}};
      for (const auto& [format, file] : formats) {
        try {
          ExportOptions o;
          o.format = format;
          const ExportResult r = ExportCalibration(e, o);
          files.emplace_back(file.first, r.text);
          firmware.emplace_back(file.first, file.second);
          if (!r.within_limits) {
            firmware_note += std::string(file.second) + ": outside the firmware's "
                             "limits (see the file's comments). ";
          }
        } catch (const std::invalid_argument& err) {
          firmware_note += std::string(file.second) + ": " + err.what() + ". ";
        }
      }
    }
  }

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
      const TemporaryFile script_guard(tmp_gp.string()), png_guard(tmp_png.string());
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
  PageInputs page{&data, &results, &json, &figures, &out, units, cal,
                  firmware, firmware_note, "norm"};
  out.page = (dir / "index.html").string();
  WriteFileAtomic(out.page, Page(page));

  // What this report owns now; the earlier report's other files go.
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
  return out;
}

}  // namespace magcal::cli
