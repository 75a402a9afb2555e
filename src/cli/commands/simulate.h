// The parts of `magcal simulate` its files share (cli/commands/simulate.cc:
// the options and the recordings of one sensor; simulate_vehicle.cc: a
// vehicle's log of several compasses).
#ifndef MAGCAL_CLI_COMMANDS_SIMULATE_H_
#define MAGCAL_CLI_COMMANDS_SIMULATE_H_

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "magcal/flight_log.h"
#include "magcal/simulator.h"

namespace magcal::cli {

// A vector option of N values, or one value for all N; zero where not
// given.
template <int N>
Eigen::Matrix<double, N, 1> ToVector(const std::vector<double>& v,
                                     const char* name) {
  if (v.empty()) return Eigen::Matrix<double, N, 1>::Zero();
  if (static_cast<int>(v.size()) == 1) {
    return Eigen::Matrix<double, N, 1>::Constant(v[0]);
  }
  if (static_cast<int>(v.size()) != N) {
    throw CLI::ValidationError(
        name, "expected 1 or " + std::to_string(N) + " comma-separated values");
  }
  return Eigen::Map<const Eigen::Matrix<double, N, 1>>(v.data());
}

struct SimulateArgs {
  std::string output;
  std::vector<double> matrix, scale, offset, noise, k2, k3;
  long long free_count = 0;
  int compasses = 1;  // --compasses: a vehicle's, with --ulog --free
  // --rotations: each compass's mounting (the log's firmware's rotation
  // enum), with the accelerometer logged.
  std::vector<int> rotations;
  // --current MAX_A, --current-interference X,Y,Z: the battery's current
  // logged and the field it adds to each compass.
  double current_max_a = 0.0;
  std::vector<double> current_interference;
  int digits = 17;
  bool quiet = false;
  bool ulog = false;
  bool dataflash = false;  // --dataflash: an ArduPilot log
  // --location, --date: a GNSS fix in the ULog, and the field there from
  // the World Magnetic Model where --field and --inclination are not given.
  std::string location, date;
  CLI::App* cmd = nullptr;  // to tell which options were given
  SimulatorOptions sim;
  HandHeldOptions hand_held;  // positions 0: not asked for
};

// --compasses N, --dataflash, --rotations or --current: the vehicle's log
// (simulate_vehicle.cc), the GNSS fix `gps` in it where given.
int SimulateVehicle(const SimulateArgs& args, const SimulatorOptions& sim,
                    const std::optional<GpsFix>& gps, double declination_deg);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_COMMANDS_SIMULATE_H_
