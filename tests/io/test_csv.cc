// The CSV reader: the layouts it accepts, its errors (file, line, column,
// what was expected) and the program's exit status on bad input.
#include "magcal/csv.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "magcal/error.h"
#include "test_util.h"

namespace magcal {
namespace {

using ::testing::HasSubstr;
using testing::EigenNear;

Dataset Parse(const std::string& text, const ReadOptions& options = {}) {
  std::istringstream in(text);
  return ReadCsv(in, "data.csv", options);
}

// Parses `text` expecting an InputError; returns it.
InputError ParseError(const std::string& text, const ReadOptions& options = {}) {
  try {
    Parse(text, options);
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no InputError for:\n" << text;
  return InputError("", 0, 0, "");
}

TEST(Csv, TurntableColumnsInAnyOrderWithExtrasCommentsAndCrlf) {
  const std::string text =
      "# recorded on the turntable\r\n"
      "t_s, bz ,angle_deg,bx,sweep,by,temp_c\r\n"
      "\r\n"
      "0.0, 3.0, 0, 1.0, x, 2.0, 21.5\r\n"
      "0.1, 5.0, 0, 3.0, x, 4.0, 21.5\r\n"
      "# a comment between rows\n"
      "0.2, 7.5, 1, 1.5, x, -2.5, 21.6\n"
      "0.3, 7.5, 2, 1.5, x, -2.5, 21.6\n"
      "0.4, +1e1, 0, 1.5, Y, -2.5, 21.6";  // no final newline
  ReadOptions o;
  o.min_angles_per_sweep = 1;
  const Dataset d = Parse(text, o);
  EXPECT_EQ(d.kind, DataKind::kTurntable);
  ASSERT_EQ(d.steps.size(), 4u);
  const Step& s0 = d.steps[0];
  EXPECT_EQ(s0.sweep, Sweep::kX);
  EXPECT_EQ(s0.angle_deg, 0.0);
  EXPECT_EQ(s0.count, 2);
  EXPECT_EQ(s0.first_line, 4u);
  EXPECT_TRUE(EigenNear(s0.mean, Eigen::Vector3d(2.0, 3.0, 4.0), 1e-15));
  // Sample standard deviation of {1, 3} is sqrt(2).
  EXPECT_TRUE(EigenNear(s0.stddev, Eigen::Vector3d::Constant(std::sqrt(2.0)), 1e-15));
  EXPECT_EQ(d.steps[3].sweep, Sweep::kY);
  EXPECT_EQ(d.steps[3].mean(2), 10.0);
  EXPECT_TRUE(d.samples.empty());  // not kept unless asked
  EXPECT_EQ(d.SampleCount(), 5u);
}

TEST(Csv, KeepsSamplesWhenAsked) {
  ReadOptions o;
  o.keep_samples = true;
  const Dataset d = Parse("sweep,angle_deg,bx,by,bz\nz,0,1,2,3\nz,1,1,2,3\nz,2,1,2,4\n", o);
  ASSERT_EQ(d.samples.size(), 3u);
  EXPECT_EQ(d.samples[2].b(2), 4.0);
  EXPECT_EQ(d.samples[2].angle_deg, 2.0);
}

TEST(Csv, FreeRotationWithRenamedColumnsPreambleAndSkippedRows) {
  ReadOptions o;
  o.field_columns = {"mx", "my", "mz"};
  o.skip_lines = 2;
  o.skip_rows = 1;
  const Dataset d = Parse("Fs,50.00\nInitialization time,60\nmx,my,mz\n9,9,9\n"
                          "6202,682,4812\n6177,-682,4827\n", o);
  EXPECT_EQ(d.kind, DataKind::kFreeRotation);
  ASSERT_EQ(d.samples.size(), 2u);
  EXPECT_TRUE(EigenNear(d.samples[1].b, Eigen::Vector3d(6177, -682, 4827), 0));
}

TEST(Csv, ByteOrderMarkIsAccepted) {
  const Dataset d = Parse("\xEF\xBB\xBF" "bx,by,bz\n1,2,3\n");
  ASSERT_EQ(d.samples.size(), 1u);
}

TEST(Csv, RoundTripsSamplesExactly) {
  std::vector<Sample> samples = {{Sweep::kY, 12.5, {0.1, -1.0 / 3.0, 48.123456789012345}},
                                 {Sweep::kY, 13.5, {1e-7, 2e5, -3.25}}};
  std::ostringstream out;
  WriteSamplesCsv(out, samples);
  ReadOptions o;
  o.keep_samples = true;
  o.min_angles_per_sweep = 2;
  const Dataset d = Parse(out.str(), o);
  ASSERT_EQ(d.samples.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(d.samples[i].b, samples[i].b);
    EXPECT_EQ(d.samples[i].angle_deg, samples[i].angle_deg);
  }
}

// The bad-input cases of the foundation issue, item 5: each names the file,
// the line (and column where it helps) and what was expected.
TEST(CsvErrors, EmptyFile) {
  const InputError e = ParseError("");
  EXPECT_THAT(e.what(), HasSubstr("data.csv"));
  EXPECT_THAT(e.message(), HasSubstr("empty file"));
}

TEST(CsvErrors, MissingHeader) {
  const InputError e = ParseError("# only a comment\n\n");
  EXPECT_THAT(e.message(), HasSubstr("no header"));
}

TEST(CsvErrors, HeaderWithoutAFieldColumn) {
  const InputError e = ParseError("sweep,angle_deg,bx,bz\nx,0,1,2\n");
  EXPECT_EQ(e.line(), 1u);
  EXPECT_THAT(e.message(), HasSubstr("no column 'by'"));
}

TEST(CsvErrors, AngleWithoutSweep) {
  const InputError e = ParseError("angle_deg,bx,by,bz\n0,1,2,3\n");
  EXPECT_THAT(e.message(), HasSubstr("no 'sweep'"));
}

TEST(CsvErrors, DataRowsAsHeaderAreAMissingHeader) {
  const InputError e = ParseError("1.0,2.0,3.0\n4,5,6\n");
  EXPECT_EQ(e.line(), 1u);
  EXPECT_THAT(e.message(), HasSubstr("no column 'bx'"));
}

TEST(CsvErrors, NonNumericValueNamesLineAndColumn) {
  const InputError e = ParseError("bx,by,bz\n1,2,3\n1, 2x ,3\n");
  EXPECT_EQ(e.line(), 3u);
  EXPECT_EQ(e.column(), 4u);
  EXPECT_THAT(e.message(), HasSubstr("expected a number in column 'by'"));
  EXPECT_THAT(e.what(), HasSubstr("data.csv:3:4:"));
}

TEST(CsvErrors, NonFiniteValue) {
  for (const char* bad : {"nan", "inf", "-inf", "NaN", "infinity"}) {
    const InputError e = ParseError(std::string("bx,by,bz\n1,2,") + bad + "\n");
    EXPECT_EQ(e.line(), 2u) << bad;
    EXPECT_THAT(e.message(), HasSubstr("finite number in column 'bz'")) << bad;
  }
}

TEST(CsvErrors, EmptyField) {
  const InputError e = ParseError("bx,by,bz\n1,,3\n");
  EXPECT_THAT(e.message(), HasSubstr("empty field"));
}

TEST(CsvErrors, UnknownSweepLabel) {
  const InputError e = ParseError("sweep,angle_deg,bx,by,bz\nx,0,1,2,3\nw,1,1,2,3\n");
  EXPECT_EQ(e.line(), 3u);
  EXPECT_EQ(e.column(), 1u);
  EXPECT_THAT(e.message(), HasSubstr("unknown sweep label 'w': expected x, y or z"));
}

TEST(CsvErrors, RowWithTooFewFields) {
  const InputError e = ParseError("bx,by,bz\n1,2,3\n1,2\n");
  EXPECT_EQ(e.line(), 3u);
  EXPECT_THAT(e.message(), HasSubstr("row has 2 fields, expected 3"));
}

TEST(CsvErrors, RowWithTooManyFields) {
  const InputError e = ParseError("bx,by,bz\n1,2,3,4\n");
  EXPECT_THAT(e.message(), HasSubstr("row has 4 fields, expected 3"));
}

TEST(CsvErrors, HeaderButNoRows) {
  const InputError e = ParseError("# c\nbx,by,bz\n\n");
  EXPECT_EQ(e.line(), 2u);
  EXPECT_THAT(e.message(), HasSubstr("no data rows"));
}

TEST(CsvErrors, SweepWithFewerThanThreeAngles) {
  const InputError e = ParseError(
      "sweep,angle_deg,bx,by,bz\nx,0,1,2,3\nx,1,1,2,3\nx,2,1,2,3\n"
      "y,0,1,2,3\ny,0,1,2,3\ny,5,1,2,3\n");
  EXPECT_EQ(e.line(), 5u);
  EXPECT_THAT(e.message(), HasSubstr("sweep y has 2 distinct angles: expected at least 3"));
}

TEST(CsvErrors, DuplicatedColumn) {
  const InputError e = ParseError("bx,by,bz,bx\n1,2,3,4\n");
  EXPECT_THAT(e.message(), HasSubstr("column 'bx' appears twice"));
}

TEST(CsvErrors, MissingFile) {
  try {
    ReadCsv("no/such/file.csv");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no/such/file.csv"));
    EXPECT_THAT(e.message(), HasSubstr("cannot open"));
  }
}

// The same through the program: exit status 1, the message on stderr, and
// no output file (nor a temporary one) left behind.
struct CliCase {
  const char* name;
  const char* text;
  const char* expected;
};

class CliBadInput : public ::testing::TestWithParam<CliCase> {};

TEST_P(CliBadInput, ExitsOneNamesFileAndLineAndWritesNothing) {
  const CliCase& c = GetParam();
  const auto dir = testing::ScratchDir();
  const auto input = dir / "in.csv";
  const auto output = dir / "out.json";
  testing::WriteText(input, c.text);
  const auto run = testing::RunMagcal("calibrate '" + input.string() + "' --json '" +
                                      output.string() + "'");
  EXPECT_EQ(run.status, 1) << run.err;
  EXPECT_THAT(run.err, HasSubstr(input.string()));
  EXPECT_THAT(run.err, HasSubstr(c.expected));
  EXPECT_TRUE(run.out.empty()) << run.out;
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1u) << "only the input may remain";
}

INSTANTIATE_TEST_SUITE_P(
    Cases, CliBadInput,
    ::testing::Values(
        CliCase{"empty", "", "empty file"},
        CliCase{"no_header", "# nothing\n", "no header"},
        CliCase{"missing_column", "sweep,angle_deg,bx,by\nx,0,1,2\n", ":1: header has no column 'bz'"},
        CliCase{"non_numeric", "bx,by,bz\n1,2,3\n1,abc,3\n", ":3:3: expected a number"},
        CliCase{"non_finite", "bx,by,bz\n1,2,nan\n", ":2:5: expected a finite number"},
        CliCase{"unknown_sweep", "sweep,angle_deg,bx,by,bz\nq,0,1,2,3\n", ":2:1: unknown sweep label"},
        CliCase{"too_few_fields", "bx,by,bz\n1,2\n", ":2:4: row has 2 fields"},
        CliCase{"time_back", "t_s,bx,by,bz\n0.1,1,2,3\n0.05,1,2,3\n",
                ":3:1: time 0.05 s in column 't_s' goes back from the time of "
                "line 2, 0.1 s: expected times that increase"}),
    [](const ::testing::TestParamInfo<CliCase>& info) { return info.param.name; });

// The InputError of reading `path`, which says why the file cannot be read:
// "cannot open file for reading: " and the system's words `why`.
void ExpectUnreadable(const std::string& path, const char* why) {
  try {
    ReadCsv(path);
    ADD_FAILURE() << "no InputError for " << path;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_THAT(e.message(), HasSubstr("cannot open file for reading: "));
    EXPECT_THAT(e.message(), HasSubstr(why));
  }
}

// A file that cannot be read says why, with the system's words (issue 13,
// item 9).
TEST(CsvErrors, DirectoryOrMissingFileSaysWhy) {
  const auto dir = testing::ScratchDir();
  ExpectUnreadable(dir.string(), std::strerror(EISDIR));  // "Is a directory"
  ExpectUnreadable((dir / "missing.csv").string(),
                   std::strerror(ENOENT));  // "No such file or directory"
}

TEST(CsvErrors, FileWithoutReadPermissionSaysWhy) {
  const auto dir = testing::ScratchDir();
  const auto locked = dir / "locked.csv";
  testing::WriteText(locked, "bx,by,bz\n1,2,3\n");
  std::filesystem::permissions(locked, std::filesystem::perms::none);
  if (std::ifstream(locked).good()) {
    GTEST_SKIP() << "the superuser reads files without read permission";
  }
  ExpectUnreadable(locked.string(), std::strerror(EACCES));  // "Permission denied"
}

TEST(Cli, DirectoryAsInputExitsOneAndSaysWhy) {
  const auto dir = testing::ScratchDir();
  const auto run = testing::RunMagcal("calibrate '" + dir.string() + "'");
  EXPECT_EQ(run.status, 1);
  EXPECT_THAT(run.err, HasSubstr(dir.string() +
                                 ": cannot open file for reading: " +
                                 std::strerror(EISDIR)));
  EXPECT_TRUE(run.out.empty()) << run.out;
}

TEST(Cli, MissingFileExitsOne) {
  const auto run = testing::RunMagcal("calibrate does-not-exist.csv");
  EXPECT_EQ(run.status, 1);
  EXPECT_THAT(run.err, HasSubstr("does-not-exist.csv: cannot open"));
}

TEST(Cli, UsageErrorsExitTwo) {
  EXPECT_EQ(testing::RunMagcal("").status, 2);
  EXPECT_EQ(testing::RunMagcal("calibrate").status, 2);
  EXPECT_EQ(testing::RunMagcal("calibrate a.csv --no-such-option").status, 2);
  EXPECT_EQ(testing::RunMagcal("frobnicate").status, 2);
  EXPECT_EQ(testing::RunMagcal("calibrate a.csv --columns a,b").status, 2);
}

TEST(Cli, HelpExitsZero) {
  const auto run = testing::RunMagcal("calibrate --help");
  EXPECT_EQ(run.status, 0);
  EXPECT_THAT(run.out, HasSubstr("--json"));
  EXPECT_EQ(testing::RunMagcal("simulate --help").status, 0);
}

}  // namespace
}  // namespace magcal
