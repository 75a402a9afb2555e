// The joint fit's spreads over the poses (cli/commands/imu.cc): each
// sensor's calibrated norm, the dip, and a roll's azimuth and inclination,
// from each pose's own readings.
#ifndef MAGCAL_CLI_COMMANDS_IMU_SPREADS_H_
#define MAGCAL_CLI_COMMANDS_IMU_SPREADS_H_

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "magcal/imu_fit.h"

namespace magcal::cli {

// The spreads (standard deviations over the poses) of each sensor's
// calibrated norm over its magnitude, and of the dip (deg), from each pose's
// readings.
struct Spreads {
  double mag_norm = 0.0, accel_norm = 0.0, dip = 0.0;
  double raw_dip = 0.0;                // of the readings as recorded (before)
  std::vector<double> dips, raw_dips;  // per pose, deg
};
Spreads SpreadsOf(const ImuFitResult& r, const std::vector<ImuPose>& poses,
                  double gravity, double field);

// A roll's spread: the circular standard deviation sqrt(-2 ln R) of the
// pointing axis' azimuth from each shot's readings, and the standard
// deviation of its inclination (deg).
struct RollSpread {
  double azimuth = 0.0, inclination = 0.0;
};
RollSpread SpreadOf(const ImuFitResult& r, const std::vector<ImuPose>& poses,
                    const std::vector<std::size_t>& group);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_COMMANDS_IMU_SPREADS_H_
