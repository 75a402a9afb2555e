// The joint fit's options (cli/commands/imu_options.h, commands.h): their
// registration and the parsing of --axis and --rolls.
#include "cli/commands/imu_options.h"

#include <CLI/CLI.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli/commands/commands.h"
#include "cli/location.h"
#include "magcal/firmware_export.h"
#include "magcal/units.h"

namespace magcal::cli {

Eigen::Vector3d AxisOf(const std::string& text) {
  if (text.size() == 2 && (text[0] == '+' || text[0] == '-') &&
      text[1] >= 'x' && text[1] <= 'z') {
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    e(text[1] - 'x') = text[0] == '+' ? 1.0 : -1.0;
    return e;
  }
  throw CLI::ValidationError(
      "--axis", "expected +x, -x, +y, -y, +z or -z, found '" + text + "'");
}

Eigen::Matrix3d AccelAxesOf(const std::string& text,
                            const std::string& option) {
  if (text.empty()) return Eigen::Matrix3d::Identity();
  Eigen::Matrix3d p = Eigen::Matrix3d::Zero();
  bool used[3] = {false, false, false};
  bool ok = text.size() == 6;
  for (int j = 0; ok && j < 3; ++j) {
    const char sign = text[2 * j], axis = text[2 * j + 1];
    ok = (sign == '+' || sign == '-') && axis >= 'x' && axis <= 'z' &&
         !used[axis - 'x'];
    if (ok) {
      used[axis - 'x'] = true;
      p(j, axis - 'x') = sign == '+' ? 1.0 : -1.0;
    }
  }
  if (!ok) {
    throw CLI::ValidationError(
        option,
        "expected the body's x, y and z as signed accelerometer axes, each "
        "axis once, like +y+x-z (body x = accelerometer +y), found '" +
            text + "'");
  }
  return p;
}

std::vector<std::vector<std::size_t>> RollsOf(const std::string& text,
                                              std::size_t poses) {
  std::vector<std::vector<std::size_t>> groups;
  if (!text.empty() && text.back() == ',') {
    throw CLI::ValidationError(
        "--rolls", "expected ranges like 9-16,17-24, found a trailing comma");
  }
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    unsigned long first = 0, last = 0;
    char dash = 0, extra = 0;
    std::istringstream range(item);
    if (!(range >> first >> dash >> last) || dash != '-' || (range >> extra) ||
        first < 1 || last <= first) {
      throw CLI::ValidationError(
          "--rolls",
          "expected ranges of pose numbers like 9-16,17-24 "
          "(first < last, from 1), found '" +
              item + "'");
    }
    if (last > poses) {
      throw CLI::ValidationError(
          "--rolls", "'" + item + "' names pose " + std::to_string(last) +
                         "; the file has " + std::to_string(poses) + " poses");
    }
    std::vector<std::size_t> g;
    for (unsigned long i = first; i <= last; ++i) g.push_back(i - 1);
    for (const std::vector<std::size_t>& h : groups) {
      if (!(g.back() < h.front() || g.front() > h.back())) {
        throw CLI::ValidationError("--rolls",
                                   "'" + item + "' overlaps another roll");
      }
    }
    groups.push_back(g);
  }
  if (groups.empty()) {
    throw CLI::ValidationError("--rolls", "expected ranges like 9-16,17-24");
  }
  return groups;
}

double AccelMs2PerUnit(const std::string& units, double gravity) {
  if (units == "g") return kStandardGravity;
  if (units == "m/s2") return 1.0;
  return gravity < 3.0 ? kStandardGravity : 1.0;
}

void AddImuCliOptions(CLI::App* cmd, ImuCliOptions* options) {
  cmd->add_option("--accel-columns", options->accel_columns,
                  "imu: the accelerometer's three columns (default ax,ay,az)")
      ->delimiter(',')
      ->expected(3);
  cmd->add_option("--gravity", options->gravity,
                  "imu: |g| in the accelerometer's units: 1 for g (a CSV "
                  "file's default), 9.80665 for m/s^2 (a log's default)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--accel-units", options->accel_units,
                  "imu: the accelerometer's units, g (|g| = 1) or m/s2 (|g| = "
                  "9.80665); or give |g| itself with --gravity")
      ->check(CLI::IsMember({"g", "m/s2"}))
      ->excludes("--gravity");
  cmd->add_option(
         "--accel-sign", options->accel_sign,
         "imu: 1 (default): the accelerometer reads +g on the axis pointing "
         "up (the specific force); -1: it reads the gravity vector (+g "
         "pointing down), and its columns are negated before the fit")
      ->check(CLI::IsMember({1, -1}));
  cmd->add_option(
      "--accel-axes", options->accel_axes,
      "imu: the body's x, y and z as signed axes of the accelerometer as "
      "recorded, for one mounted rotated: +y+x-z (body x = its +y); default "
      "+x+y+z. The body is the accelerometer's axes after this mapping");
  cmd->add_option("--accel-instance", options->accel_instance,
                  "imu: a log's accelerometer series, by the index --list "
                  "shows (default: the first, a raw sensor's where logged)")
      ->check(CLI::Range(0, 1000));
  cmd->add_option("--axis", options->axis,
                  "imu: a body axis (+x, -y, ...): its azimuth and "
                  "inclination at every pose");
  cmd->add_option(
      "--rolls", options->rolls,
      "imu: poses (1-based, in file order) that point --axis at one target "
      "while rolling about it, as ranges: 9-16,17-24; the fit holds each "
      "roll's target and fits the axis in the body");
}

void AddImuRecordingOptions(CLI::App* cmd, ImuCliOptions* options) {
  cmd->add_option("--instance", options->instance,
                  "A log's magnetometer series, by the index --list shows")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_flag("--static-detect", options->static_detect,
                "A recording (every sample a row): find its still intervals "
                "in both sensors and fit their means as the poses (a log's "
                "are always found)");
  cmd->add_flag("--list", options->list,
                "Print the input's series, topics and magnetometer "
                "parameters, and calibrate nothing");
  AddLocationOptions(cmd, &options->location, &options->date);
}

}  // namespace magcal::cli
