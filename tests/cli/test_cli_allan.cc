// `magcal allan` run as a program on small generated files, and the
// nonlinearity / noise keys of the calibrate JSON.
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/calibrate.h"
#include "magcal/allan.h"
#include "magcal/simulator.h"
#include "test_util.h"

namespace magcal {
namespace {

std::string TempPath(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return ::testing::TempDir() + "magcal_allan_" + info->name() + "_" + name;
}

// Runs the program with `args`; returns its exit status.
int RunMagcal(const std::string& args) {
  const std::string log = TempPath("log.txt");
  const std::string command = std::string("\"") + MAGCAL_PROGRAM + "\" " +
                              args + " >\"" + log + "\" 2>&1";
  const int status = std::system(command.c_str());
  if (status == -1 || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

nlohmann::json ReadJson(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

// White noise sigma_j about an offset, `n` samples, fixed seed. `time_hz`
// > 0 adds a t_s column and names the field columns mx_gauss, ...
std::string WriteStatic(const std::string& name, int n,
                        const Eigen::Vector3d& sigma, double time_hz = 0.0) {
  const std::string path = TempPath(name);
  std::ofstream out(path);
  out << (time_hz > 0.0 ? "t_s,mx_gauss,my_gauss,mz_gauss\n" : "bx,by,bz\n");
  std::mt19937_64 rng(952);
  std::normal_distribution<double> normal(0.0, 1.0);
  char buf[160];
  for (int i = 0; i < n; ++i) {
    if (time_hz > 0.0) {
      std::snprintf(buf, sizeof buf, "%.9f,", 0.0137 + i / time_hz);
      out << buf;
    }
    std::snprintf(buf, sizeof buf, "%.12g,%.12g,%.12g\n",
                  17.3 + sigma(0) * normal(rng), -4.1 + sigma(1) * normal(rng),
                  40.7 + sigma(2) * normal(rng));
    out << buf;
  }
  return path;
}

// Tolerance on the white noise: the m = 1 estimate has M - 1 degrees of
// freedom, relative SD 1 / sqrt(2 (M - 1)); 4 of those.
TEST(CliAllan, OctaveGridJsonAndWhiteNoise) {
  const Eigen::Vector3d sigma(0.0513, 0.103, 0.197);
  const int n = 4096;
  const std::string csv = WriteStatic("white.csv", n, sigma);
  const std::string json = TempPath("out.json");
  ASSERT_EQ(
      RunMagcal("allan \"" + csv + "\" --rate 50 --json \"" + json + "\""), 0);
  const nlohmann::json j = ReadJson(json);
  const std::vector<std::int64_t> grid =
      OctaveGrid(n, AllanOptions{}.min_clusters);
  ASSERT_EQ(j["tau_s"].size(), grid.size());
  EXPECT_DOUBLE_EQ(j["tau_s"][0].get<double>(), 1.0 / 50.0);
  EXPECT_DOUBLE_EQ(j["tau_s"].back().get<double>(), grid.back() / 50.0);
  ASSERT_EQ(j["oadev"].size(), 3u);
  ASSERT_EQ(j["adev"].size(), 3u);
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(j["oadev"][c].size(), grid.size());
    EXPECT_EQ(j["adev"][c].size(), grid.size());
    EXPECT_NEAR(j["white_noise"][c].get<double>() / sigma(c), 1.0,
                4.0 / std::sqrt(2.0 * (n - 1)));
  }
  EXPECT_GE(j["recommended_samples_per_step"].get<std::int64_t>(), 1);
  EXPECT_EQ(j["samples"].get<int>(), n);
  // Each tau's relative error: 1 / sqrt(2 (n - 1)) for n = floor(4096 / m).
  ASSERT_EQ(j["oadev_relative_error"].size(), grid.size());
  for (std::size_t k = 0; k < grid.size(); ++k) {
    const double clusters = std::floor(static_cast<double>(n) / grid[k]);
    EXPECT_DOUBLE_EQ(j["oadev_relative_error"][k].get<double>(),
                     1.0 / std::sqrt(2.0 * (clusters - 1.0)));
  }
  EXPECT_TRUE(j["warning_codes"].empty());
}

TEST(CliAllan, ColumnsSkipRowsAndRateFromTimeStamps) {
  const std::string csv =
      WriteStatic("timed.csv", 1000, Eigen::Vector3d(0.01, 0.02, 0.03), 40.0);
  const std::string json = TempPath("out.json");
  ASSERT_EQ(RunMagcal("allan \"" + csv +
                      "\" --columns mx_gauss,my_gauss,mz_gauss "
                      "--skip-rows 10 --tau 0.1,0.5 --json \"" +
                      json + "\""),
            0);
  const nlohmann::json j = ReadJson(json);
  EXPECT_EQ(j["samples"].get<int>(), 990);
  // Stamps exactly 1/40 s apart: (M - 1) / (t_M - t_1) = 40 to rounding.
  EXPECT_NEAR(j["rate_hz"].get<double>(), 40.0, 1e-6);
  EXPECT_TRUE(j.contains("rate_note"));
  // 0.1 s and 0.5 s are m = 4 and 20 samples at 40 Hz.
  EXPECT_EQ(j["m"], nlohmann::json::array({4, 20}));
}

TEST(CliAllan, ExitCodes) {
  const std::string csv =
      WriteStatic("plain.csv", 100, Eigen::Vector3d(1, 1, 1));
  EXPECT_EQ(RunMagcal("allan \"" + csv + "\""), 2);  // no rate, no t_s
  EXPECT_EQ(RunMagcal("allan \"" + csv + "\" --rate -3"), 2);  // CLI11 check
  EXPECT_EQ(RunMagcal("allan \"" + csv + "\" --rate 10 --tau 5"),
            1);  // m = 50 > 49
  EXPECT_EQ(RunMagcal("allan \"" + TempPath("missing.csv") + "\" --rate 10"),
            1);
  EXPECT_EQ(RunMagcal("allan \"" + csv + "\" --rate 10 --columns a,b,c"), 1);
  const std::string turntable = TempPath("turntable.csv");
  {
    std::ofstream out(turntable);
    out << "sweep,angle_deg,bx,by,bz\n";
    for (int i = 0; i < 5; ++i) out << "z," << i << ",1,2,3\n";
  }
  EXPECT_EQ(RunMagcal("allan \"" + turntable + "\" --rate 10"), 1);
  EXPECT_EQ(RunMagcal("allan \"" + csv + "\" --rate 10 -q"), 0);
}

// A tau too long (or too short) for the record is dropped with a warning
// and the others are computed; only when none is left is it an error, which
// names the file and the taus the record has room for (issue 13, item 9).
TEST(CliAllan, TausOutsideTheRecordAreDroppedWithAWarning) {
  const std::string csv =
      WriteStatic("plain.csv", 100, Eigen::Vector3d(1, 1, 1));
  const std::string json = TempPath("out.json");
  // 100 samples at 10 Hz: m <= 49, tau <= 4.9 s.
  ASSERT_EQ(RunMagcal("allan \"" + csv + "\" --rate 10 --tau 0.5,5,0.01,1 "
                      "--json \"" + json + "\""),
            0);
  const nlohmann::json j = ReadJson(json);
  EXPECT_EQ(j["m"], nlohmann::json::array({5, 10}));
  ASSERT_EQ(j["warnings"].size(), 2u) << j["warnings"].dump();
  const std::string too_long = j["warnings"][0].get<std::string>();
  EXPECT_NE(too_long.find("tau 5 s is m = 50 samples"), std::string::npos)
      << too_long;
  EXPECT_NE(too_long.find("dropped"), std::string::npos) << too_long;
  EXPECT_NE(too_long.find("4.9 s"), std::string::npos) << too_long;
  EXPECT_NE(j["warnings"][1].get<std::string>().find("less than one sample"),
            std::string::npos);
  EXPECT_EQ(j["warning_codes"],
            nlohmann::json::array({"tau_dropped", "tau_dropped"}));
  // The warnings are in the text report too.
  const auto run = testing::RunMagcal("allan '" + csv + "' --rate 10 --tau 0.5,5");
  EXPECT_EQ(run.status, 0) << run.err;
  EXPECT_NE(run.out.find("warning: tau 5 s"), std::string::npos) << run.out;
  // No tau left: an input error naming the file.
  const auto none = testing::RunMagcal("allan '" + csv + "' --rate 10 --tau 5,6");
  EXPECT_EQ(none.status, 1);
  EXPECT_NE(none.err.find(csv + ": no tau of --tau fits the record"),
            std::string::npos)
      << none.err;
  EXPECT_TRUE(none.out.empty());
}

// The calibrate JSON carries nonlinearity.<x|y|z>, nonlinearity.sphere and
// noise.per_channel; a simulated sensor with noise 0.05 and 20 samples a
// step has 1080 x 19 degrees of freedom: the pooled sigma is within
// 4 / sqrt(2 x 20520) = 2 % of the truth.
TEST(CliCalibrate, NonlinearityAndNoiseKeys) {
  SimulatorOptions sim;
  sim.sensor = testing::NonDiagonalSensor();
  sim.sensor.noise = Eigen::Vector3d::Constant(0.05);
  sim.sensor.k3 = Eigen::Vector3d::Constant(2.1e-6);
  sim.samples_per_step = 20;
  sim.seed = 1241;
  const Dataset data = SimulateTurntable(sim);
  const cli::CalibrateOutput out = cli::RunCalibrate(data, {});
  const nlohmann::json& j = out.json;
  ASSERT_TRUE(j.contains("nonlinearity"));
  for (const char* k : {"x", "y", "z"}) {
    SCOPED_TRACE(k);
    const nlohmann::json& s = j["nonlinearity"][k];
    for (const char* key :
         {"max_deviation", "max_deviation_percent", "angle_deg_at_max",
          "rms_deviation", "noise_floor"}) {
      EXPECT_TRUE(s[key].is_number()) << key;
    }
    EXPECT_TRUE(s["harmonics"]["h2"].is_array());
    EXPECT_TRUE(s["harmonics"]["h3"].is_array());
    EXPECT_GT(s["max_deviation"].get<double>(), s["noise_floor"].get<double>());
  }
  const nlohmann::json& sphere = j["nonlinearity"]["sphere"];
  EXPECT_TRUE(sphere["max_deviation"].is_number());
  EXPECT_TRUE(sphere["noise_floor"].is_number());
  EXPECT_FALSE(sphere.contains("harmonics"));
  ASSERT_EQ(j["noise"]["per_channel"].size(), 3u);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(j["noise"]["per_channel"][c].get<double>() / 0.05, 1.0,
                4.0 / std::sqrt(2.0 * 1080 * 19));
  }
  EXPECT_NE(out.report.find("Nonlinearity"), std::string::npos);
}

}  // namespace
}  // namespace magcal
