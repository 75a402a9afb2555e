// `magcal batch`: a folder of good files with a bad one and one that
// determines no calibration among them; and `--timings` of calibrate and
// report.
#include <cmath>
#include <filesystem>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_util.h"

namespace magcal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string Quoted(const fs::path& p) { return "'" + p.string() + "'"; }

// `magcal simulate ARGS -o PATH`.
void Simulate(const std::string& args, const fs::path& path) {
  const auto run = testing::RunMagcal("simulate " + args + " -q -o " + Quoted(path));
  ASSERT_EQ(run.status, 0) << run.err;
}

// The folder of the batch test: three good files (two turntable designs,
// one free rotation, of a non-diagonal sensor), a file that is not a
// recording and a turntable file with one sweep only, which determines no
// calibration; and a file the folder's listing skips (not *.csv).
fs::path WriteBatchFolder(const fs::path& dir) {
  const fs::path in = dir / "in";
  fs::create_directories(in);
  const std::string sensor =
      "--matrix 1.0731,0.0213,-0.0147,0.0089,0.9418,0.0311,-0.0262,0.0175,1.1123 "
      "--offset 3.719,-1.284,0.4517 --noise 0.003 ";
  Simulate(sensor + "--step-deg 10 --samples-per-step 20 --seed 11", in / "a_turntable.csv");
  Simulate(sensor + "--step-deg 15 --samples-per-step 30 --seed 12", in / "c_turntable.csv");
  Simulate(sensor + "--free 1000 --seed 13", in / "d_free.csv");
  Simulate(sensor + "--sweeps x --step-deg 10 --samples-per-step 20 --seed 14",
           in / "b_one_sweep.csv");
  testing::WriteText(in / "e_bad.csv", "bx,by,bz\n1.5,2.5,3.5\n1.5,oops,3.5\n");
  testing::WriteText(in / "notes.txt", "not an input\n");
  return in;
}

// The summary.csv rows (a naive split: the test's messages hold no comma
// inside quotes that matters for the columns read here, the first three).
std::vector<std::vector<std::string>> CsvRows(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> row;
    std::istringstream f(line);
    std::string cell;
    while (std::getline(f, cell, ',')) row.push_back(cell);
    rows.push_back(row);
  }
  return rows;
}

TEST(CliBatch, FolderWithBadAndUndeterminedFiles) {
  const fs::path dir = testing::ScratchDir();
  const fs::path in = WriteBatchFolder(dir);
  const fs::path out = dir / "out";
  const auto run = testing::RunMagcal("batch " + Quoted(in) + " -o " + Quoted(out) +
                                      " --threads 2");
  // A bad file among them: exit status 1, the others calibrated all the same.
  EXPECT_EQ(run.status, 1) << run.err;
  EXPECT_THAT(run.err, HasSubstr("e_bad.csv: input_error"));
  EXPECT_THAT(run.err, HasSubstr("b_one_sweep.csv: no_calibration"));
  EXPECT_THAT(run.err, HasSubstr("5 files: 3 ok, 1 no_calibration, 1 input_error"));

  // Each JSON as `calibrate --json` writes it: the same calibration.
  for (const char* stem : {"a_turntable", "c_turntable", "d_free", "b_one_sweep"}) {
    SCOPED_TRACE(stem);
    const fs::path ref = dir / (std::string(stem) + "_ref.json");
    const auto single = testing::RunMagcal("calibrate " + Quoted(in / (std::string(stem) + ".csv")) +
                                           " -q --json " + Quoted(ref));
    ASSERT_EQ(single.status, std::string(stem) == "b_one_sweep" ? 3 : 0) << single.err;
    const nlohmann::json a = nlohmann::json::parse(testing::ReadText(out / (std::string(stem) + ".json")));
    const nlohmann::json b = nlohmann::json::parse(testing::ReadText(ref));
    if (b["calibration"].is_null()) {
      EXPECT_TRUE(a["calibration"].is_null());
      EXPECT_EQ(a["no_calibration_reason"], b["no_calibration_reason"]);
      continue;
    }
    ASSERT_FALSE(a["calibration"].is_null());
    EXPECT_EQ(a["calibration"]["method"], b["calibration"]["method"]);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(a["calibration"]["offset"][i].get<double>(),
                  b["calibration"]["offset"][i].get<double>(), 1e-12);
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(a["calibration"]["matrix"][i][k].get<double>(),
                    b["calibration"]["matrix"][i][k].get<double>(), 1e-12);
      }
    }
  }
  EXPECT_FALSE(fs::exists(out / "e_bad.json"));
  EXPECT_FALSE(fs::exists(out / "notes.json"));

  // The summary: the failures first (bad input, then no calibration), then
  // the good files in name order.
  const auto rows = CsvRows(testing::ReadText(out / "summary.csv"));
  ASSERT_EQ(rows.size(), 6u);
  EXPECT_THAT(rows[0], ::testing::ElementsAreArray(
                           {"file", "method", "status", "offset_x", "offset_y", "offset_z",
                            "sensitivity_x", "sensitivity_y", "sensitivity_z",
                            "nonorth_xy_deg", "nonorth_xz_deg", "nonorth_yz_deg",
                            "residual_rms", "warnings", "message"}));
  const std::vector<std::pair<std::string, std::string>> order = {
      {"e_bad.csv", "input_error"},
      {"b_one_sweep.csv", "no_calibration"},
      {"a_turntable.csv", "ok"},
      {"c_turntable.csv", "ok"},
      {"d_free.csv", "ok"}};
  for (std::size_t i = 0; i < order.size(); ++i) {
    ASSERT_GE(rows[i + 1].size(), 3u);
    EXPECT_EQ(fs::path(rows[i + 1][0]).filename().string(), order[i].first);
    EXPECT_EQ(rows[i + 1][2], order[i].second) << order[i].first;
  }
  // The bad file's row names the line and column that are wrong; an ok row has the
  // offset of its JSON.
  EXPECT_THAT(testing::ReadText(out / "summary.csv"), HasSubstr("e_bad.csv:3:5: expected a number"));
  const nlohmann::json d = nlohmann::json::parse(testing::ReadText(out / "d_free.json"));
  EXPECT_NEAR(std::stod(rows[5][3]), d["calibration"]["offset"][0].get<double>(), 1e-12);
  const std::string md = testing::ReadText(out / "summary.md");
  EXPECT_THAT(md, HasSubstr("| file | method | status |"));
  EXPECT_LT(md.find("e_bad.csv"), md.find("b_one_sweep.csv"));
  EXPECT_LT(md.find("b_one_sweep.csv"), md.find("a_turntable.csv"));
}

TEST(CliBatch, ExitStatusSaysWhetherAllSucceeded) {
  const fs::path dir = testing::ScratchDir();
  const fs::path in = WriteBatchFolder(dir);
  // The good files only (given as files): 0.
  const auto good = testing::RunMagcal("batch " + Quoted(in / "a_turntable.csv") + " " +
                                       Quoted(in / "d_free.csv") + " -o " + Quoted(dir / "o1"));
  EXPECT_EQ(good.status, 0) << good.err;
  EXPECT_TRUE(fs::exists(dir / "o1" / "a_turntable.json"));
  EXPECT_TRUE(fs::exists(dir / "o1" / "d_free.json"));
  // One without a calibration and no bad input: 3.
  const auto none = testing::RunMagcal("batch " + Quoted(in / "a_turntable.csv") + " " +
                                       Quoted(in / "b_one_sweep.csv") + " -o " +
                                       Quoted(dir / "o2") + " --threads 1");
  EXPECT_EQ(none.status, 3) << none.err;
  // A missing file is bad input and the others still run: 1. A JSON of an
  // earlier run under its name goes.
  fs::create_directories(dir / "o3");
  testing::WriteText(dir / "o3" / "missing.json", "{}\n");
  const auto missing = testing::RunMagcal("batch " + Quoted(in / "missing.csv") + " " +
                                          Quoted(in / "d_free.csv") + " -o " + Quoted(dir / "o3"));
  EXPECT_EQ(missing.status, 1) << missing.err;
  EXPECT_TRUE(fs::exists(dir / "o3" / "d_free.json"));
  EXPECT_FALSE(fs::exists(dir / "o3" / "missing.json"));
  // Two files of one stem would write one JSON: a usage error before any.
  fs::create_directories(dir / "other");
  fs::copy_file(in / "d_free.csv", dir / "other" / "d_free.csv");
  const auto clash = testing::RunMagcal("batch " + Quoted(in / "d_free.csv") + " " +
                                        Quoted(dir / "other" / "d_free.csv") + " -o " +
                                        Quoted(dir / "o4"));
  EXPECT_EQ(clash.status, 2) << clash.err;
  EXPECT_THAT(clash.err, HasSubstr("d_free.json"));
}

// The "timings: STAGE N ms" lines of --timings, in order, and the last
// line's stages sum and total.
struct Timings {
  std::vector<std::pair<std::string, double>> stages;
  double stages_ms = NAN;
  double total_ms = NAN;
};
Timings ParseTimings(const std::string& err) {
  Timings t;
  const std::regex stage(R"(^timings: (\w+) ([0-9.]+) ms$)");
  const std::regex last(R"(^timings: stages ([0-9.]+) ms, total ([0-9.]+) ms$)");
  std::istringstream in(err);
  std::string line;
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_match(line, m, last)) {
      t.stages_ms = std::stod(m[1]);
      t.total_ms = std::stod(m[2]);
    } else if (std::regex_match(line, m, stage)) {
      t.stages.emplace_back(m[1], std::stod(m[2]));
    }
  }
  return t;
}

std::vector<std::string> Names(const Timings& t) {
  std::vector<std::string> names;
  for (const auto& s : t.stages) names.push_back(s.first);
  return names;
}

TEST(CliTimings, CalibrateListsEachStageWithinTheTotal) {
  const fs::path dir = testing::ScratchDir();
  const fs::path in = WriteBatchFolder(dir);
  const auto free = testing::RunMagcal("calibrate " + Quoted(in / "d_free.csv") +
                                       " --method all --timings --json " +
                                       Quoted(dir / "free.json"));
  ASSERT_EQ(free.status, 0) << free.err;
  const Timings f = ParseTimings(free.err);
  // Free rotation: no closed form, the known-angle fit not run on it.
  EXPECT_THAT(Names(f), ::testing::ElementsAre("read", "ellipsoid_fit", "norm_fit", "diagnostics",
                                               "free_rotation_checks", "json", "text", "write"))
      << free.err;
  double sum = 0.0;
  for (const auto& s : f.stages) sum += s.second;
  // Each printed to 0.001 ms: the sum of the rounded values within half a
  // unit per stage of the printed sum.
  EXPECT_NEAR(sum, f.stages_ms, 0.0005 * f.stages.size() + 0.0005);
  EXPECT_LE(f.stages_ms, f.total_ms);

  const auto table = testing::RunMagcal("calibrate " + Quoted(in / "a_turntable.csv") +
                                        " --method turntable -q --timings");
  ASSERT_EQ(table.status, 0) << table.err;
  const Timings t = ParseTimings(table.err);
  // -q: no text report rendered.
  EXPECT_THAT(Names(t), ::testing::ElementsAre("read", "closed_forms", "norm_fit",
                                               "known_angle_fit", "diagnostics", "json", "write"))
      << table.err;
  EXPECT_LE(t.stages_ms, t.total_ms);
}

TEST(CliTimings, ReportListsTheReportStage) {
  const fs::path dir = testing::ScratchDir();
  const fs::path in = WriteBatchFolder(dir);
  const auto run = testing::RunMagcal("report " + Quoted(in / "d_free.csv") + " -o " +
                                      Quoted(dir / "rep") + " -q --timings --gnuplot /nonexistent");
  ASSERT_EQ(run.status, 0) << run.err;
  const Timings t = ParseTimings(run.err);
  EXPECT_THAT(Names(t), ::testing::ElementsAre("read", "norm_fit", "diagnostics",
                                               "free_rotation_checks", "json", "report", "write"))
      << run.err;
  EXPECT_LE(t.stages_ms, t.total_ms);
}

}  // namespace
}  // namespace magcal
