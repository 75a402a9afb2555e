// The joint fit's command-line values (cli/commands/imu.cc): a body axis
// and the rolls of --rolls.
#ifndef MAGCAL_CLI_COMMANDS_IMU_OPTIONS_H_
#define MAGCAL_CLI_COMMANDS_IMU_OPTIONS_H_

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

namespace magcal::cli {

// "+x", "-y", ...: the body axis; throws CLI::ValidationError naming --axis.
Eigen::Vector3d AxisOf(const std::string& text);

// "+y+x-z": the body's axes from the accelerometer's as recorded (body x =
// +a_y, body y = +a_x, body z = -a_z), the signed permutation P with body =
// P a; "" gives the identity (AxesMappingText, magcal/firmware_export.h,
// writes it back). Throws CLI::ValidationError naming `option`.
Eigen::Matrix3d AccelAxesOf(const std::string& text,
                            const std::string& option = "--accel-axes");

// "9-16,17-24": groups of 1-based pose numbers, each a range, as 0-based
// indices into `poses` poses; throws CLI::ValidationError naming --rolls.
std::vector<std::vector<std::size_t>> RollsOf(const std::string& text,
                                              std::size_t poses);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_COMMANDS_IMU_OPTIONS_H_
