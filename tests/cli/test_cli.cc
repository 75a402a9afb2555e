// The magcal program end to end: simulate, calibrate, JSON contract.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_util.h"

namespace magcal {
namespace {

using ::testing::HasSubstr;

TEST(Cli, SimulateThenCalibrateRecoversTheOffsetAndWritesTheContract) {
  const auto dir = testing::ScratchDir();
  const auto csv = dir / "sim.csv";
  const auto json_path = dir / "out.json";
  const auto sim = testing::RunMagcal(
      "simulate --scale 1.0731,0.9418,1.1123 --offset 3.719,-1.284,0.4517 "
      "--samples-per-step 1 -o '" + csv.string() + "'");
  ASSERT_EQ(sim.status, 0) << sim.err;
  const auto run = testing::RunMagcal("calibrate '" + csv.string() + "' --json '" +
                                      json_path.string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("Closed form, literal"));
  EXPECT_THAT(run.out, HasSubstr("Closed form, sine_fit"));
  const nlohmann::json j = nlohmann::json::parse(testing::ReadText(json_path));
  for (const char* form : {"literal", "sine_fit"}) {
    const auto& f = j.at("closed_form").at(form);
    EXPECT_EQ(f.at("additive").size(), 3u);
    EXPECT_EQ(f.at("multiplicative").size(), 3u);
    for (const char* k : {"x", "y", "z"}) {
      EXPECT_EQ(f.at("sweeps").at(k).at("offset").size(), 3u);
      EXPECT_EQ(f.at("sweeps").at(k).at("amplitude").size(), 3u);
    }
  }
  const auto& cal = j.at("calibration");
  EXPECT_EQ(cal.at("matrix").size(), 3u);
  EXPECT_EQ(cal.at("matrix")[0].size(), 3u);
  EXPECT_TRUE(cal.at("method").is_string());
  // Noise-free, diagonal sensor, axis east-west: exact (17-digit CSV).
  const double truth[3] = {3.719, -1.284, 0.4517};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(cal.at("offset")[i].get<double>(), truth[i], 1e-9);
    EXPECT_NEAR(j["closed_form"]["sine_fit"]["additive"][i].get<double>(), -truth[i], 1e-9);
  }
  // b0 = -M o
  for (int i = 0; i < 3; ++i) {
    double mo = 0;
    for (int k = 0; k < 3; ++k) {
      mo += cal["matrix"][i][k].get<double>() * cal["offset"][k].get<double>();
    }
    EXPECT_NEAR(cal.at("bias")[i].get<double>(), -mo, 1e-12);
  }
  EXPECT_TRUE(j.at("warnings").is_array());
}

TEST(Cli, JsonToStdoutSendsTheReportToStderr) {
  const auto dir = testing::ScratchDir();
  const auto csv = dir / "sim.csv";
  ASSERT_EQ(testing::RunMagcal("simulate --samples-per-step 1 --sweep-deg 450 -o '" +
                               csv.string() + "'").status, 0);
  const auto run = testing::RunMagcal("calibrate '" + csv.string() + "' --json -");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  EXPECT_THAT(run.err, HasSubstr("Closed form"));
  bool warned = false;
  for (const auto& w : j.at("warnings")) {
    warned = warned || w.get<std::string>().find("not a whole number of turns") !=
                           std::string::npos;
  }
  EXPECT_TRUE(warned) << j.dump(2);
}

TEST(Cli, SimulateRejectsBadSensorOptions) {
  const auto dir = testing::ScratchDir();
  const auto run = testing::RunMagcal("simulate --offset 1,2 -o '" +
                                      (dir / "x.csv").string() + "'");
  EXPECT_EQ(run.status, 2);
  EXPECT_THAT(run.err, HasSubstr("--offset"));
  EXPECT_FALSE(std::filesystem::exists(dir / "x.csv"));
}

TEST(Cli, FreeRotationFileHasNoClosedForm) {
  const auto dir = testing::ScratchDir();
  const auto csv = dir / "free.csv";
  ASSERT_EQ(testing::RunMagcal("simulate --free 200 -o '" + csv.string() + "'").status, 0);
  const auto run = testing::RunMagcal("calibrate '" + csv.string() + "' --json -");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  EXPECT_FALSE(j.contains("closed_form"));
  EXPECT_TRUE(j.contains("calibration"));
}

// The data rows of a CSV text in a fixed pseudo-random order.
std::string ShuffleRows(const std::string& csv) {
  std::istringstream in(csv);
  std::string header, line;
  std::getline(in, header);
  std::vector<std::string> rows;
  while (std::getline(in, line)) rows.push_back(line);
  std::mt19937 rng(13);
  std::shuffle(rows.begin(), rows.end(), rng);
  std::string out = header + "\n";
  for (const std::string& r : rows) out += r + "\n";
  return out;
}

// The span_deg of each sweep of the sine fit, x y z.
std::vector<double> Spans(const nlohmann::json& j) {
  std::vector<double> spans;
  for (const char* k : {"x", "y", "z"}) {
    spans.push_back(
        j.at("closed_form").at("sine_fit").at("sweeps").at(k).at("span_deg"));
  }
  return spans;
}

// A file whose rows are not in angle order reports the sweeps' true spans:
// 360 and 450 deg sweeps shuffled, and angles logged modulo 360 (issue 13,
// item 9).
TEST(Cli, ShuffledRowsReportTheTrueAngleSpans) {
  const auto dir = testing::ScratchDir();
  for (const int sweep_deg : {360, 450}) {
    SCOPED_TRACE(sweep_deg);
    const auto csv = dir / "sim.csv";
    ASSERT_EQ(testing::RunMagcal("simulate --samples-per-step 1 --step-deg 2 "
                                 "--sweep-deg " + std::to_string(sweep_deg) +
                                 " -o '" + csv.string() + "'").status, 0);
    const auto ordered = testing::RunMagcal("calibrate -q '" + csv.string() +
                                            "' --json -");
    ASSERT_EQ(ordered.status, 0) << ordered.err;
    const std::vector<double> expected(3, sweep_deg);
    EXPECT_EQ(Spans(nlohmann::json::parse(ordered.out)), expected);
    const auto shuffled_csv = dir / "shuffled.csv";
    testing::WriteText(shuffled_csv, ShuffleRows(testing::ReadText(csv)));
    const auto shuffled = testing::RunMagcal("calibrate -q '" +
                                             shuffled_csv.string() + "' --json -");
    ASSERT_EQ(shuffled.status, 0) << shuffled.err;
    EXPECT_EQ(Spans(nlohmann::json::parse(shuffled.out)), expected);
  }
  // 120 deg through 0, logged as 300..358 and 0..58: in order and shuffled.
  const auto sim = testing::RunMagcal(
      "simulate --samples-per-step 1 --step-deg 2 --sweep-deg 120 -o -");
  ASSERT_EQ(sim.status, 0);
  std::istringstream in(sim.out);
  std::string line, wrapped;
  std::getline(in, line);
  wrapped = line + "\n";
  while (std::getline(in, line)) {
    // sweep,angle_deg,bx,by,bz: the angle shifted by 300 deg, modulo 360.
    const std::size_t a = line.find(','), b = line.find(',', a + 1);
    const double angle =
        std::fmod(std::stod(line.substr(a + 1, b - a - 1)) + 300.0, 360.0);
    wrapped += line.substr(0, a + 1) + std::to_string(angle) +
               line.substr(b) + "\n";
  }
  for (const std::string& text : {wrapped, ShuffleRows(wrapped)}) {
    const auto csv = dir / "wrapped.csv";
    testing::WriteText(csv, text);
    const auto run =
        testing::RunMagcal("calibrate -q '" + csv.string() + "' --json -");
    // Three 120 deg arcs may or may not determine the norm fit; the spans
    // are reported either way.
    ASSERT_TRUE(run.status == 0 || run.status == 3) << run.err;
    EXPECT_EQ(Spans(nlohmann::json::parse(run.out)), std::vector<double>(3, 120.0));
  }
}

}  // namespace
}  // namespace magcal
