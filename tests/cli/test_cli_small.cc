// Small things of the program (issue 31 item 6): a suggestion for a
// mistyped name, the QGroundControl file's ids, the report's result.json
// with the run's whole JSON and its figure of the still intervals, and the note
// on a log's other series.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "magcal/geomagnetic.h"
#include "test_util.h"

namespace magcal {
namespace {

using testing::RunMagcal;

TEST(Suggestions, AMistypedOptionOrCommandGetsTheClosestName) {
  const std::string file =
      std::string(MAGCAL_EXAMPLES_DATA_DIR) + "/hmc2003_turntable.csv";
  struct Case {
    std::string args, says;
  } cases[] = {
      {"calibrate '" + file + "' --feild 48.5",
       "--feild: did you mean --field?"},
      {"calibrate '" + file + "' --metod fit",
       "--metod: did you mean --method?"},
      {"calibrate '" + file + "' --field=48.5 --jsn -",
       "--jsn: did you mean --json?"},
      {"calibrat '" + file + "'", "did you mean 'calibrate'?"},
      {"export x.json --format px4 --sytem-id 3", "did you mean --system-id?"},
  };
  for (const Case& c : cases) {
    const auto r = RunMagcal(c.args);
    EXPECT_EQ(r.status, 2) << c.args;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << c.args << "\n" << r.err;
  }
  // Nothing close: no suggestion.
  const auto far = RunMagcal("calibrate '" + file + "' --zzzzzzzz");
  EXPECT_EQ(far.status, 2);
  EXPECT_EQ(far.err.find("did you mean"), std::string::npos) << far.err;
}

TEST(ExportIds, CalibrateAndExportWriteTheSystemAndComponentIds) {
  const auto dir = testing::ScratchDir();
  const std::string file =
      std::string(MAGCAL_EXAMPLES_DATA_DIR) + "/hmc2003_turntable.csv";
  const auto r = RunMagcal("calibrate '" + file +
                           "' --field 48.5 --units uT -q --export px4 "
                           "--export-system-id 7 --export-component-id 1 "
                           "--export-file '" +
                           (dir / "p.params").string() + "' --json '" +
                           (dir / "c.json").string() + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string params = testing::ReadText(dir / "p.params");
  EXPECT_NE(params.find("# Onboard parameters for Vehicle 7"),
            std::string::npos);
  EXPECT_NE(params.find("\n7\t1\tCAL_MAG0_XOFF\t"), std::string::npos)
      << params;
  const auto e =
      RunMagcal("export '" + (dir / "c.json").string() +
                "' --format px4 --system-id 2 --component-id 25 -o -");
  ASSERT_EQ(e.status, 0) << e.err;
  EXPECT_NE(e.out.find("\n2\t25\tCAL_MAG0_XSCALE\t"), std::string::npos)
      << e.out;
  const auto bad = RunMagcal("export '" + (dir / "c.json").string() +
                             "' --format px4 --system-id 0 -o -");
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("--system-id"), std::string::npos) << bad.err;
}

// The report's result.json is the run's JSON, static_detect with it.
TEST(ReportResultJson, IsTheRunsJsonWithTheStaticIntervals) {
  const auto dir = testing::ScratchDir();
  const auto csv = dir / "hand.csv";
  const auto sim = RunMagcal(
      "simulate --hand-held 20 --hold 120 --move 60 --field 48.37 --seed 5 "
      "-q -o '" +
      csv.string() + "'");
  ASSERT_EQ(sim.status, 0) << sim.err;
  const auto run = RunMagcal("calibrate '" + csv.string() +
                             "' --static-detect --field 48.37 -q --json '" +
                             (dir / "out.json").string() + "' --report '" +
                             (dir / "rep").string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json json =
      nlohmann::json::parse(testing::ReadText(dir / "out.json"));
  const nlohmann::json result =
      nlohmann::json::parse(testing::ReadText(dir / "rep" / "result.json"));
  ASSERT_TRUE(result.contains("static_detect"));
  EXPECT_EQ(result["static_detect"]["intervals"], 20);
  // The same but for the timings of the run.
  nlohmann::json a = json, b = result;
  a.erase("timings");
  b.erase("timings");
  EXPECT_EQ(a, b);

  // The figure of the still intervals shades exactly the samples the
  // positions were made of: every interval a rectangle from its first
  // sample's time to its last's (still_intervals.gp), every sample of the
  // recording a row of still_intervals.dat (no decimation below 20,000).
  const std::string gp = testing::ReadText(dir / "rep" / "still_intervals.gp");
  std::vector<std::pair<double, double>> spans;
  std::istringstream lines(gp);
  for (std::string line; std::getline(lines, line);) {
    const std::size_t at = line.find(" rect from ");
    if (at == std::string::npos || line.find("fs solid") == std::string::npos)
      continue;
    double from = 0.0, to = 0.0;
    ASSERT_EQ(std::sscanf(line.c_str() + at, " rect from %lf, graph 0 to %lf",
                          &from, &to),
              2)
        << line;
    spans.emplace_back(from, to);
  }
  ASSERT_EQ(spans.size(), 20u) << gp;
  std::istringstream dat(
      testing::ReadText(dir / "rep" / "still_intervals.dat"));
  int rows = 0, shaded = 0;
  for (std::string line; std::getline(dat, line);) {
    if (line.empty() || line[0] == '#') continue;
    ++rows;
    const double t = std::stod(line);
    for (const auto& [from, to] : spans) shaded += t >= from && t <= to;
  }
  int in_intervals = 0;
  for (const auto& n : result["static_detect"]["samples"])
    in_intervals += n.get<int>();
  EXPECT_EQ(rows, 20 * 120 + 19 * 60);  // 20 holds, a move between each two
  EXPECT_EQ(shaded, in_intervals);
  // The page shows the figure and says what was found.
  const std::string page = testing::ReadText(dir / "rep" / "index.html");
  EXPECT_NE(page.find("id='fig-still_intervals'"), std::string::npos);
  EXPECT_NE(page.find("the 20 still intervals, the positions calibrated"),
            std::string::npos);
  EXPECT_NE(page.find("Still intervals (--static-detect): "),
            std::string::npos);
}

// A recording in which --static-detect finds no still interval (every hold
// 90 samples, below the 100 kept; with seed 2 no run stretches into a slow
// move's start to reach 100, as one does with seed 3): exit 3 with the report
// written, its figure of the recording outlining the 12 runs not kept.
TEST(ReportResultJson, NoStillIntervalStillWritesTheReport) {
  const auto dir = testing::ScratchDir();
  const auto csv = dir / "short.csv";
  ASSERT_EQ(
      RunMagcal(
          "simulate --hand-held 12 --hold 90 --move 100 --seed 2 -q -o '" +
          csv.string() + "'")
          .status,
      0);
  const auto run = RunMagcal("calibrate '" + csv.string() +
                             "' --static-detect -q --report '" +
                             (dir / "rep").string() + "'");
  ASSERT_EQ(run.status, 3) << run.err;
  const nlohmann::json result =
      nlohmann::json::parse(testing::ReadText(dir / "rep" / "result.json"));
  EXPECT_EQ(result["static_detect"]["intervals"], 0);
  EXPECT_EQ(result["static_detect"]["dropped"].size(), 12u);
  EXPECT_TRUE(result["calibration"].is_null());
  const std::string page = testing::ReadText(dir / "rep" / "index.html");
  EXPECT_NE(page.find("<h2>The recording</h2>"), std::string::npos);
  const std::string gp = testing::ReadText(dir / "rep" / "still_intervals.gp");
  std::size_t outlined = 0;
  for (std::size_t at = gp.find("fs empty"); at != std::string::npos;
       at = gp.find("fs empty", at + 1))
    ++outlined;
  EXPECT_EQ(outlined, 12u);
}

// A log of several magnetometer series names the others (the bench log:
// two sensor_mag instances and vehicle_magnetometer).
TEST(LogSeriesNote, TheOtherSeriesAreNamedWithTheirIndex) {
  const std::string log =
      testing::RealDataPath("px4-ulog-pyulog/sample_log_small.ulg");
  if (!std::filesystem::exists(log))
    GTEST_SKIP() << "shared data not found: " << log;
  const auto r = RunMagcal("calibrate '" + log + "' --instance 2 --json -");
  // On the bench, still: the series does not determine a calibration (exit
  // 3, the JSON written all the same).
  ASSERT_EQ(r.status, 3) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["log_series"]["magnetometers"].size(), 3u);
  EXPECT_EQ(j["log_series"]["instance"], 2);
  EXPECT_EQ(j["log_series"]["magnetometers"][0], "sensor_mag instance 0");
  EXPECT_NE(r.err.find("the others: 0 sensor_mag instance 0, 1 sensor_mag "
                       "instance 1"),
            std::string::npos)
      << r.err;
}

// simulate --ulog --location: a log with a GNSS fix whose field is the
// model's there, which calibrate then takes back from the fix.
TEST(SimulateGps, ALogWithAFixCalibratesToTheModelsField) {
  const auto dir = testing::ScratchDir();
  const std::string log = (dir / "sim.ulg").string();
  const auto sim = RunMagcal(
      "simulate --free 2000 --ulog --location 46.2,6.15,0.4 --date 2027-05-01 "
      "--noise 0.001 --matrix 1.07,0.02,-0.01,0.01,0.95,0.03,-0.02,0.01,1.1 "
      "--offset 0.12,-0.05,0.2 -q -o '" +
      log + "'");
  ASSERT_EQ(sim.status, 0) << sim.err;
  const auto run = RunMagcal("calibrate '" + log + "' -q --json -");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  const nlohmann::json& s = j["field_source"];
  EXPECT_EQ(s["position_from"], "gps");
  EXPECT_EQ(s["date_from"], "gps");
  EXPECT_NEAR(s["year"].get<double>(), DecimalYear(2027, 5, 1), 1e-9);
  const EarthField earth = WorldMagneticModel(
      {s["latitude_deg"].get<double>(), s["longitude_deg"].get<double>(),
       s["height_km"].get<double>()},
      s["year"].get<double>());
  EXPECT_DOUBLE_EQ(j["calibration"]["field"].get<double>(),
                   earth.total_nt * 1e-5);
  // And the offset comes back: its standard error at 0.001 gauss of noise
  // over 2000 points is about 4e-5 (0.001 sqrt(3 / 2000)); 1e-3 is 25 of it.
  EXPECT_NEAR(j["calibration"]["offset"][0].get<double>(), 0.12, 1e-3);
  // --location needs --ulog; --date needs --location.
  const auto csv = RunMagcal("simulate --free 30 --location 1,2 -o '" +
                             (dir / "x.csv").string() + "'");
  EXPECT_EQ(csv.status, 2);
  EXPECT_NE(csv.err.find("needs --ulog"), std::string::npos) << csv.err;
  const auto date = RunMagcal("simulate --free 30 --ulog --date 2026.0 -o '" +
                              (dir / "y.ulg").string() + "'");
  EXPECT_EQ(date.status, 2);
  EXPECT_NE(date.err.find("needs --location"), std::string::npos) << date.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.csv"));
  EXPECT_FALSE(std::filesystem::exists(dir / "y.ulg"));
  // batch takes F from the fix as calibrate does.
  const auto batch =
      RunMagcal("batch '" + log + "' -o '" + (dir / "batch").string() + "'");
  ASSERT_EQ(batch.status, 0) << batch.err;
  const nlohmann::json b =
      nlohmann::json::parse(testing::ReadText(dir / "batch" / "sim.json"));
  EXPECT_EQ(b["field_source"]["from"], "world_magnetic_model");
  EXPECT_EQ(b["calibration"]["field"], j["calibration"]["field"]);
  // offset_only needs F: the fix gives it.
  const auto offset_only =
      RunMagcal("calibrate '" + log + "' --model offset_only -q --json -");
  EXPECT_EQ(offset_only.status, 0) << offset_only.err;
}

TEST(SimulateGps, DateWithoutAPlaceIsAUsageError) {
  const std::string file =
      std::string(MAGCAL_EXAMPLES_DATA_DIR) + "/hmc2003_turntable.csv";
  const auto r = RunMagcal("calibrate '" + file + "' --date 2026.0 -q");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--date: needs a place"), std::string::npos) << r.err;
  // offset_only on a CSV without a place still needs --field, before reading.
  const auto o = RunMagcal("calibrate '" + file + "' --model offset_only -q");
  EXPECT_EQ(o.status, 2);
  EXPECT_NE(o.err.find("give --field F"), std::string::npos) << o.err;
}

}  // namespace
}  // namespace magcal
