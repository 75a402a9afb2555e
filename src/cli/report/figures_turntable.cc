// The report's figures of turntable data: per sweep its channels against the
// angle, its Lissajous figures and its deviation from the circle; the norm
// of every step; the known-angle fit's residuals.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "cli/report/report_parts.h"
#include "magcal/turntable_fit.h"
#include "magcal/units.h"

namespace magcal::cli::internal {
namespace {

// What the figures of a sweep need from its data file: the extents of the
// raw and offset-compensated (raw_extent) and calibrated turning channels,
// and the mean radius of the compensated points.
struct SweepExtents {
  double raw_extent = 0.0, cal_extent = 0.0, comp_radius = 0.0;
};

// The data file of a sweep turning channels p and q: per step its angle,
// the readings, the sine fit, the turning channels raw, compensated and
// calibrated, the radial deviation, the residuals and the standard error
// of a step mean.
std::string SweepDat(const std::vector<Step>& steps, const SweepConstants& sine,
                     const Calibration& cal, const ShapeDeviation& circle,
                     const Eigen::Vector3d& noise, int p, int q, SweepExtents* e) {
  const bool have_noise = noise.allFinite();
  std::ostringstream dat;
  dat << "# angle_deg bx by bz fit_x fit_y fit_z raw_" << kChannel[p] << " raw_"
      << kChannel[q] << " comp_" << kChannel[p] << " comp_" << kChannel[q]
      << " cal_" << kChannel[p] << " cal_" << kChannel[q]
      << " radial_dev res_x res_y res_z se_x se_y se_z\n";
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const Step& s = steps[i];
    const Eigen::Vector3d fit = sine.SineFitAt(s.angle_deg);
    const Eigen::Vector3d comp = s.mean - cal.offset;
    const Eigen::Vector3d c = cal.Apply(s.mean);
    const Eigen::Vector3d res = s.mean - fit;
    const double dev = circle.deviations[i];
    e->raw_extent = std::max({e->raw_extent, std::abs(s.mean(p)), std::abs(s.mean(q)),
                              std::abs(comp(p)), std::abs(comp(q))});
    e->cal_extent = std::max({e->cal_extent, std::abs(c(p)), std::abs(c(q))});
    e->comp_radius += std::hypot(comp(p), comp(q)) / static_cast<double>(steps.size());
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
  return dat.str();
}

// Sweep K's channels against the angle with their sinusoids, and below
// the residuals with the noise band.
Figure SweepChannelsFigure(const std::string& name, const std::string& K,
                           bool have_noise, const AxisUnits& units) {
  const std::string d = Quote(name + ".dat");
  const std::string band =
      have_noise
          ? d + " u 1:(-$18):18 w filledcurves lc 1 fs transparent solid 0.15 noborder "
                "t 'x noise (1 s.e.)', " +
                d + " u 1:(-$19):19 w filledcurves lc 2 fs transparent solid 0.15 "
                    "noborder t 'y noise', " +
                d + " u 1:(-$20):20 w filledcurves lc 4 fs transparent solid 0.15 "
                    "noborder t 'z noise', "
          : std::string();
  return {name + "_channels",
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
          "1100,760"};
}

// Sweep K's turning channels p, q raw, compensated and calibrated, each
// with the ideal circle (`radius`: the calibrated sweep's best circle's).
Figure SweepLissajousFigure(const std::string& name, const std::string& K, int p, int q,
                            double radius, const SweepExtents& e,
                            const AxisUnits& units) {
  const std::string d = Quote(name + ".dat");
  const std::string P = kChannel[p], Q = kChannel[q];
  // One scale for the three panels where raw and calibrated share units;
  // a relative calibration gets its own scale. The ideal circle: the
  // calibrated sweep's best-circle radius about the origin, and the raw
  // panels' mean radius where the units differ.
  const bool same_units = units.raw == units.cal;
  const double r_raw = same_units ? radius : e.comp_radius;
  const double L_raw = Extent({e.raw_extent, r_raw, same_units ? e.cal_extent : 0.0});
  const double L_cal = same_units ? L_raw : Extent({e.cal_extent, radius});
  const std::string range_raw = SquareRange(L_raw);
  const std::string range_cal = SquareRange(L_cal);
  return {name + "_lissajous",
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
          "1500,560"};
}

// Sweep K's radial deviation from its best circle `circle` against the
// angle, the largest (at step `m`) marked, the noise floor dashed.
Figure SweepDeviationFigure(const std::string& name, const std::string& K, const Step& m,
                            const ShapeDeviation& circle, const AxisUnits& units) {
  const std::string d = Quote(name + ".dat");
  const std::size_t i_max = static_cast<std::size_t>(circle.index_at_max);
  const double d_max = circle.max_deviation;
  const double radius = circle.radius;
  // The expected max |d| from noise alone, as +- lines.
  const std::string floor_lines = NoiseFloorLines(circle.noise_floor);
  const double dev_max = circle.deviations[i_max];
  return {name + "_deviation",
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
              Num(m.angle_deg) + " " + Num(dev_max) + "\ne\n"};
}

// The norm of every step before and after calibration (norm.dat), with
// the field magnitude `field` where there is a calibration.
Figure StepNormFigure(bool have_cal, double field, const AxisUnits& units) {
  const std::string field_line =
      have_cal ? ", " + Num(field) + " w l dt 2 lw 1.5 lc rgb 'black' t 'F = " +
                     Short(field) + "'"
               : std::string();
  return {"norm",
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
          "1000,700"};
}

}  // namespace

void TurntableFigures(const Dataset& data, const CalibrateResults& results,
                      const Calibration& cal, const NonlinearityResult& nonlinearity,
                      const AxisUnits& units, DataFiles* files,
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
    const std::string name = std::string("sweep_") + ToString(k);
    SweepExtents extents;
    files->emplace_back(name + ".dat",
                        SweepDat(steps, *sine, cal, nl->circle, noise, p, q, &extents));
    const std::string K = ToString(k);
    figures->push_back(SweepChannelsFigure(name, K, have_noise, units));
    figures->push_back(
        SweepLissajousFigure(name, K, p, q, nl->circle.radius, extents, units));
    const Step& m = steps[static_cast<std::size_t>(nl->circle.index_at_max)];
    figures->push_back(SweepDeviationFigure(name, K, m, nl->circle, units));
  }
  files->emplace_back("norm.dat", norm.str());
  figures->push_back(StepNormFigure(have_cal, field, units));
}

namespace {

// True when the known-angle fit has a fitted model to compare with.
bool HasFittedModel(const TurntableFitResult& t) {
  switch (t.summary.status) {
    case TurntableFitStatus::kNotRun:
    case TurntableFitStatus::kTooFewSweeps:
    case TurntableFitStatus::kStartFailed:
      return false;  // no fitted model to compare with
    default:
      break;
  }
  return true;
}

// Writes sweep k's block of known_angle.dat: per step the angle, the
// residuals `res` and the standard error of a step mean.
void WriteKnownAngleBlock(Sweep k, const std::vector<Step>& steps,
                          const std::vector<Eigen::Vector3d>& res,
                          const Eigen::Vector3d& noise, std::ostream& dat) {
  const bool have_noise = noise.allFinite();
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
}

// The panel of sweep k (block `index` of known_angle.dat).
std::string KnownAnglePanel(const TurntableFitResult& t, Sweep k, std::size_t index,
                            bool have_noise, const AxisUnits& units) {
  const int ki = SweepIndex(k);
  const std::string idx = " index " + std::to_string(index);
  const std::string d = "'known_angle.dat'" + idx;
  const std::string band =
      have_noise ? d + " u 1:(-$5):5 w filledcurves lc 1 fs transparent solid 0.15 "
                       "noborder t 'x noise (1 s.e.)', " +
                       d + " u 1:(-$6):6 w filledcurves lc 2 fs transparent solid "
                           "0.15 noborder t 'y noise', " +
                       d + " u 1:(-$7):7 w filledcurves lc 4 fs transparent solid "
                           "0.15 noborder t 'z noise', "
                 : std::string();
  return "set title " +
         Quote(std::string("sweep ") + ToString(k) + ": residual RMS " +
               Brief(t.points.residual_rms(ki)) + " " + units.raw + ", " +
               Brief(t.points.residual_ratio(ki)) + " x the step noise") +
         "\nplot " + band + d + " u 1:2 w p pt 7 ps 0.4 lc 1 t 'x', " + d +
         " u 1:3 w p pt 7 ps 0.4 lc 2 t 'y', " + d +
         " u 1:4 w p pt 7 ps 0.4 lc 4 t 'z'\n";
}

}  // namespace

// The known-angle fit's residual per step, b - (W R_k(-(theta + zero_k)) C_k f
// + o + d_k tau), each sweep in its own panel against the table angle, with
// the step means' noise band: where the model (angles, mounts, a linear
// sensor) holds, the residuals scatter inside it.
void KnownAngleResidualFigure(const Dataset& data, const CalibrateResults& results,
                              const AxisUnits& units, DataFiles* files,
                              std::vector<Figure>* figures) {
  if (!results.turntable) return;
  const TurntableFitResult& t = *results.turntable;
  if (!HasFittedModel(t)) return;
  const Eigen::Vector3d noise = results.noise.per_channel;
  const bool have_noise = noise.allFinite();
  std::ostringstream dat;
  dat << "# per sweep (gnuplot index 0, 1, ...): angle_deg res_x res_y res_z se_x "
         "se_y se_z\n";
  std::vector<Sweep> drawn;
  std::string panels;
  for (Sweep k : data.SweepsPresent()) {
    const int ki = SweepIndex(k);
    if (!std::isfinite(t.points.residual_rms(ki)) ||
        !std::isfinite(t.angle_zero_deg(ki))) {
      continue;
    }
    const std::vector<Step> steps = data.StepsOf(k);
    const std::vector<Eigen::Vector3d>& res = t.points.step_residuals[ki];
    if (steps.empty() || res.size() != steps.size()) continue;
    WriteKnownAngleBlock(k, steps, res, noise, dat);
    panels += KnownAnglePanel(t, k, drawn.size(), have_noise, units);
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

}  // namespace magcal::cli::internal
