// The calibration report: figures exist and are real PNGs, the page refers
// only to files that exist, and it renders in a browser.
#include "cli/report/html_report.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/calibrate.h"
#include "cli/views/format.h"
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

// The src= of every <img>.
std::set<std::string> Images(const std::string& html) {
  std::set<std::string> refs;
  const std::regex re("<img[^>]*src\\s*=\\s*['\"]([^'\"]+)['\"]");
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
  // The images are the figures drawn; every link is a file beside the page.
  EXPECT_EQ(Images(html), std::set<std::string>(files.figures.begin(), files.figures.end()));
  for (const std::string& r : References(html)) {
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
  // The closed forms' tables, folded, under readable names.
  EXPECT_THAT(html, HasSubstr("<summary>closed forms (the paper&#39;s eqs 6-11)</summary>"));
  EXPECT_THAT(html, HasSubstr("<th title='literal'>literal</th>"));
  EXPECT_THAT(html, HasSubstr("<th title='sine_fit'>sine fit</th>"));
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
  EXPECT_THAT(files.figures, ::testing::UnorderedElementsAre("projections.png", "norm.png",
                                                             "coverage.png"));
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
  EXPECT_TRUE(Images(html).empty());
  for (const std::string& r : References(html)) EXPECT_TRUE(fs::exists(dir / r)) << r;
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

// The turntable report with a static record (the Allan figure) and the
// readings in uT with the field given, as a test record would be.
struct TurntableReport {
  Dataset data;
  cli::CalibrateOutput result;
};

TurntableReport TurntableWithAllan() {
  TurntableReport r;
  r.data = Turntable();
  r.data.units = FieldUnits::kMicrotesla;
  CalibrateOptions options;
  options.field_magnitude = 48.5;
  SensorModel s;
  s.noise.setConstant(0.1);
  for (const Sample& x : SimulateFreeRotation(s, 1.0, 4096, 3).samples) {
    options.static_record.push_back(x.b);
  }
  options.static_rate_hz = 100;
  r.result = cli::RunCalibrate(r.data, options);
  return r;
}

// The page's structure without a browser: the verdict before any table, the
// tables folded, the JSON beside it, every image with its alt text.
TEST(ReportPage, VerdictFirstTablesFoldedJsonBeside) {
  const TurntableReport r = TurntableWithAllan();
  const fs::path dir = testing::ScratchDir() / "report";
  cli::ReportOptions options;
  options.out_dir = dir.string();
  options.draw_figures = false;
  const cli::ReportFiles files = cli::WriteReport(r.data, r.result.results, options);
  const std::string html = testing::ReadText(files.page);
  const std::size_t verdict = html.find("id='verdict'");
  const std::size_t calibration = html.find("id='calibration'");
  const std::size_t details = html.find("<details");
  ASSERT_NE(verdict, std::string::npos);
  ASSERT_NE(calibration, std::string::npos);
  EXPECT_LT(verdict, calibration);
  EXPECT_LT(verdict, html.find("<table"));
  // Every table is inside a folded section, below the figures.
  EXPECT_LT(html.find("id='figures'"), details);
  EXPECT_LT(details, html.find("<table"));
  // The calibration as it is used, and the firmware parameters beside it.
  EXPECT_THAT(html, HasSubstr("B = M (b - o) = M b + b0"));
  EXPECT_THAT(html, HasSubstr("b0 = "));
  EXPECT_THAT(html, HasSubstr("href='px4.params'"));
  EXPECT_THAT(html, HasSubstr("href='ardupilot.parm'"));
  EXPECT_TRUE(fs::exists(dir / "px4.params"));
  EXPECT_THAT(testing::ReadText(dir / "px4.params"), HasSubstr("CAL_MAG0_XOFF"));
  // Readable names, not keys.
  EXPECT_THAT(html, HasSubstr("norm residual RMS (uT)"));
  EXPECT_THAT(html, HasSubstr("offset standard error (uT)"));
  EXPECT_THAT(html, HasSubstr("href='result.json'"));
  EXPECT_EQ(nlohmann::json::parse(testing::ReadText(dir / "result.json")),
            r.result.json);
  EXPECT_THAT(html, HasSubstr("readings in uT"));
  // Self-contained: no scripts, nothing from the network.
  EXPECT_THAT(html, ::testing::Not(HasSubstr("<script")));
  EXPECT_THAT(html, ::testing::Not(HasSubstr("http")));
  EXPECT_THAT(html, HasSubstr("@media print"));
  EXPECT_THAT(html, HasSubstr("break-inside:avoid"));
}

TEST_F(Report, EveryImageHasAltTextAndEveryAxisItsUnits) {
  const TurntableReport r = TurntableWithAllan();
  const fs::path dir = testing::ScratchDir() / "report";
  cli::ReportOptions options;
  options.out_dir = dir.string();
  const cli::ReportFiles files = cli::WriteReport(r.data, r.result.results, options);
  const std::string html = testing::ReadText(files.page);
  const std::regex img("<img [^>]*>");
  int images = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), img);
       it != std::sregex_iterator(); ++it, ++images) {
    EXPECT_THAT(it->str(), ::testing::ContainsRegex("alt='[^']{20,}'")) << it->str();
  }
  EXPECT_EQ(images, static_cast<int>(files.figures.size()));
  // Every axis label names its units: "(uT)", "(deg)", "(s)", or the
  // relative "(... / |B| ...)" of the coverage map.
  const std::regex label("set [xy]label '([^']*)'");
  for (const std::string& gp : files.scripts) {
    const std::string script = testing::ReadText(dir / gp);
    int labels = 0;
    for (auto it = std::sregex_iterator(script.begin(), script.end(), label);
         it != std::sregex_iterator(); ++it) {
      const std::string text = (*it)[1];
      if (text.empty()) continue;  // the upper panel shares the lower's axis
      ++labels;
      EXPECT_THAT(text, ::testing::ContainsRegex("\\((uT|deg|s)\\)|^step$|\\|B\\|"))
          << gp << ": " << text;
    }
    EXPECT_GE(labels, 2) << gp;
    EXPECT_THAT(script, HasSubstr("set format y '%g'")) << gp;
  }
  // The Allan figure: error bars, the -1/2 line of white noise, the
  // recommended tau.
  const std::string allan = testing::ReadText(dir / "allan.gp");
  EXPECT_THAT(allan, HasSubstr("yerrorlines"));
  EXPECT_THAT(allan, HasSubstr("(slope -1/2)"));
  EXPECT_THAT(allan, HasSubstr("recommended tau"));
  // The white-noise line starts at the white-noise level at tau0.
  const AllanResult& a = *r.result.results.allan;
  EXPECT_THAT(allan, HasSubstr(cli::Fmt("%.9g", a.white_noise(0)) + "*sqrt(0.01/x)"));
  // Lissajous: equal aspect, one scale for the three panels (uT throughout).
  const std::string liss = testing::ReadText(dir / "sweep_z_lissajous.gp");
  EXPECT_THAT(liss, HasSubstr("set size ratio -1"));
  const std::regex range("set xrange \\[([^:]+):");
  std::set<std::string> ranges;
  for (auto it = std::sregex_iterator(liss.begin(), liss.end(), range);
       it != std::sregex_iterator(); ++it) {
    ranges.insert((*it)[1]);
  }
  EXPECT_EQ(ranges.size(), 1u);
  ExpectFiguresValid(dir, files);
}

// A rerun into the folder of an earlier report leaves none of the files its
// manifest lists that the new one does not write, and nothing else is
// touched.
TEST(ReportFolder, RerunRemovesTheEarlierReportsFilesOnly) {
  const fs::path dir = testing::ScratchDir() / "report";
  cli::ReportOptions options;
  options.out_dir = dir.string();
  options.draw_figures = false;
  const Dataset turntable = Turntable();
  cli::WriteReport(turntable, cli::RunCalibrate(turntable, {}).results, options);
  EXPECT_TRUE(fs::exists(dir / "sweep_x_channels.gp"));
  testing::WriteText(dir / "notes.txt", "mine\n");
  // A file named like a report's that no manifest lists (the user's, or a
  // report's written before the folder had its list of files): kept.
  testing::WriteText(dir / "sweep_y_lissajous.png", "old");
  SensorModel s = testing::NonDiagonalSensor();
  s.noise.setConstant(0.1);
  const Dataset free = SimulateFreeRotation(s, 48.5, 3000, 4);
  const cli::ReportFiles files =
      cli::WriteReport(free, cli::RunCalibrate(free, {}).results, options);
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) {
    names.insert(entry.path().filename().string());
  }
  std::set<std::string> expected = {"index.html", "result.json", "samples.dat",
                                    "coverage.dat", "notes.txt", ".magcal-report-files",
                                    "sweep_y_lissajous.png"};
  for (const std::string& gp : files.scripts) expected.insert(gp);
  EXPECT_EQ(names, expected);
  EXPECT_EQ(testing::ReadText(dir / "notes.txt"), "mine\n");
  EXPECT_EQ(testing::ReadText(dir / "sweep_y_lissajous.png"), "old");
}

TEST(ReportPage, RawUnitsSayHowToGetFirmwareParameters) {
  const Dataset data = Turntable();  // units raw
  const fs::path dir = testing::ScratchDir() / "report";
  cli::ReportOptions options;
  options.out_dir = dir.string();
  options.draw_figures = false;
  const cli::ReportFiles files =
      cli::WriteReport(data, cli::RunCalibrate(data, {}).results, options);
  const std::string html = testing::ReadText(files.page);
  EXPECT_THAT(html, HasSubstr("rerun with --units"));
  EXPECT_THAT(html, HasSubstr("relative to F"));
  EXPECT_FALSE(fs::exists(dir / "px4.params"));
}

TEST(ReportPage, NoCalibrationIsTheVerdict) {
  // One sweep: the norm fit and the closed forms cannot determine M.
  Dataset data = Turntable();
  std::vector<Step> x;
  for (const Step& s : data.steps) {
    if (s.sweep == Sweep::kX) x.push_back(s);
  }
  data.steps = x;
  const auto result = cli::RunCalibrate(data, {});
  ASSERT_FALSE(result.results.calibration.has_value());
  const fs::path dir = testing::ScratchDir() / "report";
  cli::ReportOptions options;
  options.out_dir = dir.string();
  options.draw_figures = false;
  const std::string html = testing::ReadText(cli::WriteReport(data, result.results, options).page);
  EXPECT_THAT(html, HasSubstr("Verdict: no calibration"));
  EXPECT_THAT(html, HasSubstr("What to do:"));
  EXPECT_LT(html.find("Verdict"), html.find("<table"));
}

TEST(ReportPage, AdviceKeysOnTheWarningCodeNotItsWords) {
  // A coverage-gap warning worded without "coverage:" gets the coverage
  // advice; an outlier warning that says "coverage:" does not.
  const Dataset data = Turntable();
  CalibrateResults results = cli::RunCalibrate(data, {}).results;
  ASSERT_TRUE(results.calibration.has_value());
  results.warnings = {{WarningCode::kCoverageGap, "few samples towards -z"},
                      {WarningCode::kOutlier, "outlier: coverage: step 3"}};
  const fs::path dir = testing::ScratchDir() / "report_codes";
  cli::ReportOptions options;
  options.out_dir = dir.string();
  options.draw_figures = false;
  const std::string html =
      testing::ReadText(cli::WriteReport(data, results, options).page);
  const std::string advice =
      "turn the sensor towards the white areas of the coverage map";
  const std::size_t first = html.find(advice);
  ASSERT_NE(first, std::string::npos);
  EXPECT_EQ(html.find(advice, first + 1),
            std::string::npos);  // once: the gap's
  EXPECT_LT(html.find("few samples towards -z"), first);
  EXPECT_LT(first, html.find("outlier: coverage: step 3"));
}

// Free rotation has no repeated samples; with a static record the verdict
// compares the calibrated norm with what the record's white noise alone
// gives. Both records have sigma = 0.1 per channel: the ratio is 1 within
// the sampling error of the two RMS values (1 / sqrt(2 N): 1.3 % for the
// 3000 samples, 1.1 % for the 4096 of the record; the fit's 9 parameters
// shrink the residual by sqrt(1 - 9 / 3000), 0.15 %), so [0.92, 1.08]
// holds at more than 4 sigma.
TEST(ReportPage, FreeRotationNoiseFromTheStaticRecord) {
  SensorModel s = testing::NonDiagonalSensor();
  s.noise.setConstant(0.1);
  const Dataset data = SimulateFreeRotation(s, 48.5, 3000, 4);
  CalibrateOptions options;
  // Still: a field of magnitude 0 reads the offset plus the noise.
  SensorModel still;
  still.noise.setConstant(0.1);
  for (const Sample& x : SimulateFreeRotation(still, 0.0, 4096, 3).samples) {
    options.static_record.push_back(x.b);
  }
  options.static_rate_hz = 50;
  const auto result = cli::RunCalibrate(data, options);
  ASSERT_TRUE(result.results.calibration.has_value());
  const fs::path dir = testing::ScratchDir() / "report";
  cli::ReportOptions report;
  report.out_dir = dir.string();
  report.draw_figures = false;
  const std::string html = testing::ReadText(cli::WriteReport(data, result.results, report).page);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      html, m, std::regex("white noise alone gives ([-0-9.e+]+) \\(ratio ([-0-9.e+]+)\\)")))
      << html.substr(0, 4000);
  EXPECT_GT(std::stod(m[2]), 0.92);
  EXPECT_LT(std::stod(m[2]), 1.08);
  EXPECT_THAT(html, HasSubstr("consistent with the noise"));
}

// Ideal free rotation (2000 samples over the whole sphere, no static
// record): the data determine the calibration, so the verdict is green; the
// noise, known only from the residuals, is said, not a reason for amber.
TEST(ReportPage, IdealFreeRotationIsGreen) {
  SensorModel s = testing::NonDiagonalSensor();
  s.noise.setConstant(0.05);
  const Dataset data = SimulateFreeRotation(s, 48.5, 2000, 9);
  const auto result = cli::RunCalibrate(data, CalibrateOptions());
  ASSERT_TRUE(result.results.calibration.has_value());
  EXPECT_TRUE(result.results.warnings.empty())
      << result.results.warnings.front().message;
  const fs::path dir = testing::ScratchDir() / "report";
  cli::ReportOptions report;
  report.out_dir = dir.string();
  report.draw_figures = false;
  const std::string html = testing::ReadText(cli::WriteReport(data, result.results, report).page);
  EXPECT_THAT(html, HasSubstr("<section id='verdict' class='verdict good'>"));
  EXPECT_THAT(html, HasSubstr("the noise estimated from its residuals"));
  EXPECT_THAT(html, HasSubstr("this RMS is itself its estimate"));
}

// The coverage map's cells: 18 bands x 36 sectors of equal area, each the
// samples in it over a uniform cover's share, so the cells average exactly
// 1 (to the file's 9 digits); the caption counts the empty cells as the
// data file has them.
TEST(ReportPage, CoverageMapCellsAverageOneAndTheCaptionCountsTheEmpty) {
  SensorModel s = testing::NonDiagonalSensor();
  s.noise.setConstant(0.1);
  const Dataset data = SimulateFreeRotation(s, 48.5, 3000, 4);
  const auto result = cli::RunCalibrate(data, {});
  ASSERT_TRUE(result.results.calibration.has_value());
  const fs::path dir = testing::ScratchDir() / "report";
  cli::ReportOptions report;
  report.out_dir = dir.string();
  report.draw_figures = false;
  const std::string html = testing::ReadText(cli::WriteReport(data, result.results, report).page);
  std::istringstream in(testing::ReadText(dir / "coverage.dat"));
  double sum = 0.0;
  int cells = 0, empty = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream f(line);
    double lon = 0, uz = 0, rel = -1;
    f >> lon >> uz >> rel;
    EXPECT_GE(rel, 0.0);
    EXPECT_LE(std::abs(lon), 180.0);
    EXPECT_LE(std::abs(uz), 1.0);
    sum += rel;
    ++cells;
    if (rel == 0.0) ++empty;
  }
  ASSERT_EQ(cells, 18 * 36);
  EXPECT_NEAR(sum / cells, 1.0, 1e-8);
  EXPECT_THAT(html, HasSubstr("white: no samples (" + std::to_string(empty) + " cells"));
}

// The rows of a gnuplot data file: numbers per line, comments skipped; a
// blank line ends a block (gnuplot's index counts blocks after two).
std::vector<std::vector<double>> DataRows(const fs::path& file) {
  std::vector<std::vector<double>> rows;
  std::istringstream in(testing::ReadText(file));
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::vector<double> row;
    for (std::string f; fields >> f;) row.push_back(std::stod(f));
    rows.push_back(row);
  }
  return rows;
}

// The known-angle fit's residual per step, as the figure draws it, is the
// fit's own model: noise-free, the step means are reproduced to rounding,
// with the angles as recorded and with the angles negated and
// --reverse-angles, whose fit runs on the negated angles.
TEST(ReportKnownAngle, ResidualsPerSweepAreTheFittedModels) {
  for (const bool reversed : {false, true}) {
    SCOPED_TRACE(reversed ? "reversed angles" : "angles as recorded");
    SimulatorOptions sim;
    sim.sensor = testing::NonDiagonalSensor();
    sim.samples_per_step = 1;
    sim.step_deg = 5;
    sim.seed = 12;
    Dataset data = SimulateTurntable(sim);
    data.units = FieldUnits::kMicrotesla;
    CalibrateOptions options;
    options.method = CalibrationMethod::kTurntable;
    options.field_magnitude = sim.field.magnitude;
    if (reversed) {
      for (Step& st : data.steps) st.angle_deg = -st.angle_deg;
      options.turntable.reverse_angles = true;
    }
    const auto result = cli::RunCalibrate(data, options);
    ASSERT_TRUE(result.results.turntable.has_value());
    ASSERT_TRUE(result.results.turntable->IsSolutionUsable())
        << result.results.turntable->summary.message;
    const fs::path dir = testing::ScratchDir() / (reversed ? "rev" : "fwd");
    cli::ReportOptions report;
    report.out_dir = dir.string();
    report.draw_figures = false;
    const cli::ReportFiles files = cli::WriteReport(data, result.results, report);
    EXPECT_THAT(files.scripts, ::testing::Contains("known_angle.gp"));
    const auto rows = DataRows(dir / "known_angle.dat");
    ASSERT_EQ(rows.size(), data.steps.size());
    // Rows in sweep order x, y, z, each sweep's steps in recording order.
    std::size_t i = 0;
    for (Sweep k : data.SweepsPresent()) {
      for (const Step& st : data.StepsOf(k)) {
        ASSERT_EQ(rows[i].size(), 7u);
        EXPECT_DOUBLE_EQ(rows[i][0], st.angle_deg);
        for (int j = 1; j <= 3; ++j) {
          // Noise-free: the residual is rounding, 1e-9 of the field.
          EXPECT_NEAR(rows[i][j], 0.0, 1e-9 * sim.field.magnitude) << "row " << i;
        }
        ++i;
      }
    }
    const std::string gp = testing::ReadText(dir / "known_angle.gp");
    EXPECT_THAT(gp, HasSubstr("set xlabel 'turntable angle (deg)'"));
    EXPECT_THAT(gp, HasSubstr("set ylabel 'residual (uT)'"));
    EXPECT_THAT(gp, HasSubstr("multiplot layout 3,1"));
  }
}

// A model error shows in the residuals: an encoder error in the x sweep's
// angles (2 deg peak, twice a turn: no angle zero or mount absorbs it)
// leaves its pattern in that sweep's residuals, whose RMS per sweep is the
// fit's own.
TEST(ReportKnownAngle, AnAngleErrorShowsInItsSweepsResiduals) {
  SimulatorOptions sim;
  sim.sensor = testing::NonDiagonalSensor();
  sim.samples_per_step = 1;
  sim.step_deg = 5;
  Dataset data = SimulateTurntable(sim);
  for (Step& st : data.steps) {
    if (st.sweep == Sweep::kX) st.angle_deg += 2.0 * std::sin(2.0 * st.angle_deg * kDegToRad);
  }
  CalibrateOptions options;
  options.method = CalibrationMethod::kTurntable;
  const auto result = cli::RunCalibrate(data, options);
  ASSERT_TRUE(result.results.turntable.has_value());
  const TurntableFitResult& t = *result.results.turntable;
  const fs::path dir = testing::ScratchDir();
  cli::ReportOptions report;
  report.out_dir = dir.string();
  report.draw_figures = false;
  cli::WriteReport(data, result.results, report);
  const auto rows = DataRows(dir / "known_angle.dat");
  ASSERT_EQ(rows.size(), data.steps.size());
  // The figure's residuals have, per sweep, the RMS the fit reports.
  std::size_t i = 0;
  for (Sweep k : data.SweepsPresent()) {
    const std::size_t n = data.StepsOf(k).size();
    double sum = 0.0;
    for (std::size_t r = i; r < i + n; ++r) {
      for (int j = 1; j <= 3; ++j) sum += rows[r][j] * rows[r][j];
    }
    i += n;
    EXPECT_NEAR(std::sqrt(sum / (3.0 * n)),
                t.points.residual_rms(SweepIndex(k)),
                1e-9 * t.points.residual_rms(SweepIndex(k)) + 1e-12)
        << ToString(k);
  }
  EXPECT_GT(t.points.residual_rms(0), 10.0 * t.points.residual_rms(2));
}

// Hand turns without angles (sweep,bx,by,bz): per sweep, the calibrated
// channels with the circle and each point's radial deviation against its
// own polar angle; the free-rotation figures beside them.
TEST(ReportHandTurns, PerSweepFiguresAgainstThePolarAngle) {
  SimulatorOptions sim;
  sim.sensor = testing::NonDiagonalSensor();
  sim.sensor.noise.setConstant(0.02);
  sim.samples_per_step = 1;
  sim.step_deg = 2;
  sim.seed = 5;
  const Dataset turntable = SimulateTurntable(sim);
  Dataset data;
  data.kind = DataKind::kFreeRotation;
  data.source = "hand turns";
  for (const Step& st : turntable.steps) {
    Sample sample;
    sample.sweep = st.sweep;
    sample.b = st.mean;
    data.samples.push_back(sample);
  }
  const auto result = cli::RunCalibrate(data, {});
  ASSERT_TRUE(result.results.calibration.has_value());
  ASSERT_TRUE(result.results.nonlinearity.has_value());
  const fs::path dir = testing::ScratchDir();
  cli::ReportOptions report;
  report.out_dir = dir.string();
  report.draw_figures = false;
  const cli::ReportFiles files = cli::WriteReport(data, result.results, report);
  EXPECT_THAT(files.scripts, ::testing::IsSupersetOf({"hand_x.gp", "hand_y.gp", "hand_z.gp",
                                                      "coverage.gp", "projections.gp"}));
  for (const SweepNonlinearity& k : result.results.nonlinearity->sweeps) {
    const std::string K = ToString(k.sweep);
    const auto rows = DataRows(dir / ("hand_" + K + ".dat"));
    ASSERT_EQ(rows.size(), k.circle.deviations.size()) << K;
    double max_abs = 0.0, last = -180.0;
    for (const auto& r : rows) {
      // In order of the polar angle, within (-180, 180].
      EXPECT_GE(r[0], last) << K;
      EXPECT_LE(r[0], 180.0) << K;
      last = r[0];
      // Each point's own polar angle about the circle's centre.
      EXPECT_NEAR(r[0],
                  std::atan2(r[2] - k.circle.centre(k.q), r[1] - k.circle.centre(k.p)) *
                      kRadToDeg,
                  1e-6)
          << K;
      max_abs = std::max(max_abs, std::abs(r[3]));
    }
    // The file's 9 significant digits: a relative rounding of 5e-9.
    EXPECT_NEAR(max_abs, k.circle.max_deviation, 1e-8 * k.circle.max_deviation) << K;
    const std::string gp = testing::ReadText(dir / ("hand_" + K + ".gp"));
    EXPECT_THAT(gp, HasSubstr("set xlabel 'polar angle (deg)'"));
  }
  const std::string html = testing::ReadText(files.page);
  EXPECT_THAT(html, HasSubstr("hand turns about x y z"));
}

// A real free-rotation recording (an IMU tumbled in all directions): the
// coverage map and a verdict, the first screen as for the turntable.
TEST_F(Report, RealFreeRotationRecordingHasTheCoverageMap) {
  const std::string path = testing::RealDataPath("accmag-ck-explorer/acc_mag_log.csv");
  ASSERT_TRUE(fs::exists(path)) << path;
  ReadOptions read;
  read.field_columns = {"mx", "my", "mz"};
  const Dataset data = ReadCsv(path, read);
  const auto result = cli::RunCalibrate(data, {});
  ASSERT_TRUE(result.results.calibration.has_value()) << result.results.no_calibration_reason;
  const fs::path dir = testing::ScratchDir() / "report";
  cli::ReportOptions options;
  options.out_dir = dir.string();
  const cli::ReportFiles files = cli::WriteReport(data, result.results, options);
  EXPECT_THAT(files.figures, ::testing::IsSupersetOf({"coverage.png", "projections.png",
                                                      "norm.png"}));
  ExpectFiguresValid(dir, files);
  const std::string html = testing::ReadText(files.page);
  EXPECT_THAT(html, HasSubstr("Verdict: "));
  EXPECT_THAT(html, HasSubstr("of the sphere"));
  EXPECT_LT(html.find("id='verdict'"), html.find("<table"));
}

// Headless Chromium, where installed (CI installs it; elsewhere the
// rendering tests skip). As root it needs --no-sandbox; each run gets its
// own profile folder and a time limit.
bool ChromiumAvailable() {
  return std::system("command -v chromium >/dev/null 2>&1") == 0;
}

std::string Chromium(const fs::path& profile, int width, int height) {
  return "timeout 60 chromium --headless --no-sandbox --disable-gpu --disable-quic "
         "--no-first-run --disable-background-networking --disable-component-update "
         "--disable-sync --disable-extensions --hide-scrollbars "
         "--force-device-scale-factor=1 --virtual-time-budget=5000 --window-size=" +
         std::to_string(width) + "," + std::to_string(height) + " --user-data-dir='" +
         profile.string() + "' ";
}

// The probe: a page beside the report's (which has no script) that shows
// it in a frame of width x height and, once it and every image have
// loaded, writes "name=value;..." into <pre id='probe'>: the document
// positions of the verdict, the calibration and the key figure, the images
// and how many failed to load, the tables and how many come before the
// verdict, the page's width. A frame, since headless Chromium lays a page
// out no narrower than 500 px, wider than a phone.
std::string ProbePage(int width, int height) {
  return "<!DOCTYPE html><html><body style='margin:0'><iframe id='f' "
         "src='index.html' width='" + std::to_string(width) + "' height='" +
         std::to_string(height) +
         "' style='border:0;display:block'></iframe><pre id='probe'></pre><script>"
         "window.addEventListener('load',function(){"
         "var D=document.getElementById('f').contentDocument,W=D.defaultView;"
         "function top(s){var e=D.querySelector(s);"
         "return e?e.getBoundingClientRect().top+W.scrollY:-1;}"
         "function bottom(s){var e=D.querySelector(s);"
         "return e?e.getBoundingClientRect().bottom+W.scrollY:-1;}"
         "var im=D.images,broken=0;for(var i=0;i<im.length;i++){"
         "if(!im[i].complete||im[i].naturalWidth==0)broken++;}"
         "var v=D.getElementById('verdict'),t=D.getElementsByTagName('table'),"
         "before=0;for(var i=0;i<t.length;i++){if(v&&(t[i].compareDocumentPosition(v)&"
         "Node.DOCUMENT_POSITION_FOLLOWING))before++;}"
         "document.getElementById('probe').textContent="
         "'verdict_top='+top('#verdict')+';verdict_heading_bottom='+bottom('#verdict h2')+"
         "';calibration_top='+top('#calibration')+';calibration_matrix_bottom='+"
         "bottom('#calibration pre')+';figure_top='+top('#key-figure img')+"
         "';figure_bottom='+bottom('#key-figure img')+';images='+im.length+"
         "';broken='+broken+';tables='+t.length+';tables_before_verdict='+before+"
         "';viewport_width='+W.innerWidth+';page_width='+D.documentElement.scrollWidth;"
         "});</script></body></html>\n";
}

// The probe's numbers for `page` rendered at width x height.
std::map<std::string, double> Probe(const fs::path& page, const fs::path& work, int width,
                                    int height) {
  const fs::path probe_page = page.parent_path() / "probe.html";
  testing::WriteText(probe_page, ProbePage(width, height));
  const fs::path dom_file = work / ("dom" + std::to_string(width) + ".html");
  const std::string cmd = Chromium(work / "profile", std::max(width, 500), height + 40) +
                          "--allow-file-access-from-files --dump-dom 'file://" +
                          fs::absolute(probe_page).string() + "' >'" + dom_file.string() +
                          "' 2>/dev/null";
  const int rc = std::system(cmd.c_str());
  fs::remove(probe_page);
  EXPECT_EQ(rc, 0) << cmd;
  std::map<std::string, double> out;
  const std::string dom = testing::ReadText(dom_file);
  const std::size_t at = dom.find("id=\"probe\">");
  if (at == std::string::npos) return out;
  std::istringstream in(dom.substr(at + 11, dom.find("</pre>", at) - at - 11));
  std::string item;
  while (std::getline(in, item, ';')) {
    const std::size_t eq = item.find('=');
    if (eq != std::string::npos) out[item.substr(0, eq)] = std::stod(item.substr(eq + 1));
  }
  EXPECT_EQ(out.count("viewport_width") ? out.at("viewport_width") : 0.0,
            static_cast<double>(width));
  return out;
}

// A screenshot of `page` at width x height, checked as a PNG of that size
// that is not blank.
void ExpectScreenshotNotBlank(const fs::path& page, const fs::path& work, int width,
                              int height) {
  const fs::path shot = work / ("shot" + std::to_string(width) + ".png");
  const std::string cmd = Chromium(work / "profile", width, height) + "--screenshot='" +
                          shot.string() + "' 'file://" + fs::absolute(page).string() +
                          "' >/dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const testing::PngInfo png = testing::InspectPng(testing::ReadText(shot));
  ASSERT_TRUE(png.valid) << png.error;
  EXPECT_EQ(png.width, width);
  EXPECT_EQ(png.height, height);
  // Text, the calibration and the key figure: well over 2 % of the screen
  // is not background.
  EXPECT_GT(png.foreground_fraction, 0.02) << width;
}

// The first screen's checks at 1280 x 900, from the DOM: the verdict, the
// calibration and the key figure within the first 900 px, every image
// loaded, no table before the verdict, nothing wider than the window.
void ExpectFirstScreen(const std::map<std::string, double>& v, std::size_t figures) {
  ASSERT_EQ(v.count("page_width"), 1u) << "the probe did not run";
  EXPECT_GE(v.at("verdict_top"), 0);
  EXPECT_LE(v.at("verdict_heading_bottom"), 900);
  EXPECT_GE(v.at("calibration_top"), 0);
  EXPECT_LE(v.at("calibration_matrix_bottom"), 900);
  EXPECT_GE(v.at("figure_top"), 0);
  EXPECT_LE(v.at("figure_bottom"), 900);
  EXPECT_EQ(v.at("images"), static_cast<double>(figures));
  EXPECT_EQ(v.at("broken"), 0);
  EXPECT_GT(v.at("tables"), 0);
  EXPECT_EQ(v.at("tables_before_verdict"), 0);
  EXPECT_LE(v.at("page_width"), 1280);
}

class ReportRendering : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!ChromiumAvailable()) {
      GTEST_SKIP() << "Chromium is not installed (apt-get install chromium): the "
                      "rendering tests need it";
    }
    if (!cli::GnuplotAvailable("gnuplot")) GTEST_SKIP() << "gnuplot is not installed";
  }
};

// The turntable page in headless Chromium: the first screen at 1280 x 900;
// at a phone's 390 px the page is no wider than the screen; screenshots at
// both widths are not blank.
TEST_F(ReportRendering, TurntableFirstScreenHoldsVerdictCalibrationAndFigure) {
  const TurntableReport r = TurntableWithAllan();
  const fs::path dir = testing::ScratchDir();
  cli::ReportOptions options;
  options.out_dir = (dir / "report").string();
  const cli::ReportFiles files = cli::WriteReport(r.data, r.result.results, options);
  ASSERT_TRUE(files.figures_drawn);
  ExpectFirstScreen(Probe(files.page, dir, 1280, 900), files.figures.size());
  const std::map<std::string, double> phone = Probe(files.page, dir, 390, 844);
  ASSERT_EQ(phone.count("page_width"), 1u) << "the probe did not run";
  EXPECT_LE(phone.at("page_width"), 390);
  EXPECT_EQ(phone.at("broken"), 0);
  // On a phone the verdict still comes first, its heading on the first screen.
  EXPECT_LE(phone.at("verdict_heading_bottom"), 844);
  ExpectScreenshotNotBlank(files.page, dir, 1280, 900);
  ExpectScreenshotNotBlank(files.page, dir, 390, 844);
}

// The free-rotation page (projections, the coverage map, the norm as the
// key figure) passes the same first-screen checks.
TEST_F(ReportRendering, FreeRotationFirstScreenHoldsVerdictCalibrationAndFigure) {
  SensorModel s = testing::NonDiagonalSensor();
  s.noise.setConstant(0.1);
  Dataset data = SimulateFreeRotation(s, 48.5, 3000, 4);
  data.units = FieldUnits::kMicrotesla;
  CalibrateOptions calibrate;
  calibrate.field_magnitude = 48.5;
  const auto result = cli::RunCalibrate(data, calibrate);
  ASSERT_TRUE(result.results.calibration.has_value());
  const fs::path dir = testing::ScratchDir();
  cli::ReportOptions options;
  options.out_dir = (dir / "report").string();
  const cli::ReportFiles files = cli::WriteReport(data, result.results, options);
  ASSERT_TRUE(files.figures_drawn);
  EXPECT_THAT(files.figures, ::testing::Contains("coverage.png"));
  ExpectFirstScreen(Probe(files.page, dir, 1280, 900), files.figures.size());
}

}  // namespace
}  // namespace magcal
