// The mounting rotation check of a log's compass
// (cli/commands/mounting_check.h).
#include "cli/commands/mounting_check.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>

#include "magcal/calibration.h"
#include "magcal/firmware_export.h"
#include "magcal/flight_log.h"
#include "magcal/mounting.h"

namespace magcal::cli {
namespace {

// The table entry of a stored rotation value, or null.
const SensorRotation* Entry(const std::vector<SensorRotation>& table,
                            double value) {
  if (!(value >= 0.0 && value < static_cast<double>(table.size())))
    return nullptr;
  return &table[static_cast<std::size_t>(value)];
}

nlohmann::json ScoreJson(const RotationScore& s) {
  return {{"id", s.id},
          {"name", s.name},
          {"same_as", s.same_as},
          {"dip_rms_deg", s.dip_rms_deg},
          {"dip_mean_deg", s.dip_mean_deg}};
}

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace

MountingResult CheckLogMounting(const Dataset& data,
                                const ChosenCalibration& calibration,
                                const LogContents& log, int index, int slot,
                                double inclination_deg) {
  MountingResult out;
  if (log.format == LogFormat::kNotALog) return out;
  const bool px4 = log.format == LogFormat::kULog;
  const std::vector<SensorRotation>& table =
      px4 ? Px4Rotations() : ArduPilotRotations();
  std::string accel_name;
  const std::vector<Eigen::Vector3d> accel =
      AccelerometerAt(log.accelerometers, data, &accel_name);
  if (accel.empty() || accel.size() != data.samples.size()) {
    out.json = {{"status", "no_accelerometer"},
                {"reason",
                 "the log has no accelerometer spanning the compass's samples: "
                 "the mounting "
                 "rotation is not checked"}};
    return out;
  }
  // The firmware's parameters that turn the two sensors into the body.
  Eigen::Matrix3d accel_to_body = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d field_to_sensor = Eigen::Matrix3d::Identity();
  std::string parameter;  // the parameter that sets the rotation; "": none
  double logged = std::numeric_limits<double>::quiet_NaN();
  bool external = false;
  const int known_external =
      index >= 0 && index < static_cast<int>(log.external.size())
          ? log.external[index]
          : -1;
  if (px4) {
    const double board = LastParameter(log.parameters, "SENS_BOARD_ROT");
    if (const SensorRotation* r = Entry(table, board))
      accel_to_body = r->matrix;
    if (slot >= 0) {
      const double rot = LastParameter(
          log.parameters, "CAL_MAG" + std::to_string(slot) + "_ROT");
      // PX4 takes the device's own flag (Magnetometer::ParametersUpdate);
      // the stored rotation (-1 internal) only where the log has no flag.
      external = known_external >= 0 ? known_external == 1 : rot >= 0.0;
      if (!external) {
        // An internal compass follows the board's rotation.
        parameter = "SENS_BOARD_ROT";
        logged = std::isnan(board) ? 0.0 : board;
      } else if (!std::isnan(rot)) {
        parameter = "CAL_MAG" + std::to_string(slot) + "_ROT";
        logged = rot;
      }
    }
  } else if (slot >= 0) {
    // ArduPilot's MAG and IMU are in the body's axes: an external compass's
    // field after COMPASS_ORIENTn, an internal one's after the board's
    // orientation, as the accelerometer's (so none between them). The slot
    // in force while logging: the one whose COMPASS_DEV_ID* holds the ID.
    const int now = ArduPilotSlotWhileLogging(
        log.parameters,
        index >= 0 && index < static_cast<int>(log.device_ids.size())
            ? log.device_ids[index]
            : 0,
        slot);
    const std::string suffix = now == 0 ? "" : std::to_string(now + 1);
    // COMPASS_EXTERNAL, COMPASS_EXTERN2, COMPASS_EXTERN3.
    external = LastParameter(log.parameters,
                             suffix.empty() ? "COMPASS_EXTERNAL"
                                            : "COMPASS_EXTERN" + suffix) > 0.0;
    if (external) {
      parameter = "COMPASS_ORIENT" + suffix;
      logged = LastParameter(log.parameters, parameter);
      if (std::isnan(logged)) logged = 0.0;
      if (const SensorRotation* r = Entry(table, logged))
        field_to_sensor = r->matrix.transpose();
    } else {
      // Internal: no rotation expected between the two.
      logged = 0.0;
    }
  }
  // The samples at rest: |a| within 5 % of the median.
  std::vector<double> norms;
  for (const Eigen::Vector3d& a : accel) norms.push_back(a.norm());
  std::vector<double> sorted = norms;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2,
                   sorted.end());
  const double g = sorted[sorted.size() / 2];
  const Eigen::Matrix3d p =
      ToGauge(calibration.calibration.matrix, Gauge::kSymmetric);
  const Eigen::Vector3d& o = calibration.calibration.offset;
  const std::size_t step =
      std::max<std::size_t>(1, data.samples.size() / 20000);
  std::vector<Eigen::Vector3d> field, down;
  for (std::size_t i = 0; i < data.samples.size(); i += step) {
    if (!(std::abs(norms[i] - g) <= 0.05 * g)) continue;
    field.push_back(field_to_sensor * (p * (data.samples[i].b - o)));
    down.push_back(accel_to_body * (-accel[i]));
  }
  MountingOptions options;
  options.inclination_deg = inclination_deg;
  const MountingCheck c = CheckMountingRotation(field, down, table, options);
  out.json = {{"status", ToString(c.status)},
              {"reason", c.reason},
              {"accelerometer", accel_name},
              {"samples", c.samples},
              {"tilt_range_deg", c.tilt_range_deg},
              {"against_inclination", c.against_inclination},
              {"inclination_deg", std::isfinite(inclination_deg)
                                      ? nlohmann::json(inclination_deg)
                                      : nlohmann::json(nullptr)},
              {"parameter", parameter.empty() ? nlohmann::json(nullptr)
                                              : nlohmann::json(parameter)},
              {"logged", std::isnan(logged) ? nlohmann::json(nullptr)
                                            : nlohmann::json(logged)}};
  if (c.scores.size() >= 2) {
    out.json["best"] = ScoreJson(c.scores[0]);
    out.json["second"] = ScoreJson(c.scores[1]);
    out.json["margin"] = std::isfinite(c.margin) ? nlohmann::json(c.margin)
                                                 : nlohmann::json(nullptr);
  }
  out.line = "mounting: " + std::string(ToString(c.status)) + ": " + c.reason;
  if (c.status != MountingStatus::kDetermined) return out;
  const RotationScore& best = c.scores[0];
  const auto is_best = [&best](int id) {
    return id == best.id || std::find(best.same_as.begin(), best.same_as.end(),
                                      id) != best.same_as.end();
  };
  if (!std::isnan(logged)) {
    const SensorRotation* now = Entry(table, logged);
    const bool agrees = now != nullptr && is_best(now->id);
    out.json["agrees"] = agrees;
    const std::string what_logged =
        parameter.empty()
            ? std::string(
                  "an internal compass (none expected: it turns with the "
                  "accelerometer)")
            : "the log's " + parameter + " " + Fixed(logged, 0) +
                  (now != nullptr ? " " + now->name
                                  : std::string(" (not in the table)"));
    out.line += "; " + what_logged + (agrees ? ": the same" : ": another");
    if (!agrees) {
      std::string what = log.magnetometers[index] + ": mounted " +
                         std::to_string(best.id) + " " + best.name +
                         " by the dip (RMS " + Fixed(best.dip_rms_deg, 2) +
                         " deg), but " + what_logged;
      if (px4 && external) {
        what += ": a PX4 export writes CAL_MAG" + std::to_string(slot) +
                "_ROT " + std::to_string(best.id);
      } else if (px4) {
        what +=
            ": an internal compass follows SENS_BOARD_ROT with the "
            "accelerometer; a "
            "rotation between them is a board or driver fault, or the compass "
            "is external";
      } else if (external) {
        what += ": set " + parameter + " to " + std::to_string(best.id) +
                " and calibrate again (ArduPilot's offsets are in the rotated "
                "axes)";
      } else {
        what +=
            ": an internal compass turns with the accelerometer; if it is "
            "external, set "
            "COMPASS_EXTERNAL (2: forced) and its COMPASS_ORIENT to " +
            std::to_string(best.id) + ", and calibrate again";
      }
      out.warnings.push_back({WarningCode::kMountingRotationDisagrees, what});
    }
  } else {
    out.json["agrees"] = nullptr;
  }
  if (px4 && external && slot >= 0) {
    out.export_rotation = best.id;
    out.json["export_rotation"] = best.id;
  }
  return out;
}

}  // namespace magcal::cli
