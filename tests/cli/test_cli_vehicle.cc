// Every compass of a vehicle in one run (issue 31 item 1): the slots the
// firmware binds to the compasses' device IDs, chosen as PX4 and ArduPilot
// choose them (FindCompassSlot), and `calibrate` on a simulated vehicle
// whose stored IDs are in the reverse of its series' order.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "magcal/firmware_export.h"
#include "magcal/flight_log.h"
#include "magcal/mounting.h"
#include "magcal/simulator.h"
#include "test_util.h"

namespace magcal {
namespace {

using testing::RunMagcal;
using Parameters = std::vector<std::pair<std::string, double>>;

TEST(FindCompassSlot, Px4BindsByIdThenTheSeriesOwnFreeSlotThenTheFirstFree) {
  const Parameters stored = {{"CAL_MAG0_ID", 589858}, {"CAL_MAG1_ID", 396825},
                             {"CAL_MAG2_ID", 0},      {"CAL_MAG1_PRIO", 88},
                             {"CAL_MAG0_PRIO", -1},   {"CAL_MAG1_ID", 396825}};
  // By ID, whatever the series' instance; the stored priority kept.
  CompassSlot c = FindCompassSlot(ExportFormat::kPx4, stored, 396825, 0);
  EXPECT_EQ(c.slot, 1);
  EXPECT_TRUE(c.by_id);
  EXPECT_EQ(c.priority, 88);
  EXPECT_EQ(c.reason, "CAL_MAG1_ID holds device 396825");
  // By ID with an uninitialised priority (-1): PX4's default, 50 internal.
  c = FindCompassSlot(ExportFormat::kPx4, stored, 589858, 3);
  EXPECT_EQ(c.slot, 0);
  EXPECT_EQ(c.priority, 50);
  // A new device: its own instance where that slot is free (CAL_MAG3_ID not
  // stored, CAL_MAG2_ID 0), else the first free; 75 for an external one.
  c = FindCompassSlot(ExportFormat::kPx4, stored, 722185, 3, {}, 1);
  EXPECT_EQ(c.slot, 3);
  EXPECT_FALSE(c.by_id);
  EXPECT_EQ(c.priority, 75);
  c = FindCompassSlot(ExportFormat::kPx4, stored, 722185, 1);
  EXPECT_EQ(c.slot, 2);
  EXPECT_NE(c.reason.find("the first free slot, 2"), std::string::npos)
      << c.reason;
  // Slots other compasses of the run took are not free.
  c = FindCompassSlot(ExportFormat::kPx4, stored, 722185, 2, {2, 3});
  EXPECT_EQ(c.slot, -1);
  EXPECT_NE(c.reason.find("every slot"), std::string::npos) << c.reason;
  // A device whose slot another compass of the run took: none.
  c = FindCompassSlot(ExportFormat::kPx4, stored, 396825, 1, {1});
  EXPECT_EQ(c.slot, -1);
  // PX4 stores the ID as int32: a device ID above 2^31 reads back negative.
  const std::uint32_t high = 0x80A1B2C3u;
  const Parameters negative = {
      {"CAL_MAG2_ID", static_cast<double>(static_cast<std::int32_t>(high))}};
  EXPECT_EQ(FindCompassSlot(ExportFormat::kPx4, negative, high, 0).slot, 2);
  // A PX4 before 1.12 (CAL_MAGn_EN, no CAL_MAGn_PRIO): no priority.
  EXPECT_EQ(FindCompassSlot(ExportFormat::kPx4,
                            {{"CAL_MAG0_ID", 5}, {"CAL_MAG0_EN", 1}}, 5, 0)
                .priority,
            -1);
  // Formats without slots.
  EXPECT_EQ(FindCompassSlot(ExportFormat::kMatlab, stored, 396825, 2).slot, 0);
}

TEST(FindCompassSlot, ArduPilotBindsByCompassDevId) {
  const Parameters stored = {{"COMPASS_DEV_ID", 97539},
                             {"COMPASS_DEV_ID2", 131874},
                             {"COMPASS_DEV_ID3", 0}};
  CompassSlot c = FindCompassSlot(ExportFormat::kArduPilot, stored, 131874, 0);
  EXPECT_EQ(c.slot, 1);
  EXPECT_TRUE(c.by_id);
  EXPECT_EQ(c.priority, -1);
  EXPECT_EQ(c.reason, "COMPASS_DEV_ID2 holds device 131874");
  c = FindCompassSlot(ExportFormat::kArduPilot, stored, 263178, 0);
  EXPECT_EQ(c.slot, 2);
  EXPECT_FALSE(c.by_id);
  // ArduPilot 4.1 on reorders its slots by priority at every boot
  // (Compass::_reorder_compass_params): priority 1's compass is in slot 0
  // once the vehicle restarts, whatever COMPASS_DEV_ID* held while logging.
  Parameters changed = stored;
  changed.push_back({"COMPASS_PRIO1_ID", 131874});
  changed.push_back({"COMPASS_PRIO2_ID", 97539});
  c = FindCompassSlot(ExportFormat::kArduPilot, changed, 131874, 0);
  EXPECT_EQ(c.slot, 0);
  EXPECT_TRUE(c.by_id);
  EXPECT_NE(
      c.reason.find("until the next boot the log's COMPASS_DEV_ID2 holds it"),
      std::string::npos)
      << c.reason;
  // A float PARM beyond any ID's range matches nothing.
  EXPECT_EQ(FindCompassSlot(ExportFormat::kArduPilot,
                            {{"COMPASS_DEV_ID", 1e30}}, 5, 1)
                .slot,
            1);
}

// The three PX4 header lines once, then each compass's lines.
TEST(JoinExports, OneQGroundControlHeaderForEveryCompass) {
  ExportInput in;
  in.units = FieldUnits::kGauss;
  in.calibration.matrix << 1.02, 0.01, 0.0, 0.0, 0.97, 0.02, 0.0, 0.0, 1.01;
  in.calibration.offset = Eigen::Vector3d(0.031, -0.12, 0.07);
  std::vector<ExportResult> files;
  for (int slot : {2, 0}) {
    ExportOptions o;
    o.format = ExportFormat::kPx4;
    o.instance = slot;
    o.device_id = 396825 + slot;
    o.priority = 75;
    files.push_back(ExportCalibration(in, o));
  }
  const std::string text = JoinExports(ExportFormat::kPx4, files);
  std::size_t headers = 0;
  for (std::size_t at = text.find("# Onboard parameters");
       at != std::string::npos; at = text.find("# Onboard parameters", at + 1))
    ++headers;
  EXPECT_EQ(headers, 1u);
  EXPECT_NE(text.find("1\t1\tCAL_MAG2_ID\t396827\t6\n"), std::string::npos)
      << text;
  EXPECT_NE(text.find("1\t1\tCAL_MAG0_ID\t396825\t6\n"), std::string::npos)
      << text;
  EXPECT_NE(text.find("1\t1\tCAL_MAG0_PRIO\t75\t6\n"), std::string::npos)
      << text;
  EXPECT_THROW(JoinExports(ExportFormat::kMatlab, files),
               std::invalid_argument);
}

TEST(ULogWriter, SeveralMagnetometersReadBackWithTheirDeviceIds) {
  std::ostringstream out;
  {
    ULogWriter w(out, {{"CAL_MAG0_ID", 197644.0f}}, 50.0, false, false,
                 {396825, 589858, 197644});
    Sample s;
    for (int i = 0; i < 4; ++i) {
      s.b = Eigen::Vector3d(0.25 + i, -0.125, 0.5);
      w.Write(s);
      w.WriteMagnetometer(1, Eigen::Vector3d(1.5, 0.25 * i, -0.75));
      w.WriteMagnetometer(2, Eigen::Vector3d(-0.5, 0.125, 0.0625 * i));
    }
    EXPECT_THROW(w.WriteMagnetometer(3, s.b), std::logic_error);
  }
  std::istringstream in(out.str());
  const FlightLog log = ReadULog(in, "vehicle.ulg");
  ASSERT_EQ(log.magnetometers.size(), 3u);
  const std::uint32_t ids[3] = {396825, 589858, 197644};
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(log.magnetometers[k].name, "sensor_mag");
    EXPECT_EQ(log.magnetometers[k].instance, k);
    EXPECT_EQ(log.magnetometers[k].device_id, ids[k]);
    ASSERT_EQ(log.magnetometers[k].samples.size(), 4u);
    // One time stamp for the three at each step (50 Hz).
    EXPECT_EQ(log.magnetometers[k].samples[3].t_s, 0.06);
  }
  EXPECT_EQ(log.magnetometers[1].samples[2].b,
            Eigen::Vector3d(1.5, 0.5, -0.75));
  EXPECT_EQ(CompassSeries(log), (std::vector<int>{0, 1, 2}));
}

// The "name value" lines of a QGroundControl file.
std::map<std::string, double> Px4Values(const std::string& text) {
  return testing::FirmwareValues(text);
}

// simulate --compasses 3: compass k in sensor_mag instance k, its device ID
// stored in CAL_MAG<2-k>_ID. calibrate writes each compass into the slot its
// ID owns, with the calibration the firmware then applies: S (raw - off)
// with S the symmetric form of the truth's inverse, (W W^T)^(-1/2) (the
// simulated readings are W B + o with |B| = F).
TEST(VehicleCalibration, EveryCompassGoesToTheSlotItsDeviceIdOwns) {
  const auto dir = testing::ScratchDir();
  const std::string log = (dir / "vehicle.ulg").string();
  const double field = 0.48371;
  SensorModel base;
  base.w << 1.07, 0.021, -0.013, 0.012, 0.951, 0.034, -0.018, 0.011, 1.094;
  base.offset = Eigen::Vector3d(0.117, -0.053, 0.204);
  const auto sim = RunMagcal(
      "simulate --ulog --free 3000 --compasses 3 --noise 0 --field 0.48371 "
      "--seed 11 "
      "--matrix 1.07,0.021,-0.013,0.012,0.951,0.034,-0.018,0.011,1.094 "
      "--offset 0.117,-0.053,0.204 -q -o '" +
      log + "'");
  ASSERT_EQ(sim.status, 0) << sim.err;
  const std::string params = (dir / "all.params").string();
  const auto run = RunMagcal(
      "calibrate '" + log + "' --field 0.48371 -q --export px4 " +
      "--export-file '" + params + "' --json '" + (dir / "out.json").string() +
      "' --report '" + (dir / "rep").string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  const std::map<std::string, double> v = Px4Values(testing::ReadText(params));
  const std::uint32_t ids[3] = {396825, 589858, 197644};
  const nlohmann::json j =
      nlohmann::json::parse(testing::ReadText(dir / "out.json"));
  ASSERT_EQ(j["compasses"].size(), 3u);
  EXPECT_EQ(j["status"], "ok");
  for (int k = 0; k < 3; ++k) {
    const std::string p = "CAL_MAG" + std::to_string(2 - k) + "_";
    const SensorModel truth = VehicleCompass(base, k, field);
    ASSERT_EQ(v.count(p + "ID"), 1u) << p;
    EXPECT_EQ(v.at(p + "ID"), ids[k]);
    // The priority stored for compass 0's slot is kept; the others get
    // PX4's default for a compass whose external flag is not logged.
    EXPECT_EQ(v.at(p + "PRIO"), k == 0 ? 75 : 50);
    // Noise-free readings stored as float32 (2^-24 relative, ~3e-8 gauss):
    // the fit recovers the truth to well below 1e-6; the file prints 9
    // significant digits.
    const Eigen::Matrix3d s_truth =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(truth.w *
                                                       truth.w.transpose())
            .operatorInverseSqrt();
    const char axes[3] = {'X', 'Y', 'Z'};
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(v.at(p + axes[a] + "OFF"), truth.offset(a), 1e-6)
          << p << axes[a];
      EXPECT_NEAR(v.at(p + axes[a] + "SCALE"), s_truth(a, a), 1e-6)
          << p << axes[a];
    }
    EXPECT_NEAR(v.at(p + "XODIAG"), s_truth(0, 1), 1e-6);
    EXPECT_NEAR(v.at(p + "YODIAG"), s_truth(0, 2), 1e-6);
    EXPECT_NEAR(v.at(p + "ZODIAG"), s_truth(1, 2), 1e-6);
    const nlohmann::json& c = j["compasses"][k];
    EXPECT_EQ(c["series"], "sensor_mag instance " + std::to_string(k));
    EXPECT_EQ(c["device_id"], ids[k]);
    EXPECT_EQ(c["firmware_slot"]["slot"], 2 - k);
    EXPECT_EQ(c["firmware_slot"]["by_id"], true);
    // The compass's report writes its px4.params for its own slot.
    const std::string own = testing::ReadText(
        dir / "rep" / ("compass" + std::to_string(k)) / "px4.params");
    EXPECT_NE(own.find("\t" + p + "XOFF\t"), std::string::npos) << own;
  }
  // The vehicle's page links every compass.
  const std::string page = testing::ReadText(dir / "rep" / "index.html");
  EXPECT_NE(page.find("compass2/index.html"), std::string::npos);
  EXPECT_NE(page.find("CAL_MAG2_ID holds device 396825"), std::string::npos)
      << page;
  EXPECT_EQ(nlohmann::json::parse(
                testing::ReadText(dir / "rep" / "result.json"))["compasses"]
                .size(),
            3u);

  // One compass: --instance 1 goes to the slot its ID owns, CAL_MAG1.
  const auto one = RunMagcal(
      "calibrate '" + log +
      "' --instance 1 --field 0.48371 -q --export px4 --export-file -");
  ASSERT_EQ(one.status, 0) << one.err;
  EXPECT_NE(one.out.find("\tCAL_MAG1_ID\t589858\t6"), std::string::npos)
      << one.out;
  EXPECT_EQ(one.out.find("CAL_MAG0_"), std::string::npos) << one.out;
}

// The "NAME,VALUE" lines of an ArduPilot .parm file.
std::map<std::string, double> ArduPilotValues(const std::string& text) {
  return testing::FirmwareValues(text);
}

// simulate --dataflash --compasses 3 --location: ArduPilot's MAG instance k
// is the compass of priority k+1 (COMPASS_PRIO<k+1>_ID), in slot k after a
// boot; the field comes from the World Magnetic Model at the log's GPS fix.
TEST(VehicleCalibration, ArduPilotCompassesGoToTheSlotsTheirIdsOwn) {
  const auto dir = testing::ScratchDir();
  const std::string log = (dir / "vehicle.bin").string();
  SensorModel base;
  base.w << 1.07, 0.021, -0.013, 0.012, 0.951, 0.034, -0.018, 0.011, 1.094;
  base.offset = Eigen::Vector3d(0.117, -0.053, 0.204);
  const auto sim = RunMagcal(
      "simulate --dataflash --free 3000 --compasses 3 --noise 0 --seed 12 "
      "--location 47.37,8.54,0.41 --date 2026-09-15 "
      "--matrix 1.07,0.021,-0.013,0.012,0.951,0.034,-0.018,0.011,1.094 "
      "--offset 0.117,-0.053,0.204 -q -o '" +
      log + "'");
  ASSERT_EQ(sim.status, 0) << sim.err;
  const std::string parm = (dir / "all.parm").string();
  const auto run = RunMagcal("calibrate '" + log +
                             "' -q --export ardupilot --export-file '" + parm +
                             "' --json '" + (dir / "out.json").string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json j =
      nlohmann::json::parse(testing::ReadText(dir / "out.json"));
  EXPECT_EQ(j["field_source"]["position_from"], "gps");
  const double field_mg =
      j["compasses"][0]["calibration"]["field"].get<double>();
  const std::map<std::string, double> v =
      ArduPilotValues(testing::ReadText(parm));
  const std::uint32_t ids[3] = {97539, 131874, 263178};
  const char axes[3] = {'X', 'Y', 'Z'};
  for (int k = 0; k < 3; ++k) {
    const int slot = k;
    const std::string n = slot == 0 ? "" : std::to_string(slot + 1);
    EXPECT_EQ(j["compasses"][k]["device_id"], ids[k]);
    EXPECT_EQ(j["compasses"][k]["firmware_slot"]["slot"], slot);
    // The readings, 1000 (W B + o) mG with |B| = F, are logged as int16 mG:
    // rounding is noise of 1 / sqrt(12) = 0.29 mG per axis. Over 3000
    // directions the offset's standard error is about 0.29 sqrt(3 / 3000) =
    // 0.009 mG and D's entries' about 0.29 / F sqrt(15 / 3000) = 4e-5 (F
    // 480 mG): 0.05 mG and 3e-4 are 5-7 of them.
    const SensorModel truth = VehicleCompass(base, k, field_mg / 1e3);
    const Eigen::Matrix3d d = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(
                                  truth.w * truth.w.transpose())
                                  .operatorInverseSqrt();
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(v.at("COMPASS_OFS" + n + "_" + axes[a]),
                  -1e3 * truth.offset(a), 0.05)
          << k << axes[a];
      EXPECT_NEAR(v.at("COMPASS_DIA" + n + "_" + axes[a]), d(a, a), 3e-4)
          << k << axes[a];
    }
    EXPECT_NEAR(v.at("COMPASS_ODI" + n + "_X"), d(0, 1), 3e-4);
    EXPECT_NEAR(v.at("COMPASS_ODI" + n + "_Y"), d(0, 2), 3e-4);
    EXPECT_NEAR(v.at("COMPASS_ODI" + n + "_Z"), d(1, 2), 3e-4);
  }
  EXPECT_NE(testing::ReadText(parm).find(
                "# for the compass of COMPASS_DEV_ID3 263178"),
            std::string::npos);
}

TEST(VehicleCalibration, AnExportSlotTheIdsDisagreeWithIsRefusedWithTheReason) {
  const auto dir = testing::ScratchDir();
  const std::string log = (dir / "vehicle.ulg").string();
  const auto sim = RunMagcal(
      "simulate --ulog --free 400 --compasses 2 --noise 0.001 "
      "--field 0.5 -q -o '" +
      log + "'");
  ASSERT_EQ(sim.status, 0) << sim.err;
  const std::string out = (dir / "p.params").string();
  struct Case {
    std::string args, says;
  } cases[] = {
      // Compass 0's ID is stored in CAL_MAG1_ID: slot 0 is another's.
      {"--instance 0 --export px4 --export-instance 0",
       "--export-instance: 0: sensor_mag instance 0 (device ID 396825) owns "
       "slot 1"},
      // Slot 2 is free, yet the device's stored ID binds it to slot 1.
      {"--instance 0 --export px4 --export-instance 2", "owns slot 1"},
      {"--export px4 --export-instance 1", "names one slot, and"},
      {"--export matlab", "matlab holds one calibration a file"},
      {"--instance all --method imu", "all does not apply to --method imu"},
      {"--instance two", "'two' is neither 'all' nor an index"},
  };
  for (const Case& c : cases) {
    const auto r = RunMagcal("calibrate '" + log + "' --field 0.5 -q " +
                             c.args + " --export-file '" + out + "'");
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << c.args;
  }
}

// A compass without a device ID goes to its instance's slot, never into one
// another compass of the run owns: compass 0 (device 396825) owns slot 1 by
// its stored ID, and compass 1, logged without an ID, would guess slot 1.
TEST(VehicleCalibration, TwoCompassesAreNeverPutInOneSlot) {
  const auto dir = testing::ScratchDir();
  const std::string log = (dir / "noid.ulg").string();
  {
    std::ofstream out(log, std::ios::binary);
    ULogWriter w(out, {{"CAL_MAG1_ID", 396825.0f}}, 100.0, false, false,
                 {396825, 0});
    SensorModel a, b;
    b.offset = Eigen::Vector3d(0.21, -0.07, 0.11);
    SimulateFreeRotationSamples(a, 0.5, 500, 3, [&](const Sample& s) {
      w.Write(s);
      w.WriteMagnetometer(1, b.Reading(s.b));
    });
  }
  const std::string out = (dir / "p.params").string();
  const auto r =
      RunMagcal("calibrate '" + log +
                "' --field 0.5 -q --export px4 --export-file '" + out + "'");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(
      r.err.find(
          "sensor_mag instance 1 has no device ID, and its slot 1 is another "
          "compass's of this log"),
      std::string::npos)
      << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
  // Without an export the run reports it and calibrates both.
  const auto j = RunMagcal("calibrate '" + log + "' --field 0.5 -q --json -");
  ASSERT_EQ(j.status, 0) << j.err;
  const nlohmann::json v = nlohmann::json::parse(j.out);
  EXPECT_EQ(v["compasses"][0]["firmware_slot"]["slot"], 1);
  EXPECT_FALSE(v["compasses"][1].contains("firmware_slot"));
}

// Issue 31 item 3: logs of compasses mounted at every rotation of the
// firmware's enum, three a log (turned together with the accelerometer,
// 1500 still attitudes, 0.1 % noise), each identified from the dip against
// the model's inclination at the log's fix; the parameters say 0 (none), so
// every other rotation is warned, and PX4's export writes the one found.
TEST(VehicleMounting, EveryRotationOfTheEnumIsIdentified) {
  const auto dir = testing::ScratchDir();
  for (const bool ardupilot : {false, true}) {
    const std::vector<SensorRotation>& table =
        ardupilot ? ArduPilotRotations() : Px4Rotations();
    const int n = static_cast<int>(table.size());
    for (int first = 0; first < n; first += 3) {
      std::vector<int> ids;
      std::string list;
      for (int k = first; k < std::min(n, first + 3); ++k) {
        ids.push_back(k);
        list += (list.empty() ? "" : ",") + std::to_string(k);
      }
      const std::string log =
          (dir / ((ardupilot ? "ap" : "px4") + std::to_string(first) + ".log"))
              .string();
      const auto sim = RunMagcal(
          std::string("simulate ") + (ardupilot ? "--dataflash" : "--ulog") +
          " --free 1500 --noise 0.0005 --compasses " +
          std::to_string(ids.size()) + " --rotations " + list +
          " --location 47.37,8.54,0.41 --date 2026-09-15 --seed " +
          std::to_string(100 + first) + " -q -o '" + log + "'");
      ASSERT_EQ(sim.status, 0) << sim.err;
      const std::string params = log + ".params";
      const auto run =
          RunMagcal("calibrate '" + log + "' -q --json - --export " +
                    (ardupilot ? "ardupilot" : "px4") + " --export-file '" +
                    params + "'");
      ASSERT_EQ(run.status, 0) << run.err;
      const nlohmann::json j = nlohmann::json::parse(run.out);
      const std::string text = testing::ReadText(params);
      for (std::size_t k = 0; k < ids.size(); ++k) {
        const nlohmann::json& m = j["compasses"][k]["mounting"];
        ASSERT_EQ(m["status"], "determined")
            << table[ids[k]].name << ": " << m["reason"];
        std::vector<int> found = m["best"]["same_as"].get<std::vector<int>>();
        found.push_back(m["best"]["id"].get<int>());
        EXPECT_NE(std::find(found.begin(), found.end(), ids[k]), found.end())
            << table[ids[k]].name << " found as " << m["best"]["name"];
        EXPECT_EQ(m["agrees"], ids[k] == 0 || m["best"]["id"] == 0)
            << table[ids[k]].name;
        const bool warned =
            j["compasses"][k]["warning_codes"].dump().find(
                "mounting_rotation_disagrees") != std::string::npos;
        EXPECT_EQ(warned, !m["agrees"].get<bool>()) << table[ids[k]].name;
        if (!ardupilot) {
          // Compass k's slot is CAL_MAG<N-1-k>; its ROT the rotation found.
          const std::string slot = std::to_string(ids.size() - 1 - k);
          EXPECT_NE(
              text.find("\tCAL_MAG" + slot + "_ROT\t" +
                        std::to_string(m["best"]["id"].get<int>()) + "\t6\n"),
              std::string::npos)
              << table[ids[k]].name << "\n"
              << text;
        }
      }
    }
  }
}

// ArduPilot logs an external compass's field after COMPASS_ORIENT: a
// compass mounted 2 (YAW_90) on a vehicle whose COMPASS_ORIENT says 16
// (ROLL_90; the two do not commute) is logged as R_16 R_2^T B_body, and the
// check undoes R_16 to find 2, the orientation to set.
TEST(VehicleMounting, ArduPilotsOrientationIsUndone) {
  const auto dir = testing::ScratchDir();
  const std::string log = (dir / "orient.bin").string();
  {
    std::ofstream out(log, std::ios::binary);
    DataFlashWriter w(out,
                      {{"COMPASS_DEV_ID", 97539.0f},
                       {"COMPASS_PRIO1_ID", 97539.0f},
                       {"COMPASS_EXTERNAL", 1.0f},
                       {"COMPASS_ORIENT", 16.0f}},
                      100.0, false);
    VehicleOptions v;
    v.compasses.resize(1);
    v.mounts = {ArduPilotRotations()[2].matrix};
    v.field_magnitude = 0.48;
    v.inclination_deg = 63.4;
    v.count = 1500;
    v.seed = 21;
    const Eigen::Matrix3d orient = ArduPilotRotations()[16].matrix;
    SimulateVehicleSamples(v, [&](const VehicleSample& s) {
      w.WriteMag(0, 1e3 * (orient * s.compasses[0]));
      w.WriteImu(s.accel_ms2);
    });
  }
  const auto r = RunMagcal("calibrate '" + log + "' --field 480 -q --json -");
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json m = nlohmann::json::parse(r.out)["mounting"];
  ASSERT_EQ(m["status"], "determined") << m.dump();
  EXPECT_EQ(m["best"]["id"], 2) << m.dump();
  EXPECT_EQ(m["parameter"], "COMPASS_ORIENT");
  EXPECT_EQ(m["logged"], 16);
  EXPECT_EQ(m["agrees"], false);
  EXPECT_NE(r.out.find("set COMPASS_ORIENT to 2 and calibrate again"),
            std::string::npos)
      << r.out;
}

// The bench log: two sensor_mag series whose device IDs PX4 stored in
// CAL_MAG0_ID and CAL_MAG1_ID. Its PX4 (2021) has CAL_MAGn_EN and no
// CAL_MAGn_PRIO: no priority to write.
TEST(VehicleCalibration, TheRealLogsCompassesBindToTheirStoredSlots) {
  const std::string log =
      testing::RealDataPath("px4-ulog-pyulog/sample_log_small.ulg");
  if (!std::filesystem::exists(log))
    GTEST_SKIP() << "shared data not found: " << log;
  const auto r = RunMagcal("calibrate '" + log + "' --json - -q");
  // Six samples each on the bench: no calibration (exit 3), every compass
  // reported all the same.
  ASSERT_EQ(r.status, 3) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["compasses"].size(), 2u);
  EXPECT_EQ(j["status"], "no_calibration");
  EXPECT_EQ(j["compasses"][0]["device_id"], 589858);
  EXPECT_EQ(j["compasses"][0]["firmware_slot"]["slot"], 0);
  EXPECT_TRUE(j["compasses"][0]["firmware_slot"]["priority"].is_null());
  EXPECT_EQ(j["compasses"][1]["device_id"], 592905);
  EXPECT_EQ(j["compasses"][1]["firmware_slot"]["slot"], 1);
  EXPECT_TRUE(j["compasses"][1]["firmware_slot"]["priority"].is_null());
  EXPECT_EQ(j["log_series"]["instances"], (std::vector<int>{0, 1}));
}

// Issue 31's vehicle: two compasses (compass 1 mounted 180 deg in yaw, the
// IDs stored in swapped slots), GPS and the battery's current, whose field
// compass k reads as k0 / (k + 1) per ampere. calibrate writes both
// calibrations into the slots their IDs own with the rotation found and
// the current's coefficients (PX4: CAL_MAGn_*COMP = -1000 k G/kA; ArduPilot
// COMPASS_MOT* = -D k mG/A), each within 3 of its standard errors.
// The JSON's per_amp_std is the fit's (formula in test_current_fit.cc).
void CheckVehicleWithCurrent(bool px4) {
  const auto dir = testing::ScratchDir();
  const std::string log =
      (dir / (px4 ? "vehicle.ulg" : "vehicle.bin")).string();
  const Eigen::Vector3d k0(0.00213, -0.00141, 0.00087);  // gauss/A
  const auto sim = RunMagcal(
      std::string("simulate ") + (px4 ? "--ulog" : "--dataflash") +
      " --free 3000 --compasses 2 --noise 0.0005 --seed 31 "
      "--offset 0.137,-0.213,0.0745 --matrix "
      "1.0731,0.0213,-0.0147,0.0089,0.9418,0.0311,-0.0262,0.0175,1.1123 "
      "--rotations 0,4 --location 47.37,8.54,0.41 --date 2026-09-15 "
      "--current 38.5 --current-interference 0.00213,-0.00141,0.00087 -q -o '" +
      log + "'");
  ASSERT_EQ(sim.status, 0) << sim.err;
  const std::string file = (dir / "all.params").string();
  const auto run = RunMagcal("calibrate '" + log + "' -q --export " +
                             (px4 ? "px4" : "ardupilot") + " --export-file '" +
                             file + "' --json '" + (dir / "out.json").string() +
                             "' --report '" + (dir / "rep").string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json j =
      nlohmann::json::parse(testing::ReadText(dir / "out.json"));
  EXPECT_EQ(j["field_source"]["position_from"], "gps");
  const std::string text = testing::ReadText(file);
  const std::map<std::string, double> v =
      px4 ? Px4Values(text) : ArduPilotValues(text);
  const char axes[3] = {'X', 'Y', 'Z'};
  for (int k = 0; k < 2; ++k) {
    const nlohmann::json& c = j["compasses"][k]["current_compensation"];
    ASSERT_EQ(c["status"], "determined") << c.dump();
    EXPECT_TRUE(c["applied"].get<bool>());
    const int slot = j["compasses"][k]["firmware_slot"]["slot"].get<int>();
    EXPECT_EQ(slot, px4 ? 1 - k : k);  // PX4's IDs stored swapped
    const Eigen::Vector3d truth = k0 / (k + 1.0);
    const std::string n = std::to_string(slot);
    Eigen::Matrix3d dia = Eigen::Matrix3d::Identity();
    if (!px4) {
      const std::string a = slot == 0 ? "" : std::to_string(slot + 1);
      for (int r = 0; r < 3; ++r)
        dia(r, r) = v.at("COMPASS_DIA" + a + "_" + axes[r]);
      dia(0, 1) = dia(1, 0) = v.at("COMPASS_ODI" + a + "_X");
      dia(0, 2) = dia(2, 0) = v.at("COMPASS_ODI" + a + "_Y");
      dia(1, 2) = dia(2, 1) = v.at("COMPASS_ODI" + a + "_Z");
    }
    // The file's coefficients back in gauss/A: PX4 -comp / 1000; ArduPilot
    // -D^-1 mot / 1000.
    Eigen::Vector3d written;
    for (int a = 0; a < 3; ++a) {
      const std::string mot =
          "COMPASS_MOT" +
          (slot == 0 ? std::string() : std::to_string(slot + 1));
      written(a) = px4 ? v.at("CAL_MAG" + n + "_" + axes[a] + "COMP")
                       : v.at(mot + "_" + axes[a]);
    }
    const Eigen::Vector3d k_file =
        px4 ? Eigen::Vector3d(-written / 1e3)
            : Eigen::Vector3d(-dia.inverse() * written / 1e3);
    for (int a = 0; a < 3; ++a) {
      const double se = c["per_amp_std"][a].get<double>() / (px4 ? 1.0 : 1e3);
      EXPECT_GT(se, 0.0);
      EXPECT_LT(std::abs(k_file(a) - truth(a)), 3.0 * se)
          << "compass " << k << " axis " << a << ": " << k_file(a) << " vs "
          << truth(a);
    }
    EXPECT_LT(c["heading_error_deg"]["with"].get<double>(),
              0.01 * c["heading_error_deg"]["without"].get<double>());
  }
  if (px4) {
    EXPECT_EQ(v.at("CAL_MAG_COMP_TYP"), 2);
    EXPECT_EQ(v.at("CAL_MAG0_ROT"), 4);  // compass 1, in slot 0
    EXPECT_EQ(v.at("CAL_MAG1_ROT"), 0);
  } else {
    EXPECT_EQ(v.at("COMPASS_MOTCT"), 2);
  }
  // The report's pages say it: compass 1's (mounted at 180 deg yaw) its
  // slot, the model's field, the rotation and the current, and its own
  // parameter file carries the rotation and k as the run's export does.
  const std::string rep =
      testing::ReadText(dir / "rep" / "compass1" / "result.json");
  EXPECT_NE(rep.find("current_compensation"), std::string::npos);
  const std::string page =
      testing::ReadText(dir / "rep" / "compass1" / "index.html");
  for (const char* said :
       {"<h2>The compass in its vehicle</h2>", "Firmware slot: <code>",
        "Field from the World Magnetic Model (WMM2025) at 47.37000 deg N, "
        "8.54000 deg E",
        "Mounting rotation: <b>determined</b>: 4 <code>",
        "Battery current: <b>determined</b>", "<b>applied</b>"}) {
    EXPECT_NE(page.find(said), std::string::npos) << said << "\n" << page;
  }
  const std::string index = testing::ReadText(dir / "rep" / "index.html");
  EXPECT_NE(index.find("<th>mounting</th><th>battery current</th>"),
            std::string::npos);
  EXPECT_NE(index.find("<td>determined: heading error "), std::string::npos)
      << index;
  const std::string own_file =
      (dir / "rep" / "compass1" / (px4 ? "px4.params" : "ardupilot.parm"))
          .string();
  const std::map<std::string, double> own =
      px4 ? Px4Values(testing::ReadText(own_file))
          : ArduPilotValues(testing::ReadText(own_file));
  if (px4) {
    EXPECT_EQ(own.at("CAL_MAG0_ROT"), 4);
    EXPECT_EQ(own.at("CAL_MAG0_XCOMP"), v.at("CAL_MAG0_XCOMP"));
    EXPECT_EQ(own.at("CAL_MAG_COMP_TYP"), 2);
  } else {
    EXPECT_EQ(own.at("COMPASS_MOT2_X"), v.at("COMPASS_MOT2_X"));
    EXPECT_EQ(own.at("COMPASS_MOTCT"), 2);
  }
}

TEST(VehicleCurrent, Px4LogsCompassesGetTheirCurrentCompensation) {
  CheckVehicleWithCurrent(true);
}

TEST(VehicleCurrent, ArduPilotLogsCompassesGetTheirCurrentCompensation) {
  CheckVehicleWithCurrent(false);
}

// A ULog of one compass (noise 5e-4 gauss) tumbled `count` times with the
// vehicle's current of 0-38.5 A and its field k0 per ampere; `battery(i, I)`
// gives the current logged after reading i (NaN: none logged).
template <typename Battery>
void WriteCurrentLog(const std::string& path, long long count,
                     std::uint64_t seed, const Eigen::Vector3d& k0,
                     const Battery& battery) {
  std::ofstream out(path, std::ios::binary);
  ULogWriter w(out, {}, 100.0, false, false, {}, true);
  SensorModel s = testing::NonDiagonalSensor();
  s.offset = Eigen::Vector3d(0.137, -0.213, 0.0745);
  s.noise = Eigen::Vector3d::Constant(5e-4);
  VehicleOptions v;
  v.compasses = {s};
  v.field_magnitude = 0.48371;
  v.count = count;
  v.seed = seed;
  v.current_max_a = 38.5;
  v.current_per_amp = {k0};
  long long i = 0;
  SimulateVehicleSamples(v, [&](const VehicleSample& b) {
    Sample m;
    m.b = b.compasses[0];
    w.Write(m);
    const double logged = battery(i++, b.current_a);
    if (!std::isnan(logged)) w.WriteBattery(logged);
  });
}

// A constant current leaves k confounded with the offset: with
// --current-compensation on a named failure (exit 3, no export), with auto a
// warning and the calibration without it; a log without a current and on:
// a usage error.
TEST(VehicleCurrent, AnUnexcitedCurrentIsANamedFailure) {
  const auto dir = testing::ScratchDir();
  const std::string log = (dir / "still_current.ulg").string();
  // No field from the current (k = 0), and a current that stays at 14.5 A.
  WriteCurrentLog(log, 1500, 8, Eigen::Vector3d::Zero(),
                  [](long long, double) { return 14.5; });
  const std::string file = (dir / "out.params").string();
  const auto on = RunMagcal("calibrate '" + log +
                            "' -q --current-compensation on --export px4 "
                            "--export-file '" +
                            file + "' --json -");
  EXPECT_EQ(on.status, 3) << on.err;
  EXPECT_FALSE(std::filesystem::exists(file));
  const nlohmann::json j = nlohmann::json::parse(on.out);
  EXPECT_EQ(j["current_compensation"]["status"], "current_unexcited");
  EXPECT_EQ(j["current_compensation"].count("per_amp"), 0u);
  EXPECT_TRUE(j["calibration"].is_null());
  EXPECT_NE(j["no_calibration_reason"].get<std::string>().find(
                "--current-compensation on: current_unexcited"),
            std::string::npos);
  // The text report and the HTML page say no calibration, and show none.
  const auto text =
      RunMagcal("calibrate '" + log + "' --current-compensation on --report '" +
                (dir / "rep").string() + "'");
  EXPECT_EQ(text.status, 3);
  EXPECT_NE(text.out.find("NO CALIBRATION: the data do not determine one.\n"
                          "  --current-compensation on: current_unexcited"),
            std::string::npos)
      << text.out;
  EXPECT_EQ(text.out.find("Calibration B = M (b - o)"), std::string::npos)
      << text.out;
  const std::string page = testing::ReadText(dir / "rep" / "index.html");
  EXPECT_NE(page.find("<h2>Calibration: none</h2>"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir / "rep" / "px4.params"));
  const auto automatic = RunMagcal("calibrate '" + log + "' -q --json -");
  EXPECT_EQ(automatic.status, 0) << automatic.err;
  EXPECT_NE(automatic.out.find("current_not_compensated"), std::string::npos);
  // A log without the battery: on is refused.
  const std::string plain = (dir / "plain.ulg").string();
  ASSERT_EQ(
      RunMagcal("simulate --ulog --free 300 -q -o '" + plain + "'").status, 0);
  const auto none =
      RunMagcal("calibrate '" + plain + "' -q --current-compensation on");
  EXPECT_EQ(none.status, 2);
  EXPECT_NE(none.err.find("no battery current"), std::string::npos) << none.err;
}

// A vehicle whose compass 0 sees the current's field (8e-6 gauss/A, chi
// square 33 for seed 32) and compass 1 half of it (chi square 4, below
// 16.3: not significant): k is applied to compass 0 alone, compass 1 gets
// zeros under the same CAL_MAG_COMP_TYP, and each compass's report file
// carries its compensation lines as the export writes them.
TEST(VehicleCurrent, TheReportsFilesCarryTheExportsCompensation) {
  const auto dir = testing::ScratchDir();
  const std::string log = (dir / "weak.ulg").string();
  ASSERT_EQ(
      RunMagcal("simulate --ulog --free 3000 --compasses 2 --current 38.5 "
                "--current-interference 0.000008,0,0 --noise 0.0005 "
                "--field 0.48 --seed 32 -q -o '" +
                log + "'")
          .status,
      0);
  const std::string file = (dir / "all.params").string();
  const auto run = RunMagcal("calibrate '" + log +
                             "' -q --field 0.48 --export px4 "
                             "--export-file '" +
                             file + "' --json '" + (dir / "out.json").string() +
                             "' --report '" + (dir / "rep").string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json j =
      nlohmann::json::parse(testing::ReadText(dir / "out.json"));
  ASSERT_TRUE(j["compasses"][0]["current_compensation"]["applied"].get<bool>());
  ASSERT_FALSE(
      j["compasses"][1]["current_compensation"]["applied"].get<bool>());
  const std::map<std::string, double> all = Px4Values(testing::ReadText(file));
  for (int k = 0; k < 2; ++k) {
    const std::string n =
        std::to_string(j["compasses"][k]["firmware_slot"]["slot"].get<int>());
    const std::map<std::string, double> own = Px4Values(testing::ReadText(
        dir / "rep" / ("compass" + std::to_string(k)) / "px4.params"));
    for (const char* a : {"X", "Y", "Z"}) {
      const std::string name = "CAL_MAG" + n + "_" + a + "COMP";
      ASSERT_EQ(own.count(name), 1u) << name;
      EXPECT_EQ(own.at(name), all.at(name)) << name;
      if (k == 1) EXPECT_EQ(own.at(name), 0.0) << name;
    }
    EXPECT_EQ(own.at("CAL_MAG_COMP_TYP"), 2);
  }
}

// A battery that logged only the first 30 % of the flight: auto leaves the
// current's field in (warning), on takes it out of the readings it covers
// and leaves the rest out, said in samples_dropped; the JSON it writes
// carries k into magcal export and the report's parameter file.
TEST(VehicleCurrent, PartialCoverageIsSaidAndKTravelsWithTheCalibration) {
  const auto dir = testing::ScratchDir();
  const std::string log = (dir / "partial.ulg").string();
  const Eigen::Vector3d k0(0.00213, -0.00141, 0.00087);
  WriteCurrentLog(log, 3000, 9, k0, [](long long i, double current) {
    return i < 900 ? current : std::nan("");
  });
  const auto automatic = RunMagcal("calibrate '" + log + "' -q --json -");
  ASSERT_EQ(automatic.status, 0) << automatic.err;
  const nlohmann::json a = nlohmann::json::parse(automatic.out);
  EXPECT_FALSE(a["current_compensation"]["applied"].get<bool>());
  EXPECT_NE(automatic.out.find("samples_dropped"), std::string::npos);
  EXPECT_NE(automatic.out.find("current_not_compensated"), std::string::npos);
  const std::string cal = (dir / "on.json").string();
  const auto on =
      RunMagcal("calibrate '" + log +
                "' -q --current-compensation on --units gauss "
                "--json '" +
                cal + "' --report '" + (dir / "rep").string() + "'");
  ASSERT_EQ(on.status, 0) << on.err;
  const nlohmann::json j = nlohmann::json::parse(testing::ReadText(cal));
  const nlohmann::json& c = j["current_compensation"];
  ASSERT_TRUE(c["applied"].get<bool>()) << c.dump();
  // 900 readings with a current (the 900th's time is the last battery
  // reading's); the other 2100 left out.
  EXPECT_EQ(c["samples"], 900);
  EXPECT_EQ(c["samples_without_current"], 2100);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(std::abs(c["per_amp"][i].get<double>() - k0(i)),
              3.0 * c["per_amp_std"][i].get<double>());
  }
  // magcal export of that JSON, and the report's px4.params, write k.
  const auto exported = RunMagcal("export '" + cal + "' --format px4 -o -");
  ASSERT_EQ(exported.status, 0) << exported.err;
  EXPECT_NE(exported.out.find("\tCAL_MAG0_XCOMP\t"), std::string::npos);
  EXPECT_NE(exported.out.find("\tCAL_MAG_COMP_TYP\t2\t6"), std::string::npos);
  EXPECT_NE(
      testing::ReadText(dir / "rep" / "px4.params").find("CAL_MAG0_XCOMP"),
      std::string::npos);
}

}  // namespace
}  // namespace magcal
