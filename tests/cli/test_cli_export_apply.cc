// The device round trip on the command line: calibrate a file whose column
// names give its units, export the firmware's parameters, apply the
// calibration to a recording; the new input formats; progress lines.
#include <cmath>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/progress.h"
#include "magcal/calibration.h"
#include "magcal/csv.h"
#include "magcal/simulator.h"
#include "test_util.h"

namespace magcal {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

// A free-rotation recording in uT (header bx_ut,by_ut,bz_ut), noise-free.
std::filesystem::path WriteRecording(const std::filesystem::path& dir) {
  SensorModel s = testing::NonDiagonalSensor();
  s.offset << 13.719, -21.284, 7.4517;
  std::vector<Sample> samples;
  SimulateFreeRotationSamples(s, 48.5, 2000, 7, [&](const Sample& x) { samples.push_back(x); });
  std::ostringstream csv;
  WriteSamplesCsv(csv, samples);
  std::string text = csv.str();
  text.replace(0, text.find('\n'), "bx_ut,by_ut,bz_ut");
  const auto path = dir / "rec.csv";
  testing::WriteText(path, text);
  return path;
}

// `calibrate CSV --field 48.5 --json` into cal.json beside it.
std::filesystem::path CalibrateToJson(const std::filesystem::path& csv) {
  const auto json = csv.parent_path() / "cal.json";
  const auto run = testing::RunMagcal("calibrate '" + csv.string() + "' --field 48.5 -q --json '" +
                                      json.string() + "'");
  EXPECT_EQ(run.status, 0) << run.err;
  return json;
}

Calibration CalibrationOf(const nlohmann::json& j) {
  Calibration c;
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) c.matrix(i, k) = j.at("matrix")[i][k].get<double>();
    c.offset(i) = j.at("offset")[i].get<double>();
  }
  return c;
}

std::vector<std::vector<double>> CsvNumbers(const std::string& text, std::string* header) {
  std::istringstream in(text);
  std::getline(in, *header);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::istringstream f(line);
    std::string cell;
    while (std::getline(f, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  return rows;
}

TEST(CliExport, CalibrateWritesUnitsAndFieldAndExportsPx4ToStdout) {
  const auto dir = testing::ScratchDir();
  const auto csv = WriteRecording(dir);
  const auto json = dir / "cal.json";
  const auto run = testing::RunMagcal("calibrate '" + csv.string() + "' --field 48.5 --json '" +
                                      json.string() + "' --export px4");
  ASSERT_EQ(run.status, 0) << run.err;
  // The parameter file on stdout, the report on stderr.
  EXPECT_THAT(run.out, HasSubstr("\tCAL_MAG0_XOFF\t"));
  EXPECT_THAT(run.out, Not(HasSubstr("Fit: least squares")));
  EXPECT_THAT(run.err, HasSubstr("readings in uT"));
  const nlohmann::json j = nlohmann::json::parse(testing::ReadText(json));
  EXPECT_EQ(j.at("units"), "uT");
  EXPECT_EQ(j.at("calibration").at("units"), "uT");
  EXPECT_EQ(j.at("calibration").at("field").get<double>(), 48.5);
  // XOFF is the offset in gauss (1 uT = 0.01 gauss), to the 9 digits written.
  const Calibration c = CalibrationOf(j.at("calibration"));
  std::istringstream lines(run.out);
  std::string line;
  std::map<std::string, double> p;
  while (std::getline(lines, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream f(line);
    std::string v, comp, name, value;
    f >> v >> comp >> name >> value;
    p[name] = std::stod(value);
  }
  EXPECT_NEAR(p.at("CAL_MAG0_XOFF"), 0.01 * c.offset(0), 1e-8 * std::abs(c.offset(0)));
  EXPECT_NEAR(p.at("CAL_MAG0_ZOFF"), 0.01 * c.offset(2), 1e-8 * std::abs(c.offset(2)));
  // Noise-free: the offset is the truth.
  EXPECT_NEAR(c.offset(0), 13.719, 1e-6);
}

TEST(CliExport, ExportCommandWritesEachFormatAndRefusesUnknownUnits) {
  const auto dir = testing::ScratchDir();
  const auto csv = WriteRecording(dir);
  const auto json = CalibrateToJson(csv);
  const std::map<std::string, std::string> expect = {{"px4", "CAL_MAG2_XSCALE"},
                                                     {"ardupilot", "COMPASS_DIA3_X,"},
                                                     {"matlab", "A = ["},
                                                     {"c", "static const float magcal_matrix"},
                                                     {"json", "\"magcal-calibration\""}};
  for (const auto& [format, text] : expect) {
    const auto out = dir / ("export." + format);
    const auto run = testing::RunMagcal("export '" + json.string() + "' --format " + format +
                                        " --instance 2 -o '" + out.string() + "'");
    ASSERT_EQ(run.status, 0) << format << ": " << run.err;
    EXPECT_THAT(testing::ReadText(out), HasSubstr(text)) << format;
  }
  // A calibration from raw readings: PX4 needs the units.
  const auto raw_csv = dir / "raw.csv";
  std::string text = testing::ReadText(csv);
  text.replace(0, text.find('\n'), "bx,by,bz");
  testing::WriteText(raw_csv, text);
  const auto raw_json = dir / "raw.json";
  ASSERT_EQ(testing::RunMagcal("calibrate '" + raw_csv.string() + "' -q --json '" +
                               raw_json.string() + "'")
                .status,
            0);
  const auto refused = testing::RunMagcal("export '" + raw_json.string() + "' --format px4");
  EXPECT_EQ(refused.status, 2);
  EXPECT_THAT(refused.err, HasSubstr("--units"));
  EXPECT_EQ(testing::RunMagcal("export '" + raw_json.string() + "' --format px4 --units uT")
                .status,
            0);
  // A sensor slot the firmware does not have: refused before anything is
  // calibrated or written.
  const auto slot_json = dir / "slot.json";
  const auto slot = testing::RunMagcal("calibrate '" + csv.string() +
                                       "' --field 48.5 -q --export px4 --export-instance 4 --json '" +
                                       slot_json.string() + "'");
  EXPECT_EQ(slot.status, 2);
  EXPECT_THAT(slot.err, HasSubstr("--export-instance"));
  EXPECT_FALSE(std::filesystem::exists(slot_json));
}

TEST(CliExport, ExportOfNoCalibrationSaysWhyAndWritesNothing) {
  const auto dir = testing::ScratchDir();
  const auto json = dir / "none.json";
  testing::WriteText(json, "{\"calibration\": null, \"no_calibration_reason\": \"fit: too few points\"}");
  const auto out = dir / "out.params";
  const auto run = testing::RunMagcal("export '" + json.string() + "' --format px4 -o '" +
                                      out.string() + "'");
  EXPECT_EQ(run.status, 1);
  EXPECT_THAT(run.err, HasSubstr("too few points"));
  EXPECT_THAT(run.err, HasSubstr(json.string()));
  EXPECT_FALSE(std::filesystem::exists(out));
  testing::WriteText(json, "{\"calibration\": {\"matrix\": [[1,0,0],[0,1,0]], \"offset\": [0,0,0]}}");
  const auto bad = testing::RunMagcal("export '" + json.string() + "' --format json");
  EXPECT_EQ(bad.status, 1);
  EXPECT_THAT(bad.err, HasSubstr("'matrix'"));
  testing::WriteText(json, "{\"calibration\": ");
  const auto cut = testing::RunMagcal("export '" + json.string() + "' --format json");
  EXPECT_EQ(cut.status, 1);
  EXPECT_THAT(cut.err, HasSubstr("not JSON at byte"));
}

TEST(CliApply, AppliesTheCalibrationToEveryRowAndKeepsTheInputSafe) {
  const auto dir = testing::ScratchDir();
  const auto csv = WriteRecording(dir);
  const auto json = CalibrateToJson(csv);
  const Calibration c =
      CalibrationOf(nlohmann::json::parse(testing::ReadText(json)).at("calibration"));
  const auto out = dir / "calibrated.csv";
  const auto run = testing::RunMagcal("apply '" + json.string() + "' '" + csv.string() +
                                      "' -o '" + out.string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  std::string header;
  const auto rows = CsvNumbers(testing::ReadText(out), &header);
  EXPECT_EQ(header, "Bx,By,Bz,|B|");
  const Dataset raw = ReadCsv(csv.string());
  ASSERT_EQ(rows.size(), raw.samples.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Eigen::Vector3d b = c.Apply(raw.samples[i].b);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(rows[i][k], b(k), 1e-12 * 48.5);
    // Noise-free: every calibrated norm is F.
    EXPECT_NEAR(rows[i][3], 48.5, 1e-6);
  }
  // The output never replaces an input.
  const std::string before = testing::ReadText(csv);
  const auto refused = testing::RunMagcal("apply '" + json.string() + "' '" + csv.string() +
                                          "' -o '" + csv.string() + "'");
  EXPECT_EQ(refused.status, 2);
  EXPECT_EQ(testing::ReadText(csv), before);
  // A bad row: the error names file and line, and no output is left.
  testing::WriteText(dir / "bad.csv", "bx,by,bz\n1,2,3\n4,x,6\n");
  const auto bad_out = dir / "bad_out.csv";
  const auto bad = testing::RunMagcal("apply '" + json.string() + "' '" +
                                      (dir / "bad.csv").string() + "' -o '" +
                                      bad_out.string() + "'");
  EXPECT_EQ(bad.status, 1);
  EXPECT_THAT(bad.err, HasSubstr("bad.csv:3"));
  EXPECT_FALSE(std::filesystem::exists(bad_out));
}

TEST(CliInput, SemicolonHeaderlessAndUnitsOptions) {
  const auto dir = testing::ScratchDir();
  const auto csv = WriteRecording(dir);
  std::string text = testing::ReadText(csv);
  // Header-less, tab-separated, time in column 1: --columns 2,3,4.
  std::istringstream in(text);
  std::string line, tsv;
  std::getline(in, line);
  int i = 0;
  while (std::getline(in, line)) {
    for (char& ch : line) {
      if (ch == ',') ch = '\t';
    }
    tsv += std::to_string(0.01 * i++) + "\t" + line + "\n";
  }
  testing::WriteText(dir / "rec.tsv", tsv);
  const auto json = dir / "tsv.json";
  const auto run = testing::RunMagcal("calibrate '" + (dir / "rec.tsv").string() +
                                      "' --columns 2,3,4 --units uT --field 48.5 -q --json '" +
                                      json.string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(testing::ReadText(json));
  EXPECT_EQ(j.at("units"), "uT");
  EXPECT_NEAR(j.at("calibration").at("offset")[1].get<double>(), -21.284, 1e-6);
  const auto missing = testing::RunMagcal("calibrate '" + (dir / "rec.tsv").string() + "'");
  EXPECT_EQ(missing.status, 1);
  EXPECT_THAT(missing.err, HasSubstr("--no-header"));
  const auto delim = testing::RunMagcal("calibrate '" + csv.string() + "' --delimiter pipe");
  EXPECT_EQ(delim.status, 2);
  EXPECT_THAT(delim.err, HasSubstr("--delimiter"));
}

TEST(CliProgress, ShowsOnlyWhenEnabledAndClearsItsLine) {
  std::ostringstream shown;
  {
    cli::Progress p("simulate: rows", true, shown, 0.0);
    p.Update(250, 1000);
    p.Update(500, 1000);  // within 0.2 s of the first: not redrawn
  }
  EXPECT_THAT(shown.str(), HasSubstr("\rsimulate: rows: 25% (250 of 1000)"));
  EXPECT_THAT(shown.str(), Not(HasSubstr("50%")));
  EXPECT_EQ(shown.str().back(), '\r');  // cleared at the end
  std::ostringstream hidden;
  {
    cli::Progress p("x", false, hidden, 0.0);
    p.Update(1, 2);
  }
  EXPECT_EQ(hidden.str(), "");
  std::ostringstream early;
  {
    cli::Progress p("x", true, early, 60.0);  // not before a minute
    p.Update(1, 2);
  }
  EXPECT_EQ(early.str(), "");
  // Standard error is not a terminal here: the program prints no progress.
  const auto dir = testing::ScratchDir();
  const auto run = testing::RunMagcal("simulate --free 200000 -o '" + (dir / "s.csv").string() + "'");
  ASSERT_EQ(run.status, 0);
  EXPECT_EQ(run.err.find('\r'), std::string::npos);
}

}  // namespace
}  // namespace magcal
