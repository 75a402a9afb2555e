// The magcal program end to end: simulate, calibrate, JSON contract.
#include <filesystem>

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

}  // namespace
}  // namespace magcal
