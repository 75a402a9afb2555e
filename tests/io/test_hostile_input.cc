// Hostile input (issue 8): values at the ends of the double range, byte-order
// marks, duplicated and reordered columns, binary garbage, files cut short,
// degenerate sweeps and a 10^6-row file, through the library (ReadCsv,
// ComputeClosedForm) and through the built program: unreadable input exits
// with status 1, a message naming file and line, and no output file left;
// readable data without a calibration exit 3 with calibration null and the
// reason in the JSON. The ordinary malformed cases
// (missing header or column, non-numeric field, ...) are in test_csv.cc.
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cli/calibrate.h"
#include "magcal/closed_form.h"
#include "magcal/csv.h"
#include "magcal/error.h"
#include "magcal/fit.h"
#include "magcal/simulator.h"
#include "test_util.h"

namespace magcal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::EigenNear;

Dataset Read(const std::string& text, const ReadOptions& options = {}) {
  std::istringstream in(text);
  return ReadCsv(in, "hostile.csv", options);
}

// The InputError of reading `text`; fails the test if there is none.
InputError ReadError(const std::string& text, const ReadOptions& options = {}) {
  try {
    Read(text, options);
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no InputError for:\n" << text.substr(0, 200);
  return InputError("", 0, 0, "");
}

// The CSV text of the simulated turntable samples for `options`.
std::string TurntableCsv(const SimulatorOptions& options) {
  SimulatorOptions o = options;
  o.keep_samples = true;
  std::ostringstream out;
  WriteSamplesCsv(out, SimulateTurntable(o).samples);
  return out.str();
}

// A diagonal noise-free sensor (the closed form's model, so that it is
// exact), scaled by `scale`; 36 steps of 10 deg per sweep, one sample each.
SimulatorOptions DiagonalSensor(double scale = 1.0) {
  SimulatorOptions o;
  o.sensor.w = Eigen::Vector3d(1.0731, 0.9418, 1.1123).asDiagonal();
  o.sensor.w *= scale;
  o.sensor.offset = Eigen::Vector3d(3.719, -1.284, 0.4517) * scale;
  o.step_deg = 10.0;
  o.samples_per_step = 1;
  return o;
}

// ---------------------------------------------------------------------------
// The ends of the double range.

TEST(HostileValues, LargestFiniteValuesAreReadExactly) {
  const Dataset d = Read(
      "bx,by,bz\n1e308,-1.7976931348623157e308,1.7976931348623157E+308\n");
  ASSERT_EQ(d.samples.size(), 1u);
  EXPECT_EQ(d.samples[0].b(0), 1e308);
  EXPECT_EQ(d.samples[0].b(1), -std::numeric_limits<double>::max());
  EXPECT_EQ(d.samples[0].b(2), std::numeric_limits<double>::max());
}

TEST(HostileValues, ValuesBeyondTheLargestDoubleAreErrors) {
  const InputError e = ReadError("bx,by,bz\n1,2,3\n1,1.8e308,3\n");
  EXPECT_EQ(e.line(), 3u);
  EXPECT_EQ(e.column(), 3u);
  EXPECT_THAT(e.message(), HasSubstr("too large"));
  EXPECT_THAT(e.message(), HasSubstr("'by'"));
  EXPECT_EQ(ReadError("bx,by,bz\n-1e99999,2,3\n").line(), 2u);
}

// Deliberate: a subnormal value is a finite double and reads as the nearest
// one (as strtod would); only a value that rounds to zero is an error.
TEST(HostileValues, SubnormalValuesReadAsTheNearestDouble) {
  const Dataset d = Read("bx,by,bz\n1e-310,-4.9e-324,2.2250738585072014e-308\n");
  ASSERT_EQ(d.samples.size(), 1u);
  EXPECT_EQ(d.samples[0].b(0), 1e-310);
  EXPECT_EQ(d.samples[0].b(1), -std::numeric_limits<double>::denorm_min());
  EXPECT_EQ(d.samples[0].b(2), std::numeric_limits<double>::min());
  EXPECT_TRUE(std::fpclassify(d.samples[0].b(0)) == FP_SUBNORMAL);
  const InputError e = ReadError("bx,by,bz\n1,2,1e-400\n");
  EXPECT_EQ(e.line(), 2u);
  EXPECT_EQ(e.column(), 5u);
  EXPECT_THAT(e.message(), HasSubstr("too small"));
}

// Samples that differ by about 2e308 within one step: the step is averaged
// divided by a power of two, so its mean (0) and spread (sqrt(2) 1e308) are
// exact; at 1.7e308 the spread itself (2.4e308) is beyond the doubles, and
// the reader says so at the step's first line.
TEST(HostileValues, OverflowWhileAveragingAStepIsAnError) {
  auto table = [](const char* value) {
    std::string csv = "sweep,angle_deg,bx,by,bz\n";
    for (const char* k : {"x", "y", "z"}) {
      for (int a = 0; a < 360; a += 90) {
        csv += std::string(k) + "," + std::to_string(a) + "," + value + ",2,3\n";
        csv += std::string(k) + "," + std::to_string(a) + ",-" + value + ",2,3\n";
      }
    }
    return csv;
  };
  const Dataset d = Read(table("1e308"));
  ASSERT_EQ(d.steps.size(), 12u);
  EXPECT_EQ(d.steps[0].mean(0), 0.0);
  EXPECT_NEAR(d.steps[0].stddev(0) / 1e308, std::sqrt(2.0), 1e-15);
  const InputError e = ReadError(table("1.7e308"));
  EXPECT_EQ(e.line(), 2u);
  EXPECT_THAT(e.message(), HasSubstr("overflows double"));
}

// Values near 1e301 (a sensor scaled by 1e300) and offsets of 8e307 with
// amplitudes of 1.6e307 (readings up to 9.7e307): the closed form scales
// before it squares, so it stays exact. Offsets of 1.5e308 overflow the sum
// of eq 8 (two sweeps): a failure that says so, never inf or NaN constants.
TEST(HostileValues, ClosedFormIsExactNear1e308OrSaysItOverflows) {
  for (ClosedFormMethod method :
       {ClosedFormMethod::kLiteral, ClosedFormMethod::kSineFit}) {
    SCOPED_TRACE(ToString(method));
    const SimulatorOptions o = DiagonalSensor(1e300);
    const Dataset d = Read(TurntableCsv(o));
    const ClosedFormResult r = ComputeClosedForm(d, method);
    ASSERT_TRUE(r.IsSolutionUsable()) << r.message;
    EXPECT_TRUE(EigenNear(r.calibration.offset / 1e300,
                          o.sensor.offset / 1e300, 1e-9));
    const Eigen::Vector3d s = o.sensor.w.diagonal();
    EXPECT_TRUE(EigenNear(r.multiplicative, s.cwiseInverse() * s.minCoeff(),
                          1e-9));
  }
  // Before the scaling the literal RMS overflowed to inf (m = NaN, printed
  // without a word) and the sine fit's Householder products did too.
  SimulatorOptions o = DiagonalSensor(3e305);
  o.sensor.offset = Eigen::Vector3d(8e307, -8e307, 7.9e307);
  const Dataset d = Read(TurntableCsv(o));
  for (ClosedFormMethod method :
       {ClosedFormMethod::kLiteral, ClosedFormMethod::kSineFit}) {
    SCOPED_TRACE(ToString(method));
    const ClosedFormResult r = ComputeClosedForm(d, method);
    ASSERT_TRUE(r.IsSolutionUsable()) << r.message;
    EXPECT_TRUE(EigenNear(Eigen::Vector3d(r.calibration.offset / 1e307),
                          Eigen::Vector3d(o.sensor.offset / 1e307), 1e-9));
    const Eigen::Vector3d s = o.sensor.w.diagonal();
    EXPECT_TRUE(EigenNear(r.multiplicative, s.cwiseInverse() * s.minCoeff(),
                          1e-9));
  }
  // Offsets of 1.5e308: eqs 8-9 average halves, so the sum of two such
  // offsets no longer overflows and the constants are exact there too.
  o.sensor.offset = Eigen::Vector3d(1.5e308, -1.5e308, 1.4e308);
  const Dataset over = Read(TurntableCsv(o));
  for (ClosedFormMethod method :
       {ClosedFormMethod::kLiteral, ClosedFormMethod::kSineFit}) {
    SCOPED_TRACE(ToString(method));
    const ClosedFormResult r = ComputeClosedForm(over, method);
    ASSERT_TRUE(r.IsSolutionUsable()) << r.message;
    EXPECT_TRUE(EigenNear(Eigen::Vector3d(r.calibration.offset / 1e308),
                          Eigen::Vector3d(o.sensor.offset / 1e308), 1e-9));
  }
}

// A whole recording at the 1e-310 scale: the readings parse, the closed form
// refuses amplitudes whose subnormal representation has lost precision.
TEST(HostileValues, SubnormalAmplitudesAreAFailureNotANumber) {
  const Dataset d = Read(TurntableCsv(DiagonalSensor(1e-312)));
  const ClosedFormResult r = ComputeClosedForm(d, ClosedFormMethod::kSineFit);
  EXPECT_FALSE(r.IsSolutionUsable());
  EXPECT_THAT(r.message, HasSubstr("subnormal"));
  // 1e-280 is normal: exact.
  const SimulatorOptions o = DiagonalSensor(1e-280);
  const ClosedFormResult n =
      ComputeClosedForm(Read(TurntableCsv(o)), ClosedFormMethod::kSineFit);
  ASSERT_TRUE(n.IsSolutionUsable()) << n.message;
  EXPECT_TRUE(EigenNear(Eigen::Vector3d(n.calibration.offset / 1e-280),
                        Eigen::Vector3d(o.sensor.offset / 1e-280), 1e-9));
}

// ---------------------------------------------------------------------------
// Encodings, columns, garbage.

TEST(HostileText, ByteOrderMarkAndCrlfReadLikePlainText) {
  const std::string plain = TurntableCsv(DiagonalSensor());
  std::string crlf;
  for (char c : plain) crlf += (c == '\n') ? std::string("\r\n") : std::string(1, c);
  const Dataset a = Read(plain);
  const Dataset b = Read("\xEF\xBB\xBF" + crlf);
  ASSERT_EQ(a.steps.size(), b.steps.size());
  for (std::size_t i = 0; i < a.steps.size(); ++i) {
    EXPECT_EQ(a.steps[i].mean, b.steps[i].mean);
    EXPECT_EQ(a.steps[i].angle_deg, b.steps[i].angle_deg);
  }
}

TEST(HostileText, ByteOrderMarkAfterTheFirstLineIsAnError) {
  const InputError e =
      ReadError("bx,by,bz\n1,2,3\n\xEF\xBB\xBF" "4,5,6\n");
  EXPECT_EQ(e.line(), 3u);
  EXPECT_EQ(e.column(), 1u);
}

TEST(HostileText, Utf16IsAnError) {
  const std::string utf16("\xFF\xFE" "b\0x\0,\0b\0y\0", 12);
  const InputError e = ReadError(utf16);
  EXPECT_EQ(e.line(), 1u);
  EXPECT_THAT(e.message(), HasSubstr("UTF-16"));
}

TEST(HostileColumns, ReorderedColumnsGiveTheSameData) {
  const Dataset a = Read(
      "sweep,angle_deg,bx,by,bz\nx,0,1.5,2.5,3.5\nx,90,1.25,2.75,3.125\n"
      "x,180,1.75,2.25,3.875\n",
      ReadOptions{});
  const Dataset b = Read(
      "t_s,bz,angle_deg,BY,temp_c,Sweep,bx\n0.1,3.5,0,2.5,20,x,1.5\n"
      "0.2,3.125,90,2.75,20,x,1.25\n0.3,3.875,180,2.25,21,X,1.75\n");
  ASSERT_EQ(a.steps.size(), 3u);
  ASSERT_EQ(b.steps.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(a.steps[i].mean, b.steps[i].mean);
    EXPECT_EQ(a.steps[i].angle_deg, b.steps[i].angle_deg);
    EXPECT_EQ(b.steps[i].sweep, Sweep::kX);
  }
}

TEST(HostileColumns, DuplicatedColumnsAreErrors) {
  for (const char* header :
       {"sweep,angle_deg,bx,by,bz,bx", "BX,by,bz,bx", "sweep,angle_deg,bx,by,bz,Sweep",
        "angle_deg,sweep,bx,by,bz,angle_deg"}) {
    SCOPED_TRACE(header);
    const InputError e = ReadError(std::string(header) + "\nx,0,1,2,3,4\n");
    EXPECT_EQ(e.line(), 1u);
    EXPECT_THAT(e.message(), HasSubstr("appears twice"));
  }
}

// Random bytes: an InputError, never a crash, a hang or another exception.
TEST(HostileText, BinaryGarbageIsAnInputError) {
  std::mt19937_64 rng(20261212);  // fixed seed, repeatable
  for (int trial = 0; trial < 200; ++trial) {
    std::string bytes(1 + rng() % 4000, '\0');
    for (char& c : bytes) c = static_cast<char>(rng() & 0xFF);
    EXPECT_THROW(Read(bytes), InputError) << "trial " << trial;
  }
}

TEST(HostileText, GarbageAfterAValidHeaderNamesItsLine) {
  const InputError e =
      ReadError(std::string("bx,by,bz\n1,2,3\n\x01\x02\x7f\x00\x03,4,5\n", 22));
  EXPECT_EQ(e.line(), 3u);
  EXPECT_THAT(e.message(), HasSubstr("binary"));
}

// A file with no line end at all reads at most kMaxCsvLineBytes at a time.
TEST(HostileText, OverlongLineIsAnError) {
  const std::string line(kMaxCsvLineBytes + 1, '7');
  const InputError e = ReadError("bx,by,bz\n" + line);
  EXPECT_EQ(e.line(), 2u);
  EXPECT_THAT(e.message(), HasSubstr("longer than"));
  // Exactly kMaxCsvLineBytes is still read (and then fails as a row).
  const std::string fits(kMaxCsvLineBytes, '7');
  const InputError f = ReadError("bx,by,bz\n" + fits + "\n");
  EXPECT_EQ(f.line(), 2u);
  EXPECT_THAT(f.message(), HasSubstr("field"));
}

// Lines are read in chunks of 4096 bytes: lines of any length up to the
// limit, across chunk ends, read whole (spaces around fields are trimmed).
TEST(HostileText, LongLinesAcrossChunkEndsReadWhole) {
  for (std::size_t pad : {4088u, 4089u, 4090u, 4091u, 4092u, 8185u, 100000u}) {
    SCOPED_TRACE(pad);
    const std::string row = "1.25," + std::string(pad, ' ') + "2.5,3.75";
    const std::string header = "bx,by," + std::string(pad, ' ') + "bz";
    for (const char* end : {"\n", "\r\n", ""}) {
      const Dataset d = Read(header + "\n" + row + "\n" + row + end);
      ASSERT_EQ(d.samples.size(), 2u);
      EXPECT_EQ(d.samples[1].b, Eigen::Vector3d(1.25, 2.5, 3.75));
    }
  }
}

// ---------------------------------------------------------------------------
// Files cut short.

TEST(HostileTruncation, CompleteLastRowWithoutLineEndIsRead) {
  const Dataset d = Read("bx,by,bz\n1,2,3\n4,5,6");
  ASSERT_EQ(d.samples.size(), 2u);
  EXPECT_EQ(d.samples[1].b, Eigen::Vector3d(4, 5, 6));
}

TEST(HostileTruncation, RowCutMidFieldOrMidRowIsAnErrorAtItsLine) {
  for (const char* tail : {"x,20,1.5,2.5,3.5e", "x,20,1.5,2.5,", "x,20,1.5,2",
                           "x,20,1.5,2.5,-", "x,2"}) {
    SCOPED_TRACE(tail);
    const InputError e = ReadError(
        "sweep,angle_deg,bx,by,bz\nx,0,1,2,3\nx,10,1,2,3\n" + std::string(tail));
    EXPECT_EQ(e.line(), 4u);
    EXPECT_THAT(e.message(), HasSubstr("truncated?"));
  }
  // The same error in the middle of a file does not claim truncation.
  const InputError e =
      ReadError("sweep,angle_deg,bx,by,bz\nx,0,1,2\nx,10,1,2,3\n");
  EXPECT_EQ(e.line(), 2u);
  EXPECT_THAT(e.message(), ::testing::Not(HasSubstr("truncated?")));
}

// ---------------------------------------------------------------------------
// Degenerate turntable data through the closed form.

Dataset HandMade(const std::vector<std::pair<Sweep, double>>& steps) {
  Dataset d;
  d.kind = DataKind::kTurntable;
  FieldModel field;
  std::size_t line = 2;
  for (const auto& [sweep, angle] : steps) {
    Step s;
    s.sweep = sweep;
    s.angle_deg = angle;
    s.mean = testing::NonDiagonalSensor().Reading(FieldInSensor(field, sweep, angle));
    s.count = 1;
    s.first_line = line++;
    d.steps.push_back(s);
  }
  return d;
}

TEST(HostileSweeps, SweepWithOneStepFails) {
  const Dataset one = HandMade({{Sweep::kX, 0}, {Sweep::kX, 120}, {Sweep::kX, 240},
                                {Sweep::kY, 0}, {Sweep::kY, 120}, {Sweep::kY, 240},
                                {Sweep::kZ, 31.5}});
  for (ClosedFormMethod method :
       {ClosedFormMethod::kLiteral, ClosedFormMethod::kSineFit}) {
    const ClosedFormResult r = ComputeClosedForm(one, method);
    EXPECT_FALSE(r.IsSolutionUsable());
    EXPECT_THAT(r.message, HasSubstr("sweep z has 1 steps;"));
  }
  // Through the reader with min_angles_per_sweep = 1 as well.
  ReadOptions lenient;
  lenient.min_angles_per_sweep = 1;
  const Dataset read = Read(
      "sweep,angle_deg,bx,by,bz\nx,0,1,2,3\nx,0,1,2,3\ny,0,4,5,6\ny,90,4,5,7\n"
      "y,180,4,5,8\nz,0,7,8,9\nz,90,7,8,10\nz,180,7,8,11\n",
      lenient);
  EXPECT_EQ(read.StepsOf(Sweep::kX).size(), 1u);
  EXPECT_THAT(ComputeClosedForm(read, ClosedFormMethod::kSineFit).message,
              HasSubstr("sweep x has 1 steps;"));
}

// Angles 0, 360 and 720 deg are one turntable position: the sine fit's
// columns 1, cos, sin are dependent. Before the check the fit returned
// amplitudes of 1e14 and a calibration without a word.
TEST(HostileSweeps, RepeatedPositionsModulo360Fail) {
  std::vector<std::pair<Sweep, double>> steps;
  for (Sweep k : kAllSweeps) {
    for (double a : {0.0, 360.0, 720.0, -360.0}) steps.push_back({k, a});
  }
  steps.push_back({Sweep::kY, 180.0});  // two positions for y: still too few
  for (ClosedFormMethod method :
       {ClosedFormMethod::kLiteral, ClosedFormMethod::kSineFit}) {
    const ClosedFormResult r = ComputeClosedForm(HandMade(steps), method);
    EXPECT_FALSE(r.IsSolutionUsable());
    EXPECT_THAT(r.message, HasSubstr("sweep x has 4 steps at only 1 distinct"));
  }
  // 359.99999999999 and 0 are also one position.
  const ClosedFormResult r = ComputeClosedForm(
      HandMade({{Sweep::kX, 0}, {Sweep::kX, 359.99999999999}, {Sweep::kX, 90},
                {Sweep::kY, 0}, {Sweep::kY, 90}, {Sweep::kY, 180}}),
      ClosedFormMethod::kSineFit);
  EXPECT_THAT(r.message, HasSubstr("only 2 distinct"));
}

TEST(HostileSweeps, AllSamplesIdenticalFail) {
  std::string csv = "sweep,angle_deg,bx,by,bz\n";
  for (const char* k : {"x", "y", "z"}) {
    for (int a = 0; a < 360; a += 15) {
      for (int s = 0; s < 3; ++s) {
        csv += std::string(k) + "," + std::to_string(a) + ",12.375,-3.0625,41.5\n";
      }
    }
  }
  const Dataset d = Read(csv);
  for (ClosedFormMethod method :
       {ClosedFormMethod::kLiteral, ClosedFormMethod::kSineFit}) {
    const ClosedFormResult r = ComputeClosedForm(d, method);
    EXPECT_FALSE(r.IsSolutionUsable());
    EXPECT_THAT(r.message, HasSubstr("does not change"));
  }
}

// Identical samples plus rounding-level wiggle (1 ulp): still no rotation.
TEST(HostileSweeps, RoundingLevelChangesAreNotAnAmplitude) {
  std::vector<std::pair<Sweep, double>> steps;
  for (Sweep k : kAllSweeps) {
    for (double a = 0; a < 360; a += 30) steps.push_back({k, a});
  }
  Dataset d = HandMade(steps);
  for (std::size_t i = 0; i < d.steps.size(); ++i) {
    const Eigen::Vector3d c(1234.5, -876.25, 4096.125);
    d.steps[i].mean = c;
    if (i % 2) d.steps[i].mean(0) = std::nextafter(c(0), 1e9);
  }
  const ClosedFormResult r = ComputeClosedForm(d, ClosedFormMethod::kSineFit);
  EXPECT_FALSE(r.IsSolutionUsable());
  EXPECT_THAT(r.message, HasSubstr("rounding level"));
}

TEST(HostileSweeps, SingleSweepFails) {
  SimulatorOptions o = DiagonalSensor();
  o.sweeps = "y";
  const Dataset d = Read(TurntableCsv(o));
  for (ClosedFormMethod method :
       {ClosedFormMethod::kLiteral, ClosedFormMethod::kSineFit}) {
    const ClosedFormResult r = ComputeClosedForm(d, method);
    EXPECT_FALSE(r.IsSolutionUsable());
    EXPECT_THAT(r.message, HasSubstr("channel y turns in no sweep"));
  }
}

TEST(HostileSweeps, NanInTheMiddleOfASweep) {
  // In a file: an error at the line and column of the value.
  std::string csv = TurntableCsv(DiagonalSensor());
  std::istringstream lines(csv);
  std::string out, line;
  for (int n = 1; std::getline(lines, line); ++n) {
    if (n == 20) line = "x,180,1.5,NaN,2.5";  // sweep x runs from line 2 to 37
    out += line + "\n";
  }
  const InputError e = ReadError(out);
  EXPECT_EQ(e.line(), 20u);
  EXPECT_EQ(e.column(), 11u);
  EXPECT_THAT(e.message(), HasSubstr("finite"));
  // In a Dataset built by hand: the closed form throws, naming the step.
  std::vector<std::pair<Sweep, double>> steps;
  for (Sweep k : kAllSweeps) {
    for (double a = 0; a < 360; a += 30) steps.push_back({k, a});
  }
  Dataset d = HandMade(steps);
  d.steps[5].mean(1) = std::numeric_limits<double>::quiet_NaN();
  try {
    ComputeClosedForm(d, ClosedFormMethod::kSineFit);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& ex) {
    EXPECT_THAT(ex.what(), HasSubstr("(line 7)"));
    EXPECT_THAT(ex.what(), HasSubstr("non-finite"));
  }
}

// ---------------------------------------------------------------------------
// Size: 10^6 rows in a temporary file (the 10^7 case is bench/README.md's
// memory measurement). Streamed into 1080 steps; the means are the exact
// noise-free readings.

class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = fs::temp_directory_path() /
            ("magcal_hostile_" + std::to_string(rd()) + std::to_string(rd()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string File(const std::string& name) const { return (path_ / name).string(); }
  std::vector<std::string> Entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(path_)) {
      names.push_back(e.path().filename().string());
    }
    return names;
  }

 private:
  fs::path path_;
};

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

TEST(HostileSize, MillionRowFileStreamsIntoSteps) {
  TempDir dir;
  SimulatorOptions o;
  o.sensor = testing::NonDiagonalSensor();
  o.step_deg = 1.0;
  o.samples_per_step = 926;  // 3 * 360 * 926 = 1,000,080 rows
  o.keep_samples = true;
  const Dataset truth = SimulateTurntable(o);
  const std::string path = dir.File("million.csv");
  {
    std::ofstream out(path, std::ios::binary);
    WriteSamplesCsv(out, truth.samples);
    ASSERT_TRUE(out.good());
  }
  const Dataset d = ReadCsv(path);
  EXPECT_EQ(d.SampleCount(), 1000080u);
  EXPECT_TRUE(d.samples.empty());  // streamed: no per-sample memory
  ASSERT_EQ(d.steps.size(), 1080u);
  for (std::size_t i = 0; i < d.steps.size(); i += 97) {
    // %.17g round-trips, and 926 identical values average to themselves.
    EXPECT_EQ(d.steps[i].mean, truth.steps[i].mean) << i;
    EXPECT_EQ(d.steps[i].count, 926);
    EXPECT_EQ(d.steps[i].first_line, 2 + i * 926);
  }
}

// ---------------------------------------------------------------------------
// The program: exit status 1, file and line in the message, no output file.

struct ProgramRun {
  int status = -1;
  std::string err;
};

ProgramRun RunProgram(const TempDir& dir, const std::string& args) {
  const std::string err_path = dir.File("stderr.txt");
  const std::string command = std::string("'") + MAGCAL_PROGRAM + "' " + args +
                              " > /dev/null 2> '" + err_path + "'";
  const int raw = std::system(command.c_str());
  ProgramRun run;
  run.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  std::ifstream in(err_path);
  run.err.assign(std::istreambuf_iterator<char>(in), {});
  fs::remove(err_path);
  return run;
}

struct BadFile {
  const char* name;
  std::string content;
  const char* location;  // expected "FILE:LINE" suffix after the name, or ""
  const char* words;
};

std::vector<BadFile> BadFiles() {
  std::string big = "sweep,angle_deg,bx,by,bz\n";
  for (int a = 0; a < 4; ++a) big += "x," + std::to_string(90 * a) + ",1.7e308,2,3\n"
                                     "x," + std::to_string(90 * a) + ",-1.7e308,2,3\n";
  std::string nan_mid = "sweep,angle_deg,bx,by,bz\nx,0,1,2,3\nx,10,1,2,3\n"
                        "x,20,1,nan,3\nx,30,1,2,3\n";
  std::string garbage(5000, '\0');
  std::mt19937_64 rng(7);
  for (char& c : garbage) c = static_cast<char>(rng() & 0xFF);
  return {
      {"nan_mid.csv", nan_mid, ":4:", "finite"},
      {"huge.csv", "bx,by,bz\n1,2,3\n1,2e308,3\n", ":3:", "too large"},
      {"tiny.csv", "bx,by,bz\n1,2,3\n1,2e-330,3\n", ":3:", "too small"},
      {"overflow.csv", big, ":2:", "overflows"},
      {"truncated.csv", "sweep,angle_deg,bx,by,bz\nx,0,1,2,3\nx,10,1,2", ":3:",
       "truncated?"},
      {"bom_utf16.csv", std::string("\xFF\xFE" "b\0x\0", 6), ":1:", "UTF-16"},
      {"garbage.csv", garbage, ":", ""},
      {"duplicate.csv", "bx,by,bz,by\n1,2,3,4\n", ":1:", "appears twice"},
  };
}

TEST(HostileProgram, BadInputExitsWithStatus1AndLeavesNoOutput) {
  TempDir dir;
  for (const BadFile& bad : BadFiles()) {
    SCOPED_TRACE(bad.name);
    const std::string input = dir.File(bad.name);
    WriteText(input, bad.content);
    const std::string json = dir.File("out.json");
    const ProgramRun run =
        RunProgram(dir, "calibrate '" + input + "' -q --json '" + json + "'");
    EXPECT_EQ(run.status, 1) << run.err;
    EXPECT_THAT(run.err, HasSubstr(input + bad.location)) << run.err;
    EXPECT_THAT(run.err, HasSubstr(bad.words));
    EXPECT_FALSE(fs::exists(json));
    // Nothing but the input in the folder (no temporary file either).
    EXPECT_THAT(dir.Entries(), ::testing::ElementsAre(bad.name));
    fs::remove(input);
  }
}

// Readable data from which no calibration follows: exit status 3, the JSON
// still written with calibration null, and the reason beside it and among
// the warnings.
TEST(HostileProgram, DegenerateDataGiveNoCalibrationAndSayWhy) {
  TempDir dir;
  std::string identical = "sweep,angle_deg,bx,by,bz\n";
  for (const char* k : {"x", "y", "z"}) {
    for (int a = 0; a < 360; a += 30) {
      identical += std::string(k) + "," + std::to_string(a) + ",1.5,2.5,3.5\n";
    }
  }
  SimulatorOptions single = DiagonalSensor();
  single.sweeps = "z";
  std::string repeated = "sweep,angle_deg,bx,by,bz\n";
  for (const char* k : {"x", "y", "z"}) {
    for (int a = 0; a <= 1440; a += 360) {
      repeated += std::string(k) + "," + std::to_string(a) + ",1.5,2.5," +
                  std::to_string(a) + "\n";
    }
  }
  // A sweep at a single angle: read, and named by the estimators.
  const std::string one_step = "sweep,angle_deg,bx,by,bz\nx,0,1,2,3\nx,0,1.5,2,3\n"
                               "y,0,1,2,3\ny,90,1,2,4\ny,180,1,2,5\n";
  std::string one_angle_z = "sweep,angle_deg,bx,by,bz\n";
  {
    std::istringstream rows(TurntableCsv(DiagonalSensor()));
    std::string line;
    std::getline(rows, line);  // the header
    while (std::getline(rows, line)) {
      if (line.rfind("z,", 0) == 0) line = "z,0" + line.substr(line.find(',', 2));
      one_angle_z += line + "\n";
    }
  }
  const std::pair<const char*, std::string> cases[] = {
      {"does not change", identical},
      {"channel z turns in no sweep", TurntableCsv(single)},
      {"distinct turntable position", repeated},
      {"sweep x has 1 distinct angle", one_step},
      {"sweep z has 1 steps", one_angle_z},
  };
  for (const auto& [words, content] : cases) {
    SCOPED_TRACE(words);
    const std::string input = dir.File("degenerate.csv");
    WriteText(input, content);
    const std::string json_path = dir.File("out.json");
    const ProgramRun run =
        RunProgram(dir, "calibrate '" + input + "' -q --json '" + json_path + "'");
    ASSERT_EQ(run.status, 3) << run.err;
    std::ifstream in(json_path);
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_TRUE(j.at("calibration").is_null());
    EXPECT_FALSE(j.at("no_calibration_reason").get<std::string>().empty());
    EXPECT_THAT(j.at("warnings").dump(), HasSubstr(std::string("no calibration")));
    EXPECT_THAT(j.at("warnings").dump(), HasSubstr(words));
    EXPECT_THAT(dir.Entries(),
                ::testing::UnorderedElementsAre("degenerate.csv", "out.json"));
    fs::remove(json_path);
  }
}

TEST(HostileProgram, GoodInputWritesTheJsonAndNoTemporaryFile) {
  TempDir dir;
  const std::string input = dir.File("good.csv");
  WriteText(input, TurntableCsv(DiagonalSensor()));
  const std::string json = dir.File("out.json");
  const ProgramRun run =
      RunProgram(dir, "calibrate '" + input + "' -q --json '" + json + "'");
  EXPECT_EQ(run.status, 0) << run.err;
  EXPECT_THAT(dir.Entries(), ::testing::UnorderedElementsAre("good.csv", "out.json"));
}

TEST(HostileProgram, UnwritableOutputExitsWithStatus1AndLeavesNothing) {
  TempDir dir;
  const std::string input = dir.File("good.csv");
  WriteText(input, TurntableCsv(DiagonalSensor()));
  const std::string json = dir.File("no_such_folder/out.json");
  const ProgramRun run =
      RunProgram(dir, "calibrate '" + input + "' -q --json '" + json + "'");
  EXPECT_EQ(run.status, 1);
  EXPECT_THAT(run.err, HasSubstr("no_such_folder/out.json"));
  EXPECT_THAT(dir.Entries(), ::testing::ElementsAre("good.csv"));
  // simulate -o goes through the same atomic write.
  const ProgramRun sim = RunProgram(
      dir, "simulate --sweep-deg 30 --step-deg 10 --samples-per-step 1 -o '" +
               json + "'");
  EXPECT_EQ(sim.status, 1);
  EXPECT_THAT(dir.Entries(), ::testing::ElementsAre("good.csv"));
}

// An output that names the input (the same path, another spelling of it, or
// a link to it) is a usage error: exit status 2, nothing written, and the
// recording left as it was.
TEST(HostileProgram, OutputNamingTheInputIsRefusedAndTheInputKept) {
  TempDir dir;
  const std::string input = dir.File("same.csv");
  const std::string text = TurntableCsv(DiagonalSensor());
  WriteText(input, text);
  fs::create_symlink(input, dir.File("link.csv"));
  const std::string cases[] = {
      "calibrate '" + input + "' -q --json '" + input + "'",
      "calibrate '" + input + "' -q --json '" + dir.File("link.csv") + "'",
      "calibrate '" + dir.File("link.csv") + "' -q --json '" + dir.File("./same.csv") + "'",
      "calibrate '" + input + "' -q --report '" + input + "'",
      "report '" + input + "' -o '" + dir.File("link.csv") + "'",
      "allan '" + input + "' --rate 10 --json '" + input + "'",
  };
  for (const std::string& args : cases) {
    const ProgramRun run = RunProgram(dir, args);
    EXPECT_EQ(run.status, 2) << args << "\n" << run.err;
    EXPECT_THAT(run.err, HasSubstr("names the input file")) << args;
    std::ifstream in(input, std::ios::binary);
    const std::string now((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(now, text) << args;
    EXPECT_THAT(dir.Entries(), ::testing::ElementsAre("link.csv", "same.csv")) << args;
  }
}

// The pipeline the program runs never puts non-finite numbers in a usable
// calibration, whatever the (readable) input.
TEST(HostileProgram, RunCalibrateNeverGivesANonFiniteCalibration) {
  SimulatorOptions o = DiagonalSensor(3e305);
  o.sensor.offset = Eigen::Vector3d(1.5e308, -1.5e308, 1.4e308);
  const cli::CalibrateOutput out = cli::RunCalibrate(Read(TurntableCsv(o)), {});
  // The closed form and the norm fit, of the readings divided by 2^1023,
  // give the exact calibration (noise-free): finite, the offset to 1e-9.
  ASSERT_FALSE(out.json.at("calibration").is_null()) << out.report;
  EXPECT_EQ(out.json.at("calibration").at("method"), "fit");
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(out.json.at("calibration").at("offset")[j].get<double>() / o.sensor.offset(j),
                1.0, 1e-9);
  }
  o.sensor.offset = Eigen::Vector3d(8e307, -8e307, 7.9e307);
  const cli::CalibrateOutput ok = cli::RunCalibrate(Read(TurntableCsv(o)), {});
  const nlohmann::json& c = ok.json.at("calibration");
  // The closed form works to 1e308; the norm fit too, since it fits the
  // readings divided by a power of two (estimators/common/reading_scale.h).
  ASSERT_FALSE(c.is_null()) << ok.report;
  EXPECT_THAT(c.at("method").get<std::string>(), ::testing::AnyOf("fit", "sine_fit"))
      << ok.report;
  for (const auto& row : c.at("matrix")) {
    for (const auto& v : row) EXPECT_TRUE(std::isfinite(v.get<double>()));
  }
  for (const auto& v : c.at("offset")) EXPECT_TRUE(std::isfinite(v.get<double>()));
}

// The pointers, NaNs and infinities that a message could carry from the
// solver ("ParameterBlock: 0x7ffc... -nan"), as whole tokens: "0x" followed
// by a hex digit, nan, inf, infinity, in any case ("information" and "10x"
// are not among them).
const std::regex& SolverLeak() {
  static const std::regex re("\\b0x[0-9a-f]|\\bnan\\b|\\binf(inity)?\\b",
                             std::regex::icase);
  return re;
}

// The first leaked token in `text` with its context, or "".
std::string FirstLeak(const std::string& text) {
  std::smatch m;
  if (!std::regex_search(text, m, SolverLeak())) return "";
  const std::size_t at = static_cast<std::size_t>(m.position(0));
  const std::size_t from = at < 80 ? 0 : at - 80;
  return "'" + m.str(0) + "' in: ..." + text.substr(from, 200) + "...";
}

// Values near 1e154 (where squares overflow) and 1e-150 (where they
// underflow): the program's stdout, stderr and JSON never contain a
// pointer, nan or inf, and the exit status is 0 (a calibration) or 3 (none,
// said why) (issue 13, item 4).
//
// It found, before the fits scaled their readings (estimators/common/reading_scale.h)
// and put the solver's termination in words (estimators/common/solver_text.h): near
// 1e154 the known-angle fit's failure carried Ceres' own "ParameterBlock:
// 0x7ffc... -nan" into the report and the JSON; near 1e-150 the norm fit
// "converged" with sensitivities 0 and NaN angles.
TEST(HostileProgram, NoPointerNanOrInfInAnyOutputAtExtremeScales) {
  TempDir dir;
  for (const double scale : {1e154, 3e153, 1e-150}) {
    SimulatorOptions turntable = DiagonalSensor(scale);
    turntable.sensor.noise = Eigen::Vector3d::Constant(1e-3 * scale);
    turntable.samples_per_step = 2;
    std::ostringstream free;
    WriteSamplesCsv(
        free, SimulateFreeRotation(turntable.sensor, 1.0, 300, 7).samples);
    const std::pair<const char*, std::string> files[] = {
        {"turntable.csv", TurntableCsv(turntable)},
        {"free.csv", free.str()},
    };
    for (const auto& [name, content] : files) {
      const std::string input = dir.File(name);
      WriteText(input, content);
      for (const char* method : {"fit", "all"}) {
        char trace[128];
        std::snprintf(trace, sizeof trace, "%s, scale %g, --method %s", name,
                      scale, method);
        SCOPED_TRACE(trace);
        const std::string json = dir.File("out.json");
        const auto run = testing::RunMagcal("calibrate '" + input + "' --method " +
                                            method + " --json '" + json + "'");
        EXPECT_TRUE(run.status == 0 || run.status == 3)
            << run.status << "\n" << run.err;
        EXPECT_EQ(FirstLeak(run.out), "") << "stdout";
        EXPECT_EQ(FirstLeak(run.err), "") << "stderr";
        std::ifstream in(json);
        const std::string text((std::istreambuf_iterator<char>(in)),
                               std::istreambuf_iterator<char>());
        EXPECT_FALSE(text.empty());
        EXPECT_EQ(FirstLeak(text), "") << "JSON";
        fs::remove(json);
      }
    }
  }
}

// ---------------------------------------------------------------------------
// Bounded work. The fuzzers found inputs (17 and 24 rows) on which the norm
// fit crawled for 926 and 210 iterations (and 32 bootstrap refits after
// them) and then reported a calibration whose covariance was rank-deficient.
// Every file of the seed corpus, those inputs among them, goes through the
// fit as the program runs it: the solver's work stays within the documented
// budget, and the outcome is a usable calibration or a named failure.

std::vector<fs::path> CorpusFiles() {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(fs::path(MAGCAL_TEST_DATA_DIR) / ".." / "fuzz_corpus")) {
    if (e.path().filename() != "README.md") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

FitOptions ProgramFitOptions() {
  FitOptions o;
  o.bias_correction = BiasCorrection::kAuto;  // the program's default
  return o;
}

void ExpectBoundedAndNamed(const FitResult& r, const FitOptions& o, const std::string& what) {
  EXPECT_LE(r.summary.iterations, o.iteration_budget) << what;
  EXPECT_LE(r.bias.iterations, o.bias_replicates * o.bootstrap_max_iterations)
      << what;
  if (r.IsSolutionUsable()) {
    EXPECT_TRUE(r.calibration.matrix.allFinite() && r.calibration.offset.allFinite()) << what;
    EXPECT_GE(r.summary.information_ratio, o.determinacy.min_information_ratio)
        << what;
    EXPECT_TRUE(r.uncertainty.covariance_ok) << what;
  } else {
    EXPECT_NE(r.summary.status, FitStatus::kNotRun) << what;
    EXPECT_FALSE(r.summary.message.empty()) << what;
  }
}

TEST(FuzzCorpus, EveryInputFitsWithinTheBudgetWithANamedStatus) {
  const std::vector<fs::path> files = CorpusFiles();
  ASSERT_GE(files.size(), 18u);  // the corpus README lists them
  const FitOptions o = ProgramFitOptions();
  int fitted = 0;
  for (const fs::path& f : files) {
    Dataset data;
    try {
      data = ReadCsv(f.string());
    } catch (const InputError&) {
      continue;  // unreadable by design: the reader's tests cover the message
    }
    ++fitted;
    ExpectBoundedAndNamed(FitCalibration(data, o), o, f.filename().string());
    // The whole pipeline of the program (what fuzz_calibrate runs).
    const cli::CalibrateOutput out = cli::RunCalibrate(data, {});
    EXPECT_FALSE(out.report.empty());
  }
  EXPECT_GE(fitted, 6);
}

// A few points of one ellipse with sweep labels and no angles: the fitted
// matrix's singular values were 1e-12 apart, enough for the usability test
// but not for the gauge (M^T M beyond double precision), and ToGauge's
// exception escaped Calibrate. Now a named failure and no calibration.
TEST(FuzzCorpus, NearlySingularMatrixIsANamedFailureNotAnException) {
  const Dataset data =
      ReadCsv((fs::path(MAGCAL_TEST_DATA_DIR) / ".." / "fuzz_corpus" /
               "crash_singular_gauge_sweep_labels.csv").string());
  const cli::CalibrateOutput out = cli::RunCalibrate(data, {});
  ASSERT_TRUE(out.results.fit.has_value());
  EXPECT_EQ(out.json.at("fit").at("failure"), "not_positive_definite");
  EXPECT_FALSE(out.results.calibration.has_value() &&
               out.results.calibration->method == CalibrationMethod::kFit);
}

// 60-degree sweeps with an outlier (443.6 among values near 48): the
// information of the solution is singular (its smallest unit-free eigenvalue
// about 1e-17 of the largest), so the fit is unobservable, stops after its
// first solve, and the program does not call its answer the calibration.
TEST(FuzzCorpus, OutlierWithShortSweepsIsUnobservable) {
  const Dataset data =
      ReadCsv((fs::path(MAGCAL_TEST_DATA_DIR) / ".." / "fuzz_corpus" /
               "timeout_outlier_60deg_sweeps.csv").string());
  const FitOptions o = ProgramFitOptions();
  const FitResult r = FitCalibration(data, o);
  ExpectBoundedAndNamed(r, o, "60 deg sweeps");
  EXPECT_EQ(r.summary.status, FitStatus::kUnobservable) << r.summary.message;
  EXPECT_THAT(r.summary.message, HasSubstr("do not determine"));
  EXPECT_LT(r.summary.information_ratio, o.determinacy.min_information_ratio);
  EXPECT_EQ(r.bias.iterations, 0);  // no bootstrap on an undetermined fit
  // Nor the closed form, whose sweeps' amplitudes the outlier makes
  // disagree by 173 %: no calibration.
  const cli::CalibrateOutput out = cli::RunCalibrate(data, {});
  EXPECT_TRUE(out.json.at("calibration").is_null());
  EXPECT_EQ(out.json.at("closed_form").at("sine_fit").at("status"), "weak");
  EXPECT_EQ(out.json.at("fit").at("failure"), "unobservable");
}

// Partial sweeps with an outlier: the sine-fit start leaves 52 % of the field
// as norm residual and is rejected; from the ellipsoid start the solver does
// not converge within the budget: a named failure, not 926 iterations.
TEST(FuzzCorpus, OutlierWithPartialSweepsFailsByName) {
  const Dataset data =
      ReadCsv((fs::path(MAGCAL_TEST_DATA_DIR) / ".." / "fuzz_corpus" /
               "timeout_outlier_partial_sweeps.csv").string());
  const FitOptions o = ProgramFitOptions();
  const FitResult r = FitCalibration(data, o);
  ExpectBoundedAndNamed(r, o, "partial sweeps");
  EXPECT_FALSE(r.IsSolutionUsable());
  EXPECT_THAT(magcal::testing::Messages(r.summary.warnings),
              ::testing::Contains(HasSubstr("sine-fit start rejected")));
  EXPECT_EQ(r.bias.iterations, 0);
  // The closed form's amplitudes disagree by 42 %: no calibration either.
  const cli::CalibrateOutput out = cli::RunCalibrate(data, {});
  EXPECT_TRUE(out.json.at("calibration").is_null());
  EXPECT_EQ(out.json.at("closed_form").at("sine_fit").at("status"), "weak");
}

}  // namespace
}  // namespace magcal
