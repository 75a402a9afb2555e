// The report's figures of free-rotation data: the three projections before
// and after calibration, the norm of every sample, the coverage map of the
// field directions, and the hand turns about an axis without angles.
#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

#include <Eigen/Dense>

#include "cli/report/report_parts.h"
#include "magcal/units.h"

namespace magcal::cli::internal {
namespace {

// Free-rotation figures draw at most this many points.
constexpr std::size_t kMaxPlotPoints = 20000;

// The coverage map's grid: equal-area bands in the calibrated direction's
// z component (Archimedes), each cut into sectors of longitude.
constexpr int kCoverageBands = 18;
constexpr int kCoverageSectors = 36;

// samples.dat: at most kMaxPlotPoints samples, raw and calibrated, with
// their norms; *raw_extent and *cal_extent their largest |coordinate|.
std::string SamplesDat(const Dataset& data, const Calibration& cal, double* raw_extent,
                       double* cal_extent) {
  const std::size_t n = data.samples.size();
  const std::size_t stride = std::max<std::size_t>(1, (n + kMaxPlotPoints - 1) / kMaxPlotPoints);
  std::ostringstream dat;
  dat << "# index bx by bz cal_x cal_y cal_z |b| |cal|\n";
  for (std::size_t i = 0; i < n; i += stride) {
    const Eigen::Vector3d& b = data.samples[i].b;
    const Eigen::Vector3d c = cal.Apply(b);
    *raw_extent = std::max(*raw_extent, b.cwiseAbs().maxCoeff());
    *cal_extent = std::max(*cal_extent, c.cwiseAbs().maxCoeff());
    dat << i * data.sample_stride;  // the sample's index in the recording
    for (int j = 0; j < 3; ++j) dat << ' ' << Num(b(j));
    for (int j = 0; j < 3; ++j) dat << ' ' << Num(c(j));
    dat << ' ' << Num(b.norm()) << ' ' << Num(c.norm()) << '\n';
  }
  return dat.str();
}

// The three projections of the samples, raw (top) and calibrated (bottom)
// with the circle of radius `field` where there is a calibration.
Figure ProjectionsFigure(double raw_extent, double cal_extent, bool have_cal,
                         double field, const AxisUnits& units) {
  const bool same_units = units.raw == units.cal;
  const double L_raw = Extent({raw_extent, same_units ? cal_extent : 0.0,
                               same_units ? field : 0.0});
  const double L_cal = same_units ? L_raw : Extent({cal_extent, field});
  std::string s = std::string(kCommon) +
                  "set multiplot layout 2,3 title 'Projections before (top) and after "
                  "(bottom) calibration'\nset size ratio -1\nunset key\n"
                  "set parametric\nset trange [0:2*pi]\n";
  const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
  for (int row = 0; row < 2; ++row) {
    s += SquareRange(row == 0 ? L_raw : L_cal);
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
  return {"projections",
          "The three projections of the samples, raw (top) and calibrated (bottom) with "
          "the reference circle of radius F.",
          "The three projections of the samples before and after calibration" +
              std::string(same_units ? ", on one common scale" : "") +
              " with equal aspect; after, each should fill a disc whose rim is the "
              "dashed circle of radius F = " +
              Short(field) + " " + units.cal + ".",
          s, "1350,900"};
}

// The norm of every sample drawn before and after calibration.
Figure SampleNormFigure(bool have_cal, double field, const AxisUnits& units) {
  const std::string field_line =
      have_cal ? ", " + Num(field) + " w l dt 2 lw 1.5 lc rgb 'black' t 'F'"
               : std::string();
  return {"norm",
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
          "1000,700"};
}

// The samples in each cell of the coverage map's grid (band-major), every
// sample's calibrated direction counted; *total the samples counted.
std::vector<int> CoverageCounts(const Dataset& data, const Calibration& cal, int* total) {
  std::vector<int> count(kCoverageBands * kCoverageSectors, 0);
  for (std::size_t i = 0; i < data.samples.size(); ++i) {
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
    ++(*total);
  }
  return count;
}

// coverage.dat: each cell's centre and its count relative to `uniform`;
// *empty the cells without samples.
std::string CoverageDat(const std::vector<int>& count, double uniform, int* empty) {
  std::ostringstream cov;
  cov << "# longitude_deg u_z fraction_of_uniform (cell centres; 0: no samples)\n";
  for (int b = 0; b < kCoverageBands; ++b) {
    for (int k = 0; k < kCoverageSectors; ++k) {
      const int c = count[b * kCoverageSectors + k];
      if (c == 0) ++(*empty);
      cov << Num(-180.0 + (k + 0.5) * 360.0 / kCoverageSectors) << ' '
          << Num(-1.0 + (b + 0.5) * 2.0 / kCoverageBands) << ' ' << Num(c / uniform)
          << '\n';
    }
    cov << '\n';
  }
  return cov.str();
}

// The coverage map of coverage.dat: `uniform` samples a cell in a uniform
// cover, `empty` of `cells` cells without samples.
Figure CoverageFigure(double uniform, int empty, std::size_t cells) {
  // The colour scale stops at 4 times a uniform cover (denser cells take
  // its darkest colour): the map is about where samples are missing.
  constexpr double top = 4.0;
  return {"coverage",
          "Coverage map: the density of the calibrated field directions on the sphere, "
          "equal-area projection, white where there are no samples.",
          "Where the samples lie on the sphere of field directions (calibrated, in the "
          "sensor's frame): Lambert's cylindrical equal-area projection, longitude "
          "atan2(B_y, B_x) across and B_z / |B| up, so equal areas are equal solid "
          "angles. Colour: samples per cell relative to a uniform cover (1 = " +
              Short(uniform) + " samples in each of the " +
              std::to_string(kCoverageBands * kCoverageSectors) +
              " cells; 4 and more take the darkest green); white: no samples (" + std::to_string(empty) + " cells, " +
              Short(100.0 * empty / cells) +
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
          "1100,470"};
}

}  // namespace

void FreeRotationFigures(const Dataset& data, const CalibrateResults& results,
                         const Calibration& cal, const AxisUnits& units,
                         DataFiles* files, std::vector<Figure>* figures) {
  // No samples (--static-detect found no still interval): nothing to draw,
  // and gnuplot fails on an empty data file.
  if (data.samples.empty()) return;
  const bool have_cal = results.calibration.has_value();
  const double field = have_cal ? results.calibration->field_magnitude : 0.0;
  double raw_extent = 0.0, cal_extent = 0.0;
  files->emplace_back("samples.dat", SamplesDat(data, cal, &raw_extent, &cal_extent));
  figures->push_back(ProjectionsFigure(raw_extent, cal_extent, have_cal, field, units));
  figures->push_back(SampleNormFigure(have_cal, field, units));

  // The coverage map: where on the sphere of calibrated field directions
  // the samples lie, on Lambert's cylindrical equal-area projection
  // (longitude atan2(u_y, u_x) across, u_z up), so equal areas of the map
  // are equal solid angles.
  int total = 0;
  const std::vector<int> count = CoverageCounts(data, cal, &total);
  if (total == 0) return;
  int empty = 0;
  const double uniform = static_cast<double>(total) / count.size();
  files->emplace_back("coverage.dat", CoverageDat(count, uniform, &empty));
  figures->push_back(CoverageFigure(uniform, empty, count.size()));
}

namespace {

// The data file of hand turns `nl` through the calibrated `points`: each
// point's polar angle about the circle's centre, its turning channels and
// its radial deviation, in the order of the angle.
std::string HandSweepDat(const SweepNonlinearity& nl,
                         const std::vector<Eigen::Vector3d>& points) {
  const int p = nl.p, q = nl.q;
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
  return dat.str();
}

// The figure of hand turns `nl` (file stem `name`): the calibrated turning
// channels with their best circle, and the radial deviation against the
// polar angle.
Figure HandSweepFigure(const SweepNonlinearity& nl, const std::string& name,
                       const AxisUnits& units) {
  const int p = nl.p, q = nl.q;
  const std::string K = ToString(nl.sweep);
  const double floor = nl.circle.noise_floor;
  const std::string floor_lines = NoiseFloorLines(floor);
  const std::string d = Quote(name + ".dat");
  const std::string P = kChannel[p], Q = kChannel[q];
  const double L = Extent({nl.circle.radius + std::abs(nl.circle.centre(p)),
                           nl.circle.radius + std::abs(nl.circle.centre(q))});
  return {name,
          "Hand turns about " + K + ": the calibrated turning channels with their "
              "best circle, and the radial deviation against each point's polar angle.",
          "Hand turns about " + K + " (no table angles): left, the calibrated channels " +
              P + " and " + Q + " with their best circle (dashed); right, each point's radial "
              "deviation from the best circle against its own polar angle about the "
              "circle's centre (max " + Short(nl.circle.max_deviation) + " " + units.cal +
              (std::isfinite(floor) ? ", noise floor " + Short(floor) : std::string()) +
              ").",
          std::string(kCommon) + "set multiplot layout 1,2 title 'Hand turns about " +
              K + "'\nunset key\nset size ratio -1\nset parametric\nset trange [0:2*pi]\n" +
              SquareRange(L) + "set xlabel " + Quote(units.Cal("B_" + P)) +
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
          "1400,600"};
}

}  // namespace

// The known-angle and free-rotation sweeps of hand turns without angles
// (sweep,bx,by,bz): each sweep's radial deviation against the polar angle
// of the point itself, where the library fitted a circle.
void PolarSweepFigures(const Dataset& data, const CalibrateResults& results,
                       const Calibration& cal, const AxisUnits& units,
                       DataFiles* files, std::vector<Figure>* figures) {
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
    const std::string name = "hand_" + std::string(ToString(nl.sweep));
    files->emplace_back(name + ".dat", HandSweepDat(nl, points));
    figures->push_back(HandSweepFigure(nl, name, units));
  }
}

}  // namespace magcal::cli::internal
