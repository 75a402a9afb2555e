// magcal simulate's vehicle: a log of several compasses turned together
// (--compasses, --dataflash, --rotations, --current).
#include <cstdint>
#include <iostream>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "cli/commands/simulate.h"
#include "cli/io.h"
#include "magcal/flight_log.h"
#include "magcal/mounting.h"
#include "magcal/simulator.h"

namespace magcal::cli {
namespace {

// The device IDs of a simulated vehicle's compasses, and the slot each is
// stored in: compass k in slot N-1-k, the reverse of the series' order, so
// that a calibrator that takes the series' order for the slots' is wrong.
// PX4's are of the form PX4 gives them (bus type, bus, address, device
// type), ArduPilot's of its own.
constexpr std::uint32_t kPx4CompassIds[4] = {396825, 589858, 197644, 722185};
constexpr std::uint32_t kArduPilotCompassIds[3] = {97539, 131874, 263178};

}  // namespace

// --compasses N (or --dataflash): the vehicle's log, every compass read at
// each of the orientations (SimulateVehicleSamples), compass k
// VehicleCompass(k). PX4: sensor_mag instance k with its device_id,
// CAL_MAG<N-1-k>_ID its ID. ArduPilot: MAG instance k, the compass of
// priority k+1 (COMPASS_PRIO<k+1>_ID its ID), in slot N-1-k (COMPASS_DEV_ID
// of that slot its ID).
int SimulateVehicle(const SimulateArgs& args, const SimulatorOptions& sim,
                    const std::optional<GpsFix>& gps, double declination_deg) {
  const char* option = args.dataflash ? "--dataflash" : "--compasses";
  if (!(args.ulog || args.dataflash) || args.free_count <= 0) {
    throw CLI::ValidationError(option,
                               "needs --free N (and --ulog or --dataflash)");
  }
  if (args.ulog && args.dataflash) {
    throw CLI::ValidationError("--dataflash",
                               "one log format: --ulog or --dataflash");
  }
  const int n = args.compasses;
  if (args.dataflash && n > 3) {
    throw CLI::ValidationError("--compasses",
                               "ArduPilot has three compass slots");
  }
  std::vector<SensorModel> sensors;
  std::vector<std::uint32_t> ids;
  std::vector<std::pair<std::string, float>> parameters;
  for (int k = 0; k < n; ++k) {
    sensors.push_back(VehicleCompass(sim.sensor, k, sim.field.magnitude));
    ids.push_back(args.dataflash ? kArduPilotCompassIds[k] : kPx4CompassIds[k]);
  }
  // float parameters in both writers: the IDs are below 2^24, exact.
  for (int slot = 0; slot < n; ++slot) {
    if (args.dataflash) {
      // As ArduPilot leaves them after a boot: slot k holds the compass of
      // priority k+1.
      const std::string suffix = slot == 0 ? "" : std::to_string(slot + 1);
      parameters.push_back(
          {"COMPASS_DEV_ID" + suffix, static_cast<float>(ids[slot])});
      parameters.push_back({"COMPASS_PRIO" + std::to_string(slot + 1) + "_ID",
                            static_cast<float>(ids[slot])});
    } else {
      parameters.push_back({"CAL_MAG" + std::to_string(slot) + "_ID",
                            static_cast<float>(ids[n - 1 - slot])});
    }
  }
  // PX4: a priority stored for compass 0's slot, which calibrate keeps.
  if (!args.dataflash)
    parameters.push_back({"CAL_MAG" + std::to_string(n - 1) + "_PRIO", 75.0f});
  for (int k = 0; k < n; ++k) {
    std::cerr << "simulate: compass " << k << ": "
              << (args.dataflash ? "MAG instance " : "sensor_mag instance ")
              << k << ", device ID " << ids[k] << ", stored in "
              << (args.dataflash
                      ? "COMPASS_DEV_ID" +
                            (k == 0 ? std::string() : std::to_string(k + 1)) +
                            " and COMPASS_PRIO" + std::to_string(k + 1) + "_ID"
                      : "CAL_MAG" + std::to_string(n - 1 - k) + "_ID")
              << "\n";
  }
  // int16 milligauss holds readings up to 32.767 gauss.
  if (args.dataflash && 1e3 * (sim.field.magnitude * sim.sensor.w.norm() +
                               sim.sensor.offset.norm()) >
                            32767.0) {
    throw CLI::ValidationError(
        "--field",
        "--dataflash takes the readings as gauss and logs "
        "int16 milligauss: give --field (and --offset) in "
        "gauss, e.g. --field 0.5");
  }
  VehicleOptions v;
  v.compasses = sensors;
  const bool with_battery = args.current_max_a > 0.0;
  if (!args.current_interference.empty() && !with_battery) {
    throw CLI::ValidationError("--current-interference",
                               "needs --current MAX_A");
  }
  v.current_max_a = args.current_max_a;
  if (!args.current_interference.empty()) {
    // Compass k, further from the wiring, gets 1 / (k + 1) of compass 0's.
    const Eigen::Vector3d k0 =
        ToVector<3>(args.current_interference, "--current-interference");
    for (int k = 0; k < n; ++k) v.current_per_amp.push_back(k0 / (k + 1.0));
  }
  v.field_magnitude = sim.field.magnitude;
  v.inclination_deg = sim.field.inclination_deg;
  v.declination_deg = declination_deg;
  v.count = args.free_count;
  v.seed = sim.seed;
  v.accel_noise_ms2 = 0.01;
  const bool with_accel = !args.rotations.empty();
  if (with_accel && static_cast<int>(args.rotations.size()) != n) {
    throw CLI::ValidationError(
        "--rotations",
        "one rotation a compass: " + std::to_string(n) + " values");
  }
  const std::vector<SensorRotation>& table =
      args.dataflash ? ArduPilotRotations() : Px4Rotations();
  for (int k = 0; with_accel && k < n; ++k) {
    const int r = args.rotations[k];
    if (r < 0 || r >= static_cast<int>(table.size())) {
      throw CLI::ValidationError(
          "--rotations",
          std::to_string(r) + ": " + (args.dataflash ? "ArduPilot" : "PX4") +
              " has rotations 0 to " + std::to_string(table.size() - 1));
    }
    v.mounts.push_back(table[r].matrix);
    // The vehicle's parameters say every compass is external and unrotated.
    if (args.dataflash) {
      const std::string n_ = k == 0 ? "" : std::to_string(k + 1);
      parameters.push_back({"COMPASS_ORIENT" + n_, 0.0f});
      parameters.push_back(
          {k == 0 ? "COMPASS_EXTERNAL" : "COMPASS_EXTERN" + n_, 1.0f});
    } else {
      parameters.push_back(
          {"CAL_MAG" + std::to_string(n - 1 - k) + "_ROT", 0.0f});
    }
    std::cerr << "simulate: compass " << k << " mounted " << r << " "
              << table[r].name << "\n";
  }
  AtomicFileWriter file(args.output);
  if (args.dataflash) {
    // The readings in gauss, logged in milligauss.
    DataFlashWriter log(file.stream(), parameters, 100.0, gps.has_value());
    if (gps) log.WriteGps(*gps);
    SimulateVehicleSamples(v, [&](const VehicleSample& b) {
      for (int k = 0; k < n; ++k) log.WriteMag(k, 1e3 * b.compasses[k]);
      if (with_accel) log.WriteImu(b.accel_ms2);
      if (with_battery) log.WriteBattery(b.current_a);
    });
  } else {
    ULogWriter log(file.stream(), parameters, 100.0, with_accel,
                   gps.has_value(), ids, with_battery);
    if (gps) log.WriteGps(*gps);
    SimulateVehicleSamples(v, [&](const VehicleSample& b) {
      Sample s;
      s.b = b.compasses[0];
      if (with_accel) {
        log.Write(s, b.accel_ms2);
      } else {
        log.Write(s);
      }
      for (int k = 1; k < n; ++k) log.WriteMagnetometer(k, b.compasses[k]);
      if (with_battery) log.WriteBattery(b.current_a);
    });
  }
  file.ThrowIfFailed();
  file.Commit();
  return 0;
}

}  // namespace magcal::cli
