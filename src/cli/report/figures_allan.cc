// The report's figure of a static record: its overlapping Allan deviation
// per channel with the confidence, the white-noise line and the
// recommended tau.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "cli/report/report_parts.h"

namespace magcal::cli::internal {

// The overlapping Allan deviation of the static record (the paper's Fig 8),
// with its confidence, the white-noise line and the recommended tau.
void AllanFigure(const AllanResult& allan, const AxisUnits& units, DataFiles* files,
                 std::vector<Figure>* figures) {
  std::ostringstream dat;
  // The error bars: AllanResult::relative_error, clipped at 0.9 so that the
  // lower bar stays above zero on the log axis.
  dat << "# tau_s oadev_x oadev_y oadev_z relative_error\n";
  for (std::size_t k = 0; k < allan.tau_s.size(); ++k) {
    const double rel = std::min(0.9, allan.relative_error[k]);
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

}  // namespace magcal::cli::internal
