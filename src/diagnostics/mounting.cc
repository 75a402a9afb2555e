// The mounting rotation check of magcal/mounting.h.
#include "magcal/mounting.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>

namespace magcal {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3d Euler(double roll_deg, double pitch_deg, double yaw_deg) {
  const double r = roll_deg * kPi / 180.0, p = pitch_deg * kPi / 180.0,
               y = yaw_deg * kPi / 180.0;
  return (Eigen::AngleAxisd(y, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(p, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(r, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

struct Entry {
  const char* name;
  double roll, pitch, yaw;
};

// The rotations both tables share, 0-40 (ArduPilot's names; PX4's are the
// same).
constexpr Entry kShared[] = {
    {"ROTATION_NONE", 0, 0, 0},
    {"ROTATION_YAW_45", 0, 0, 45},
    {"ROTATION_YAW_90", 0, 0, 90},
    {"ROTATION_YAW_135", 0, 0, 135},
    {"ROTATION_YAW_180", 0, 0, 180},
    {"ROTATION_YAW_225", 0, 0, 225},
    {"ROTATION_YAW_270", 0, 0, 270},
    {"ROTATION_YAW_315", 0, 0, 315},
    {"ROTATION_ROLL_180", 180, 0, 0},
    {"ROTATION_ROLL_180_YAW_45", 180, 0, 45},
    {"ROTATION_ROLL_180_YAW_90", 180, 0, 90},
    {"ROTATION_ROLL_180_YAW_135", 180, 0, 135},
    {"ROTATION_PITCH_180", 0, 180, 0},
    {"ROTATION_ROLL_180_YAW_225", 180, 0, 225},
    {"ROTATION_ROLL_180_YAW_270", 180, 0, 270},
    {"ROTATION_ROLL_180_YAW_315", 180, 0, 315},
    {"ROTATION_ROLL_90", 90, 0, 0},
    {"ROTATION_ROLL_90_YAW_45", 90, 0, 45},
    {"ROTATION_ROLL_90_YAW_90", 90, 0, 90},
    {"ROTATION_ROLL_90_YAW_135", 90, 0, 135},
    {"ROTATION_ROLL_270", 270, 0, 0},
    {"ROTATION_ROLL_270_YAW_45", 270, 0, 45},
    {"ROTATION_ROLL_270_YAW_90", 270, 0, 90},
    {"ROTATION_ROLL_270_YAW_135", 270, 0, 135},
    {"ROTATION_PITCH_90", 0, 90, 0},
    {"ROTATION_PITCH_270", 0, 270, 0},
    {"ROTATION_PITCH_180_YAW_90", 0, 180, 90},
    {"ROTATION_PITCH_180_YAW_270", 0, 180, 270},
    {"ROTATION_ROLL_90_PITCH_90", 90, 90, 0},
    {"ROTATION_ROLL_180_PITCH_90", 180, 90, 0},
    {"ROTATION_ROLL_270_PITCH_90", 270, 90, 0},
    {"ROTATION_ROLL_90_PITCH_180", 90, 180, 0},
    {"ROTATION_ROLL_270_PITCH_180", 270, 180, 0},
    {"ROTATION_ROLL_90_PITCH_270", 90, 270, 0},
    {"ROTATION_ROLL_180_PITCH_270", 180, 270, 0},
    {"ROTATION_ROLL_270_PITCH_270", 270, 270, 0},
    {"ROTATION_ROLL_90_PITCH_180_YAW_90", 90, 180, 90},
    {"ROTATION_ROLL_90_YAW_270", 90, 0, 270},
    {"ROTATION_ROLL_90_PITCH_68_YAW_293", 90, 68, 293},
    {"ROTATION_PITCH_315", 0, 315, 0},
    {"ROTATION_ROLL_90_PITCH_315", 90, 315, 0},
};

std::vector<SensorRotation> Table(const std::vector<Entry>& entries) {
  std::vector<SensorRotation> t;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    SensorRotation r;
    r.id = static_cast<int>(i);
    r.name = entries[i].name;
    r.roll_deg = entries[i].roll;
    r.pitch_deg = entries[i].pitch;
    r.yaw_deg = entries[i].yaw;
    r.matrix = Euler(r.roll_deg, r.pitch_deg, r.yaw_deg);
    t.push_back(r);
  }
  return t;
}

double Deg(double rad) { return rad * 180.0 / kPi; }

}  // namespace

const std::vector<SensorRotation>& Px4Rotations() {
  static const std::vector<SensorRotation> table = [] {
    std::vector<Entry> e(std::begin(kShared), std::end(kShared));
    // PX4's own from 41 (rotation.h, rot_lookup).
    const Entry more[] = {{"ROTATION_ROLL_270_YAW_180", 270, 0, 180},
                          {"ROTATION_ROLL_270_YAW_270", 270, 0, 270},
                          {"ROTATION_PITCH_90_YAW_180", 0, 90, 180},
                          {"ROTATION_PITCH_9_YAW_180", 0, 9, 180},
                          {"ROTATION_PITCH_45", 0, 45, 0},
                          {"ROTATION_ROLL_270_YAW_225", 270, 0, 225},
                          {"ROTATION_ROLL_270_YAW_315", 270, 0, 315}};
    e.insert(e.end(), std::begin(more), std::end(more));
    return Table(e);
  }();
  return table;
}

const std::vector<SensorRotation>& ArduPilotRotations() {
  static const std::vector<SensorRotation> table = [] {
    std::vector<Entry> e(std::begin(kShared), std::end(kShared));
    e.push_back({"ROTATION_PITCH_7", 0, 7, 0});
    std::vector<SensorRotation> t = Table(e);
    // Entry 38 is applied as an explicit matrix (Vector3::rotate), not by
    // its rounded angles.
    t[38].matrix << 0.143039, 0.368776, -0.918446, -0.332133, -0.856289,
        -0.395546, -0.932324, 0.361625, 0.0;
    return t;
  }();
  return table;
}

const char* ToString(MountingStatus status) {
  switch (status) {
    case MountingStatus::kDetermined:
      return "determined";
    case MountingStatus::kTooFewSamples:
      return "too_few_samples";
    case MountingStatus::kNoRotationFits:
      return "no_rotation_fits";
    case MountingStatus::kAmbiguous:
      break;
  }
  return "ambiguous";
}

MountingCheck CheckMountingRotation(const std::vector<Eigen::Vector3d>& field,
                                    const std::vector<Eigen::Vector3d>& down,
                                    const std::vector<SensorRotation>& table,
                                    const MountingOptions& options) {
  MountingCheck out;
  std::vector<Eigen::Vector3d> b, d;
  const std::size_t n = std::min(field.size(), down.size());
  for (std::size_t i = 0; i < n; ++i) {
    const double fb = field[i].norm(), fd = down[i].norm();
    if (!(fb > 0.0) || !(fd > 0.0) || !std::isfinite(fb) || !std::isfinite(fd))
      continue;
    b.push_back(field[i] / fb);
    d.push_back(down[i] / fd);
  }
  out.samples = b.size();
  if (out.samples < std::max<std::size_t>(options.min_samples, 2)) {
    out.status = MountingStatus::kTooFewSamples;
    out.reason = std::to_string(out.samples) +
                 " pairs of field and accelerometer; the check needs " +
                 std::to_string(std::max<std::size_t>(options.min_samples, 2));
    return out;
  }
  Eigen::Vector3d mean_down = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& v : d) mean_down += v;
  if (mean_down.norm() > 0.0) {
    mean_down.normalize();
    for (const Eigen::Vector3d& v : d) {
      out.tilt_range_deg =
          std::max(out.tilt_range_deg,
                   Deg(std::acos(std::clamp(v.dot(mean_down), -1.0, 1.0))));
    }
  } else {
    out.tilt_range_deg = 180.0;
  }
  out.against_inclination = std::isfinite(options.inclination_deg);
  std::vector<Eigen::Matrix3d> kept;  // the matrix of each score
  for (const SensorRotation& r : table) {
    // One entry a distinct matrix: the lowest id, the others its aliases.
    bool alias = false;
    for (std::size_t k = 0; k < kept.size() && !alias; ++k) {
      if ((kept[k] - r.matrix).cwiseAbs().maxCoeff() < 1e-6) {
        out.scores[k].same_as.push_back(r.id);
        alias = true;
      }
    }
    if (alias) continue;
    kept.push_back(r.matrix);
    std::vector<double> dips(b.size());
    double sum = 0.0;
    for (std::size_t i = 0; i < b.size(); ++i) {
      dips[i] =
          Deg(std::asin(std::clamp((r.matrix * b[i]).dot(d[i]), -1.0, 1.0)));
      sum += dips[i];
    }
    const double mean = sum / static_cast<double>(b.size());
    const double reference =
        out.against_inclination ? options.inclination_deg : mean;
    double ss = 0.0;
    for (double dip : dips) ss += (dip - reference) * (dip - reference);
    RotationScore s;
    s.id = r.id;
    s.name = r.name;
    s.dip_mean_deg = mean;
    s.dip_rms_deg = std::sqrt(ss / static_cast<double>(b.size()));
    out.scores.push_back(s);
  }
  if (out.scores.size() < 2) {
    out.status = MountingStatus::kAmbiguous;
    out.reason =
        "the table has fewer than two distinct rotations: nothing to tell "
        "apart";
    return out;
  }
  std::stable_sort(out.scores.begin(), out.scores.end(),
                   [](const RotationScore& a, const RotationScore& c) {
                     return a.dip_rms_deg < c.dip_rms_deg;
                   });
  const RotationScore& best = out.scores[0];
  const RotationScore& second = out.scores[1];
  out.margin = best.dip_rms_deg > 0.0 ? second.dip_rms_deg / best.dip_rms_deg
                                      : std::numeric_limits<double>::infinity();
  char text[400];
  if (best.dip_rms_deg > options.max_best_rms_deg) {
    out.status = MountingStatus::kNoRotationFits;
    std::snprintf(
        text, sizeof text,
        "even the best rotation, %d %s, leaves the dip %.2f deg RMS from %s "
        "(at most %.2f expected): a mounting not in the table, an "
        "accelerometer "
        "not matched in time, or the vehicle accelerating",
        best.id, best.name.c_str(), best.dip_rms_deg,
        out.against_inclination ? "the inclination" : "its mean",
        options.max_best_rms_deg);
  } else if (!(out.margin >= options.min_margin) ||
             !(second.dip_rms_deg >= options.min_second_rms_deg)) {
    out.status = MountingStatus::kAmbiguous;
    std::snprintf(
        text, sizeof text,
        "%d %s (dip RMS %.2f deg) and %d %s (%.2f deg) fit about as well (the "
        "next needs %.2f times the best and %.1f deg): the attitudes, tilted "
        "at "
        "most %.1f deg, do not tell them apart",
        best.id, best.name.c_str(), best.dip_rms_deg, second.id,
        second.name.c_str(), second.dip_rms_deg, options.min_margin,
        options.min_second_rms_deg, out.tilt_range_deg);
  } else {
    out.status = MountingStatus::kDetermined;
    std::snprintf(
        text, sizeof text,
        "%d %s: dip RMS %.3f deg %s; the next, %d %s, %.2f deg (margin %.1f)",
        best.id, best.name.c_str(), best.dip_rms_deg,
        out.against_inclination ? "from the inclination" : "about its mean",
        second.id, second.name.c_str(), second.dip_rms_deg, out.margin);
  }
  out.reason = text;
  return out;
}

}  // namespace magcal
