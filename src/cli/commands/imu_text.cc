// The joint fit's readable report (cli/commands/imu_text.h).
#include "cli/commands/imu_text.h"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "cli/commands/imu_options.h"
#include "cli/commands/imu_spreads.h"
#include "cli/views/format.h"

namespace magcal::cli {

std::vector<Warning> AllWarnings(const ImuInput& input, const ImuFitResult& r) {
  std::vector<Warning> all = input.warnings;
  all.insert(all.end(), r.warnings.begin(), r.warnings.end());
  return all;
}

std::string PosesFrom(const ImuInput& input) {
  switch (input.source) {
    case ImuPoseSource::kRows:
      return " (one row a pose)";
    case ImuPoseSource::kSteps:
      return " (each a turntable step's means)";
    case ImuPoseSource::kIntervals:
      return " (each a still interval's means)";
    case ImuPoseSource::kLogIntervals:
      return " (each a still interval's means: " + input.mag_series + " with " +
             input.accel_series + ")";
  }
  return "";
}

std::string ImuText(const std::string& source, const ImuCliOptions& imu,
                    double field, const ImuInput& input,
                    const ImuFitResult& r) {
  const std::vector<ImuPose>& poses = input.poses;
  std::ostringstream out;
  char buf[256];
  out << "magcal imu (the magnetometer with its accelerometer): " << source
      << ", " << r.poses << " poses" << PosesFrom(input) << "\n";
  if (input.source == ImuPoseSource::kIntervals ||
      input.source == ImuPoseSource::kLogIntervals) {
    out << "  static-detect: " << input.detection.summary << "\n";
  }
  for (const Warning& w : AllWarnings(input, r)) {
    out << "  WARNING: " << w.message << "\n";
  }
  if (!r.IsSolutionUsable()) {
    out << "  NO CALIBRATION (" << ToString(r.status) << "): " << r.message
        << "\n";
    if (r.status == ImuFitStatus::kTooManyPoses &&
        input.source == ImuPoseSource::kRows) {
      out << "  a recording, every sample a row? --static-detect fits the "
             "means of its still intervals\n";
    }
    return out.str();
  }
  out << "  magnetometer into the accelerometer's axes, B = M (b - o):\n"
      << "    M = "
      << FormatVector(r.magnetometer.matrix.row(0).transpose(), " %13.6g")
      << "\n"
      << "        "
      << FormatVector(r.magnetometer.matrix.row(1).transpose(), " %13.6g")
      << "\n"
      << "        "
      << FormatVector(r.magnetometer.matrix.row(2).transpose(), " %13.6g")
      << "\n"
      << "    o = " << FormatVector(r.magnetometer.offset, " %13.6g") << "\n";
  const Spreads spreads =
      SpreadsOf(r, poses, imu.gravity, field > 0.0 ? field : 1.0);
  std::snprintf(
      buf, sizeof buf,
      "  accelerometer: offset (%.6g, %.6g, %.6g); norm spread %.3g %%, "
      "magnetometer's %.3g %%\n",
      r.accelerometer.offset(0), r.accelerometer.offset(1),
      r.accelerometer.offset(2), 100.0 * spreads.accel_norm,
      100.0 * spreads.mag_norm);
  out << buf;
  std::snprintf(
      buf, sizeof buf,
      "  rotation to the accelerometer %.3f +- %.3f deg; dip %.3f +- %.3f deg "
      "(spread over the poses %.3f deg; as recorded %.3f deg)\n"
      "  predicted heading error (level, 1 sigma): RMS %.3f deg, max %.3f "
      "deg\n",
      r.alignment_angle_deg, r.alignment_angle_std_deg, r.dip_deg,
      r.dip_std_deg, spreads.dip, spreads.raw_dip, r.heading_error_rms_deg,
      r.heading_error_max_deg);
  out << buf;
  if (!r.azimuth_error_per_pose_deg.empty()) {
    std::vector<double> e = r.azimuth_error_per_pose_deg;
    std::sort(e.begin(), e.end());
    const std::size_t m = e.size() / 2;
    const double median = e.size() % 2 == 1 ? e[m] : 0.5 * (e[m - 1] + e[m]);
    std::snprintf(buf, sizeof buf,
                  "  predicted azimuth error of (%.3f, %.3f, %.3f) at the "
                  "poses (1 sigma): median %.3f deg, largest %.3f deg\n",
                  r.azimuth_axis(0), r.azimuth_axis(1), r.azimuth_axis(2),
                  median, e.back());
    out << buf;
  }
  if (r.heading_error_by_heading_deg.size() == 360) {
    out << "  predicted heading error by heading (deg):";
    for (int psi = 0; psi < 360; psi += 45) {
      std::snprintf(buf, sizeof buf, " %d: %.3f", psi,
                    r.heading_error_by_heading_deg[psi]);
      out << buf;
    }
    out << "\n";
  }
  if (r.pointing_axis.allFinite()) {
    std::snprintf(buf, sizeof buf,
                  "  pointing axis (%s nominal) %.3f +- %.3f deg off it: "
                  "(%.5f, %.5f, %.5f) in the body\n",
                  imu.axis.c_str(), r.pointing_axis_angle_deg,
                  r.pointing_axis_std_deg, r.pointing_axis(0),
                  r.pointing_axis(1), r.pointing_axis(2));
    out << buf;
    const std::vector<std::vector<std::size_t>> groups =
        RollsOf(imu.rolls, poses.size());
    for (std::size_t g = 0; g < groups.size() && g < r.targets.size(); ++g) {
      const RollSpread s = SpreadOf(r, poses, groups[g]);
      std::snprintf(buf, sizeof buf,
                    "  roll %zu (poses %zu-%zu): azimuth %.2f deg (spread "
                    "%.2f), inclination %.2f deg (spread %.2f)\n",
                    g + 1, groups[g].front() + 1, groups[g].back() + 1,
                    r.targets[g].azimuth_deg, s.azimuth,
                    r.targets[g].inclination_deg, s.inclination);
      out << buf;
    }
  }
  return out.str();
}

}  // namespace magcal::cli
