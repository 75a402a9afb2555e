// The report's figure of the still intervals --static-detect found: the
// field's magnitude and the accelerometer's against time over the whole
// recording, each interval kept shaded, the runs dropped as too short
// outlined.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "cli/report/report_parts.h"

namespace magcal::cli::internal {
namespace {

// The figure draws at most this many samples of each curve.
constexpr std::size_t kMaxStillPoints = 20000;

// True when every sample has a finite time stamp.
bool HasTimes(const std::vector<Sample>& samples) {
  return std::all_of(samples.begin(), samples.end(),
                     [](const Sample& s) { return std::isfinite(s.t_s); });
}

}  // namespace

void StillIntervalsFigure(const StillRecording& still, const AxisUnits& units,
                          DataFiles* files, std::vector<Figure>* figures) {
  if (still.recording == nullptr || still.detection == nullptr) return;
  const std::vector<Sample>& samples = still.recording->samples;
  const std::size_t n = samples.size();
  if (n == 0) return;
  const bool accel = still.accel != nullptr && still.accel->size() == n;
  const bool times = HasTimes(samples);
  const double t0 = times ? samples.front().t_s : 0.0;
  // The abscissa of sample i: seconds from the first sample, else its index.
  auto x = [&](std::size_t i) {
    return times ? samples[i].t_s - t0 : static_cast<double>(i);
  };
  const std::size_t stride =
      std::max<std::size_t>(1, (n + kMaxStillPoints - 1) / kMaxStillPoints);
  std::ostringstream dat;
  dat << "# " << (times ? "t_s" : "sample") << " |b|" << (accel ? " |a|" : "")
      << "\n";
  auto row = [&](std::size_t i) {
    dat << Num(x(i)) << ' ' << Num(samples[i].b.norm());
    if (accel) dat << ' ' << Num((*still.accel)[i].norm());
    dat << '\n';
  };
  for (std::size_t i = 0; i < n; i += stride) row(i);
  // The last sample too, so that the axis ends where the recording does.
  if ((n - 1) % stride != 0) row(n - 1);
  files->emplace_back("still_intervals.dat", dat.str());

  // The intervals as rectangles behind both panels: kept shaded green,
  // dropped outlined grey. An interval spans its first sample to its last.
  const StaticDetection& d = *still.detection;
  std::string rects;
  int id = 1;
  const int last = static_cast<int>(n) - 1;
  auto span = [&](int begin, int end) {
    const int b = std::clamp(begin, 0, last);
    const int e = std::clamp(end - 1, b, last);
    return Num(x(static_cast<std::size_t>(b))) + ", graph 0 to " +
           Num(x(static_cast<std::size_t>(e))) + ", graph 1";
  };
  for (const StaticInterval& s : d.intervals) {
    rects += "set object " + std::to_string(id++) + " rect from " +
             span(s.begin, s.end) +
             " fc rgb '#9fd39f' fs solid 0.45 noborder behind\n";
  }
  for (const DroppedInterval& s : d.dropped) {
    rects += "set object " + std::to_string(id++) + " rect from " +
             span(s.begin, s.end) +
             " fc rgb '#bbbbbb' fs empty border lc rgb '#999999' behind\n";
  }
  const std::string xlabel =
      times ? "time from the first sample (s)" : "sample";
  std::string s =
      std::string(kCommon) + "set multiplot layout " + (accel ? "2" : "1") +
      ",1 title 'Still intervals found (shaded)'\nunset key\nset autoscale "
      "xfix\nset lmargin 12\n" +
      rects + "set xlabel " + Quote(xlabel) + "\nset ylabel " +
      Quote(units.Raw("|b|")) +
      "\nset title 'field magnitude'\nplot 'still_intervals.dat' u 1:2 w l "
      "lw 1 lc 1\n";
  if (accel) {
    s += "set ylabel '|a| (m/s^2)'\nset title " +
         Quote("accelerometer magnitude (" + still.accel_name + ")") +
         "\nplot 'still_intervals.dat' u 1:3 w l lw 1 lc 4\n";
  }
  s += "unset multiplot\n";
  const std::string dropped = d.dropped.empty()
                                  ? std::string()
                                  : "; outlined, the " +
                                        std::to_string(d.dropped.size()) +
                                        " still runs not kept (their reasons: "
                                        "result.json, static_detect.dropped)";
  figures->push_back(
      {"still_intervals",
       "The field magnitude" +
           std::string(accel ? " and the accelerometer magnitude" : "") +
           " against " + (times ? "time" : "sample") +
           " over the whole recording, the still intervals found shaded.",
       "The whole recording, " + std::to_string(n) + " samples" +
           (stride > 1 ? " (every " + std::to_string(stride) + "th drawn)"
                       : std::string()) +
           ": the field magnitude |b|" +
           (accel ? " (top) and the accelerometer magnitude |a| (bottom; an "
                    "interval must "
                    "be still in both)"
                  : std::string()) +
           "; shaded, the " + std::to_string(d.intervals.size()) +
           " still intervals, the positions calibrated (each its mean with its "
           "standard error)" +
           dropped + ". " + d.summary + ".",
       s, accel ? "1200,760" : "1200,460"});
}

}  // namespace magcal::cli::internal
