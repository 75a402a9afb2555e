// simulate streams its samples: the same samples and the same bytes as the
// in-memory path, and no output file left by a failed write.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cli/io.h"
#include "magcal/csv.h"
#include "magcal/simulator.h"
#include "test_util.h"

namespace magcal {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

// The names of the entries of `dir`, sorted.
std::vector<std::string> Entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    names.push_back(e.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

// Bitwise equality of two samples (NaN angles compare equal).
bool SameSample(const Sample& a, const Sample& b) {
  auto same = [](double x, double y) {
    return (std::isnan(x) && std::isnan(y)) || x == y;
  };
  return a.sweep == b.sweep && same(a.angle_deg, b.angle_deg) &&
         a.b(0) == b.b(0) && a.b(1) == b.b(1) && a.b(2) == b.b(2) &&
         same(a.t_s, b.t_s);
}

// A turntable experiment with nothing at its default: the sensor and the
// options of the command line in TurntableArgs.
SimulatorOptions NonDefaultTurntable() {
  SimulatorOptions o;
  o.sensor.w = Eigen::Vector3d(1.0731, 0.9418, 1.1123).asDiagonal();
  o.sensor.offset << 3.719, -1.284, 0.4517;
  o.sensor.noise << 0.05, 0.07, 0.03;
  o.sensor.k2 << 1e-4, -2e-4, 0.5e-4;
  o.field.magnitude = 50.5;
  o.field.inclination_deg = 58.0;
  o.sweeps = "zx";
  o.sweep_deg = 450.0;
  o.step_deg = 3.0;
  o.samples_per_step = 7;
  o.seed = 12345;
  o.keep_samples = true;
  return o;
}
const char kTurntableArgs[] =
    "simulate --scale 1.0731,0.9418,1.1123 --offset 3.719,-1.284,0.4517 "
    "--noise 0.05,0.07,0.03 --k2 1e-4,-2e-4,0.5e-4 --field 50.5 "
    "--inclination 58 --sweeps zx --sweep-deg 450 --step-deg 3 "
    "--samples-per-step 7 --seed 12345 --digits 9";

SensorModel FreeSensor() {
  SensorModel s = testing::NonDiagonalSensor();
  s.noise << 0.1, 0.1, 0.2;
  return s;
}
const char kFreeArgs[] =
    "simulate --matrix 1.0731,0.0213,-0.0147,0.0089,0.9418,0.0311,"
    "-0.0262,0.0175,1.1123 --offset 3.719,-1.284,0.4517 --noise 0.1,0.1,0.2 "
    "--field 47 --free 5000 --seed 99 --digits 12";

// The CSV text of the in-memory path: all samples, then WriteSamplesCsv.
std::string InMemoryCsv(const std::vector<Sample>& samples, int digits) {
  std::ostringstream out;
  WriteSamplesCsv(out, samples, digits);
  return out.str();
}

TEST(SimulateStream, TurntableSamplesAreTheDatasetSamples) {
  SimulatorOptions o = NonDefaultTurntable();
  o.repeat_end_point = true;
  o.angle_zero_deg = {0.3, -0.2, 0.1};
  const Dataset data = SimulateTurntable(o);
  std::vector<Sample> streamed;
  SimulateTurntableSamples(o, [&](const Sample& s) { streamed.push_back(s); });
  ASSERT_EQ(streamed.size(), data.samples.size());
  ASSERT_EQ(streamed.size(), 2u * 151u * 7u);
  for (std::size_t i = 0; i < streamed.size(); ++i) {
    ASSERT_TRUE(SameSample(streamed[i], data.samples[i])) << "sample " << i;
  }
  // Without keep_samples the steps are the same and no sample is kept.
  o.keep_samples = false;
  const Dataset steps_only = SimulateTurntable(o);
  EXPECT_THAT(steps_only.samples, IsEmpty());
  ASSERT_EQ(steps_only.steps.size(), data.steps.size());
  for (std::size_t i = 0; i < data.steps.size(); ++i) {
    EXPECT_EQ(steps_only.steps[i].mean, data.steps[i].mean) << i;
  }
}

TEST(SimulateStream, FreeRotationSamplesAreTheDatasetSamples) {
  const Dataset data = SimulateFreeRotation(FreeSensor(), 47.0, 3000, 99);
  std::vector<Sample> streamed;
  SimulateFreeRotationSamples(FreeSensor(), 47.0, 3000, 99,
                              [&](const Sample& s) { streamed.push_back(s); });
  ASSERT_EQ(streamed.size(), 3000u);
  ASSERT_EQ(data.samples.size(), 3000u);
  for (std::size_t i = 0; i < streamed.size(); ++i) {
    ASSERT_TRUE(SameSample(streamed[i], data.samples[i])) << "sample " << i;
  }
  int calls = 0;
  SimulateFreeRotationSamples(FreeSensor(), 47.0, 0, 99, [&](const Sample&) { ++calls; });
  EXPECT_EQ(calls, 0);
}

TEST(SimulateStream, RefusedOptionsThrowBeforeTheFirstSample) {
  SimulatorOptions o = NonDefaultTurntable();
  o.sweeps = "xq";  // the bad letter after a good sweep
  int calls = 0;
  EXPECT_THROW(SimulateTurntableSamples(o, [&](const Sample&) { ++calls; }),
               std::invalid_argument);
  EXPECT_EQ(calls, 0);
  EXPECT_THROW(SimulateTurntable(o), std::invalid_argument);
}

TEST(SimulateStream, RowWriterGivesTheBytesOfWriteSamplesCsv) {
  const SimulatorOptions o = NonDefaultTurntable();
  const Dataset turntable = SimulateTurntable(o);
  const Dataset free = SimulateFreeRotation(FreeSensor(), 47.0, 500, 3);
  for (const auto* samples : {&turntable.samples, &free.samples}) {
    for (int digits : {0, 1, 6, 9, 17, 30}) {
      std::ostringstream rows;
      SampleCsvWriter writer(rows, digits);
      for (const Sample& s : *samples) writer.Write(s);
      writer.Finish();
      EXPECT_EQ(rows.str(), InMemoryCsv(*samples, digits)) << digits;
    }
  }
  std::ostringstream none;
  SampleCsvWriter writer(none);
  writer.Finish();
  EXPECT_EQ(none.str(), "bx,by,bz\n");
  EXPECT_EQ(InMemoryCsv({}, 17), "bx,by,bz\n");
}

TEST(SimulateStream, TurntableFileIsTheInMemoryCsv) {
  const fs::path dir = testing::ScratchDir();
  const fs::path csv = dir / "turntable.csv";
  const auto run = testing::RunMagcal(std::string(kTurntableArgs) + " -o '" +
                                      csv.string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  const std::string expected = InMemoryCsv(SimulateTurntable(NonDefaultTurntable()).samples, 9);
  ASSERT_GT(expected.size(), 10000u);
  EXPECT_EQ(testing::ReadText(csv), expected);
  EXPECT_THAT(Entries(dir), ElementsAre("turntable.csv"));
  // Standard output streams the same bytes.
  const auto to_stdout = testing::RunMagcal(std::string(kTurntableArgs) + " -o -");
  ASSERT_EQ(to_stdout.status, 0) << to_stdout.err;
  EXPECT_EQ(to_stdout.out, expected);
}

TEST(SimulateStream, FreeRotationFileIsTheInMemoryCsv) {
  const fs::path dir = testing::ScratchDir();
  const fs::path csv = dir / "free.csv";
  const auto run =
      testing::RunMagcal(std::string(kFreeArgs) + " -o '" + csv.string() + "'");
  ASSERT_EQ(run.status, 0) << run.err;
  const std::string expected =
      InMemoryCsv(SimulateFreeRotation(FreeSensor(), 47.0, 5000, 99).samples, 12);
  EXPECT_EQ(testing::ReadText(csv), expected);
  const auto to_stdout = testing::RunMagcal(std::string(kFreeArgs) + " -o -");
  ASSERT_EQ(to_stdout.status, 0) << to_stdout.err;
  EXPECT_EQ(to_stdout.out, expected);
}

// A writer given up before Commit() (an exception on the way) removes its
// temporary file and leaves an earlier file at the path as it was.
TEST(SimulateStream, UncommittedWriterLeavesNoFile) {
  const fs::path dir = testing::ScratchDir();
  const std::string path = (dir / "out.csv").string();
  try {
    cli::AtomicFileWriter out(path);
    out.stream() << "half a file";
    EXPECT_EQ(Entries(dir).size(), 1u);  // the temporary file
    throw std::runtime_error("stop");
  } catch (const std::runtime_error&) {
  }
  EXPECT_THAT(Entries(dir), IsEmpty());
  testing::WriteText(path, "earlier\n");
  {
    cli::AtomicFileWriter out(path);
    out.stream() << "replacement";
  }
  EXPECT_EQ(testing::ReadText(path), "earlier\n");
  EXPECT_THAT(Entries(dir), ElementsAre("out.csv"));
  {
    cli::AtomicFileWriter out(path);
    out.stream() << "replacement";
    out.Commit();
  }
  EXPECT_EQ(testing::ReadText(path), "replacement");
  EXPECT_THAT(Entries(dir), ElementsAre("out.csv"));
}

// A write that fails part way (here a file size limit, with SIGXFSZ ignored
// so that the write returns an error): exit status 1, the error names the
// output, no file and no temporary file, and an earlier output kept.
TEST(SimulateStream, FailingWriteLeavesNoFile) {
  const fs::path dir = testing::ScratchDir();
  const fs::path csv = dir / "big.csv";
  const fs::path err = dir.parent_path() / (dir.filename().string() + ".err");
  const std::string cmd = "trap '' XFSZ; ulimit -f 64; exec '" +
                          std::string(MAGCAL_PROGRAM) +
                          "' simulate --noise 0.05 -o '" + csv.string() +
                          "' 2>'" + err.string() + "'";
  for (bool earlier : {false, true}) {
    if (earlier) testing::WriteText(csv, "earlier\n");
    const int raw = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(raw));
    EXPECT_EQ(WEXITSTATUS(raw), 1);
    EXPECT_THAT(testing::ReadText(err), HasSubstr(csv.string() + ": write failed"));
    if (earlier) {
      EXPECT_THAT(Entries(dir), ElementsAre("big.csv"));
      EXPECT_EQ(testing::ReadText(csv), "earlier\n");
    } else {
      EXPECT_THAT(Entries(dir), IsEmpty());
    }
  }
  fs::remove(err);
}

// Options the simulator refuses are reported before the output is opened.
TEST(SimulateStream, RefusedOptionsLeaveNoFile) {
  const fs::path dir = testing::ScratchDir();
  const std::string csv = (dir / "out.csv").string();
  for (const char* bad : {"--sweeps xq", "--step-deg 0"}) {
    const auto run =
        testing::RunMagcal(std::string("simulate ") + bad + " -o '" + csv + "'");
    EXPECT_NE(run.status, 0) << bad;
    EXPECT_THAT(Entries(dir), IsEmpty()) << bad;
  }
}

}  // namespace
}  // namespace magcal
