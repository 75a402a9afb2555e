// The calibration report: figures exist and are real PNGs, the page refers
// only to files that exist, and it renders in a browser.
#include "cli/html_report.h"

#include <filesystem>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/calibrate.h"
#include "magcal/simulator.h"
#include "png_util.h"
#include "test_util.h"

namespace magcal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

Dataset Turntable() {
  SimulatorOptions sim;
  sim.sensor = testing::NonDiagonalSensor();
  sim.sensor.noise.setConstant(0.05);
  sim.samples_per_step = 5;
  sim.seed = 8;
  return SimulateTurntable(sim);
}

// Every src= and href= of the page, which must be relative files in DIR.
std::set<std::string> References(const std::string& html) {
  std::set<std::string> refs;
  const std::regex re("(?:src|href)\\s*=\\s*['\"]([^'\"]+)['\"]");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), re);
       it != std::sregex_iterator(); ++it) {
    refs.insert((*it)[1]);
  }
  return refs;
}

void ExpectFiguresValid(const fs::path& dir, const cli::ReportFiles& files) {
  for (const std::string& f : files.figures) {
    const testing::PngInfo png = testing::InspectPng(testing::ReadText(dir / f));
    EXPECT_TRUE(png.valid) << f << ": " << png.error;
    EXPECT_GE(png.width, 600) << f;
    EXPECT_GE(png.height, 400) << f;
    // Non-trivial: axes, labels and data cover more than 1 % of the image.
    EXPECT_GT(png.foreground_fraction, 0.01) << f;
  }
  const std::string html = testing::ReadText(files.page);
  const std::set<std::string> refs = References(html);
  EXPECT_EQ(refs.size(), files.figures.size());
  for (const std::string& r : refs) {
    EXPECT_TRUE(fs::exists(dir / r)) << "the page refers to a missing file " << r;
  }
  for (const auto& entry : fs::directory_iterator(dir)) {
    EXPECT_THAT(entry.path().filename().string(), ::testing::Not(HasSubstr(".tmp")));
  }
}

class Report : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!cli::GnuplotAvailable("gnuplot")) {
      GTEST_SKIP() << "gnuplot with pngcairo is not installed "
                      "(scripts/install-deps.sh installs gnuplot-nox)";
    }
  }
};

TEST_F(Report, TurntableFiguresAndPage) {
  const Dataset data = Turntable();
  // A static record of white noise for the Allan figure.
  CalibrateOptions calibrate_options;
  SensorModel s;
  s.noise.setConstant(0.1);
  for (const Sample& x : SimulateFreeRotation(s, 1.0, 4096, 3).samples) {
    calibrate_options.static_record.push_back(x.b);
  }
  calibrate_options.static_rate_hz = 100;
  const auto result = cli::RunCalibrate(data, calibrate_options);
  const fs::path dir = testing::ScratchDir() / "report";
  cli::ReportOptions options;
  options.out_dir = dir.string();
  const cli::ReportFiles files = cli::WriteReport(data, result.results, options);
  ASSERT_TRUE(files.figures_drawn);
  // Per sweep: channels (Fig 3), Lissajous (Figs 4-6), deviation; the norm;
  // the Allan deviation (Fig 8).
  EXPECT_EQ(files.figures.size(), 3u * 3u + 2u);
  for (const char* f : {"sweep_x_channels.png", "sweep_y_lissajous.png",
                        "sweep_z_deviation.png", "norm.png", "allan.png"}) {
    EXPECT_THAT(files.figures, ::testing::Contains(f));
  }
  ExpectFiguresValid(dir, files);
  const std::string html = testing::ReadText(files.page);
  EXPECT_THAT(html, HasSubstr("closed_form"));
  EXPECT_THAT(html, HasSubstr("literal"));
  EXPECT_THAT(html, HasSubstr("sine_fit"));
}

TEST_F(Report, FreeRotationProjectionsAndNorm) {
  SensorModel s = testing::NonDiagonalSensor();
  s.noise.setConstant(0.1);
  const Dataset data = SimulateFreeRotation(s, 48.5, 3000, 4);
  const auto result = cli::RunCalibrate(data, {});
  const fs::path dir = testing::ScratchDir() / "report";
  cli::ReportOptions options;
  options.out_dir = dir.string();
  const cli::ReportFiles files = cli::WriteReport(data, result.results, options);
  EXPECT_THAT(files.figures, ::testing::UnorderedElementsAre("projections.png", "norm.png"));
  ExpectFiguresValid(dir, files);
}

TEST(ReportWithoutGnuplot, WritesDataScriptsAndSaysHowToGetFigures) {
  const Dataset data = Turntable();
  const auto result = cli::RunCalibrate(data, {});
  const fs::path dir = testing::ScratchDir() / "report";
  cli::ReportOptions options;
  options.out_dir = dir.string();
  options.gnuplot = (testing::ScratchDir() / "no-such-gnuplot").string();
  const cli::ReportFiles files = cli::WriteReport(data, result.results, options);
  EXPECT_FALSE(files.figures_drawn);
  EXPECT_TRUE(files.figures.empty());
  EXPECT_TRUE(fs::exists(dir / "sweep_x.dat"));
  EXPECT_TRUE(fs::exists(dir / "sweep_x_lissajous.gp"));
  const std::string html = testing::ReadText(files.page);
  EXPECT_THAT(html, HasSubstr("apt-get install gnuplot-nox"));
  EXPECT_TRUE(References(html).empty());
}

TEST(ReportCli, CalibrateWithReportAndReportCommand) {
  const fs::path dir = testing::ScratchDir();
  const fs::path csv = dir / "sim.csv";
  ASSERT_EQ(testing::RunMagcal("simulate --samples-per-step 2 --noise 0.05 -o '" +
                               csv.string() + "'").status, 0);
  const auto run = testing::RunMagcal("report '" + csv.string() + "' -o '" +
                                      (dir / "r1").string() + "'");
  EXPECT_EQ(run.status, 0) << run.err;
  EXPECT_TRUE(fs::exists(dir / "r1" / "index.html"));
  const auto run2 = testing::RunMagcal("calibrate -q '" + csv.string() + "' --report '" +
                                       (dir / "r2").string() + "'");
  EXPECT_EQ(run2.status, 0) << run2.err;
  EXPECT_TRUE(fs::exists(dir / "r2" / "index.html"));
  // Bad input writes no report at all.
  testing::WriteText(dir / "bad.csv", "bx,by\n1,2\n");
  const auto bad = testing::RunMagcal("report '" + (dir / "bad.csv").string() +
                                      "' -o '" + (dir / "r3").string() + "'");
  EXPECT_EQ(bad.status, 1);
  EXPECT_FALSE(fs::exists(dir / "r3"));
}

// `report --json` writes the JSON of `calibrate --json` (issue 13, item 9).
TEST(ReportCli, JsonIsTheJsonOfCalibrate) {
  const fs::path dir = testing::ScratchDir();
  const std::string csv = (dir / "sim.csv").string();
  ASSERT_EQ(testing::RunMagcal("simulate --samples-per-step 2 --noise 0.05 -o '" +
                               csv + "'").status, 0);
  const std::string no_gnuplot = " --gnuplot '" + (dir / "none").string() + "'";
  const auto cal = testing::RunMagcal("calibrate '" + csv + "' -q --json '" +
                                      (dir / "c.json").string() + "'");
  ASSERT_EQ(cal.status, 0) << cal.err;
  const auto rep = testing::RunMagcal("report '" + csv + "' -o '" +
                                      (dir / "r").string() + "' --json '" +
                                      (dir / "r.json").string() + "'" + no_gnuplot);
  ASSERT_EQ(rep.status, 0) << rep.err;
  EXPECT_TRUE(fs::exists(dir / "r" / "index.html"));
  const nlohmann::json c = nlohmann::json::parse(testing::ReadText(dir / "c.json"));
  EXPECT_EQ(nlohmann::json::parse(testing::ReadText(dir / "r.json")), c);
  const auto to_stdout = testing::RunMagcal(
      "report '" + csv + "' -o '" + (dir / "r2").string() + "' --json -" + no_gnuplot);
  ASSERT_EQ(to_stdout.status, 0) << to_stdout.err;
  EXPECT_EQ(nlohmann::json::parse(to_stdout.out), c);
  // An output naming the input is refused, as for calibrate.
  const auto same = testing::RunMagcal("report '" + csv + "' -o '" +
                                       (dir / "r3").string() + "' --json '" + csv + "'");
  EXPECT_EQ(same.status, 2);
  EXPECT_FALSE(fs::exists(dir / "r3"));
}

// The first tau of the report's allan.dat.
double FirstTau(const fs::path& dat) {
  std::istringstream in(testing::ReadText(dat));
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] != '#') return std::stod(line);
  }
  return 0.0;
}

// The static record of --static: its rate from its t_s column when --rate is
// not given, like `allan`, and its own column names (--static-columns); a
// record without either rate is a usage error naming it (issue 13, item 9).
TEST(ReportCli, StaticRecordRateFromItsTimeStampsAndItsOwnColumns) {
  const fs::path dir = testing::ScratchDir();
  const std::string csv = (dir / "sim.csv").string();
  ASSERT_EQ(testing::RunMagcal("simulate --samples-per-step 2 --noise 0.05 -o '" +
                               csv + "'").status, 0);
  std::string timed = "t_s,mx,my,mz\n", plain = "bx,by,bz\n";
  for (int i = 0; i < 1000; ++i) {
    const std::string b = std::to_string(17.3 + 0.01 * ((i * 7919) % 13 - 6)) +
                          ",-4.1," + std::to_string(40.7 + 0.01 * (i % 5));
    timed += std::to_string(0.5 + i / 40.0) + "," + b + "\n";
    plain += b + "\n";
  }
  const std::string timed_csv = (dir / "timed.csv").string();
  const std::string plain_csv = (dir / "plain.csv").string();
  testing::WriteText(timed_csv, timed);
  testing::WriteText(plain_csv, plain);
  const auto report = [&](const std::string& out, const std::string& extra) {
    return testing::RunMagcal("report '" + csv + "' -o '" + (dir / out).string() +
                              "' --gnuplot '" + (dir / "none").string() + "' " +
                              extra);
  };
  const auto by_time = report("r1", "--static '" + timed_csv +
                                        "' --static-columns mx,my,mz");
  ASSERT_EQ(by_time.status, 0) << by_time.err;
  EXPECT_THAT(by_time.err, HasSubstr("rate 40 Hz estimated from the t_s column"));
  EXPECT_NEAR(FirstTau(dir / "r1" / "allan.dat"), 1.0 / 40.0, 1e-9);
  // --rate still wins; calibrate --report takes the same options.
  const auto run = testing::RunMagcal(
      "calibrate '" + csv + "' -q --report '" + (dir / "r2").string() +
      "' --gnuplot '" + (dir / "none").string() + "' --static '" + timed_csv +
      "' --static-columns mx,my,mz --rate 10");
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_NEAR(FirstTau(dir / "r2" / "allan.dat"), 0.1, 1e-9);
  // Without --static-columns the record's columns are those of the input.
  const auto columns = report("r3", "--static '" + timed_csv + "'");
  EXPECT_EQ(columns.status, 1);
  EXPECT_THAT(columns.err, HasSubstr(timed_csv + ":1: header has no column 'bx'"));
  EXPECT_FALSE(fs::exists(dir / "r3"));
  // No t_s and no --rate.
  const auto no_rate = report("r4", "--static '" + plain_csv + "'");
  EXPECT_EQ(no_rate.status, 2);
  EXPECT_THAT(no_rate.err, HasSubstr("needs --rate HZ: " + plain_csv));
  EXPECT_FALSE(fs::exists(dir / "r4"));
  EXPECT_EQ(report("r5", "--static '" + plain_csv + "' --static-columns a,b").status,
            2);
}

// Opens the page in headless Chromium and checks the screenshot is not blank.
TEST(ReportRendering, ChromiumScreenshotIsNotBlank) {
  if (std::system("command -v chromium >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "Chromium is not installed (apt-get install chromium): the "
                    "rendering test needs it";
  }
  if (!cli::GnuplotAvailable("gnuplot")) GTEST_SKIP() << "gnuplot is not installed";
  const Dataset data = Turntable();
  const auto result = cli::RunCalibrate(data, {});
  const fs::path dir = testing::ScratchDir();
  cli::ReportOptions options;
  options.out_dir = (dir / "report").string();
  const cli::ReportFiles files = cli::WriteReport(data, result.results, options);
  const fs::path shot = dir / "shot.png";
  const std::string cmd =
      "timeout 120 chromium --headless --no-sandbox --disable-gpu --disable-quic "
      "--no-first-run --disable-background-networking --disable-component-update "
      "--disable-sync --hide-scrollbars --user-data-dir='" + (dir / "profile").string() +
      "' --window-size=1200,1600 --screenshot='" + shot.string() + "' 'file://" +
      fs::absolute(files.page).string() + "' >/dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const testing::PngInfo png = testing::InspectPng(testing::ReadText(shot));
  ASSERT_TRUE(png.valid) << png.error;
  EXPECT_EQ(png.width, 1200);
  // Text, tables and figures: well over 2 % of the screen is not background.
  EXPECT_GT(png.foreground_fraction, 0.02);
}

}  // namespace
}  // namespace magcal
