// No command writes, replaces or deletes a file that is an input or another
// output of the same run (same path, another spelling, a symbolic or hard
// link); the report removes only what its own manifest lists; every output
// is made before the first is written; an interrupted run leaves no
// temporary file.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cli/report/html_report.h"
#include "test_util.h"

namespace magcal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::ReadText;
using testing::RunMagcal;
using testing::ScratchDir;
using testing::WriteText;

std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

std::vector<std::string> Entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// A free-rotation recording of `n` samples in uT, written by the program.
void FreeRotation(const fs::path& path, int n = 400) {
  const testing::ProgramRun run =
      RunMagcal("simulate --free " + std::to_string(n) + " --noise 0.05 -q -o " + Q(path));
  ASSERT_EQ(run.status, 0) << run.err;
}

// A small turntable test: three sweeps in 10 degree steps.
void Turntable(const fs::path& path) {
  const testing::ProgramRun run = RunMagcal(
      "simulate --step-deg 10 --samples-per-step 2 --noise 0.05 -q -o " + Q(path));
  ASSERT_EQ(run.status, 0) << run.err;
}

// An input in the report's folder under a name the report writes (or, for
// sweep_x.dat, removes as an earlier report's file): refused, exit status 2,
// the input's bytes and the folder as they were.
TEST(CliOutputs, ReportFolderNeverReplacesAnInputNamedLikeItsFiles) {
  const fs::path dir = ScratchDir();
  for (const std::string name : {"samples.dat", "result.json", "index.html", "sweep_x.dat"}) {
    const fs::path r = dir / ("r_" + name);
    fs::create_directories(r);
    FreeRotation(r / name);
    const std::string before = ReadText(r / name);
    const std::string spellings[] = {Q(r), Q(r / "." / ""), Q(dir / "." / ("r_" + name))};
    for (const std::string& folder : spellings) {
      for (const std::string& cmd :
           {"calibrate " + Q(r / name) + " -q --report " + folder,
            "report " + Q(r / name) + " -q -o " + folder}) {
        const testing::ProgramRun run = RunMagcal(cmd);
        EXPECT_EQ(run.status, 2) << cmd << "\n" << run.err;
        EXPECT_THAT(run.err, HasSubstr("which is the input file")) << cmd;
        EXPECT_EQ(ReadText(r / name), before) << cmd;
        EXPECT_THAT(Entries(r), ::testing::ElementsAre(name)) << cmd;
      }
    }
  }
}

// A file the report did not write is never removed, whatever its name; the
// files an earlier report's manifest lists and this one does not write are.
TEST(CliOutputs, ReportRemovesOnlyWhatItsManifestLists) {
  const fs::path dir = ScratchDir();
  const fs::path free_csv = dir / "free.csv", table_csv = dir / "table.csv";
  FreeRotation(free_csv);
  Turntable(table_csv);
  const fs::path r = dir / "r";
  fs::create_directories(r);
  WriteText(r / "sweep_x.dat", "a file of the user's\n");
  WriteText(r / "notes.txt", "notes\n");
  testing::ProgramRun run = RunMagcal("report " + Q(free_csv) + " -q -o " + Q(r));
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_EQ(ReadText(r / "sweep_x.dat"), "a file of the user's\n");
  EXPECT_EQ(ReadText(r / "notes.txt"), "notes\n");

  // A turntable report, then a free-rotation one in the same folder: the
  // sweeps' files go, the user's stay.
  const fs::path r2 = dir / "r2";
  run = RunMagcal("report " + Q(table_csv) + " -q -o " + Q(r2));
  ASSERT_EQ(run.status, 0) << run.err;
  ASSERT_TRUE(fs::exists(r2 / "sweep_z.dat"));
  WriteText(r2 / "notes.txt", "notes\n");
  run = RunMagcal("report " + Q(free_csv) + " -q -o " + Q(r2));
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_FALSE(fs::exists(r2 / "sweep_z.dat"));
  EXPECT_TRUE(fs::exists(r2 / "samples.dat"));
  EXPECT_EQ(ReadText(r2 / "notes.txt"), "notes\n");
}

// The refusal above holds for every name a report writes: each file in a
// turntable and a free-rotation report folder is one the report owns.
TEST(CliOutputs, EveryFileTheReportWritesIsOneItOwns) {
  const fs::path dir = ScratchDir();
  FreeRotation(dir / "free.csv");
  Turntable(dir / "table.csv");
  for (const std::string stem : {"free", "table"}) {
    const testing::ProgramRun run =
        RunMagcal("report " + Q(dir / (stem + ".csv")) + " -q -o " + Q(dir / stem) +
                  " --units uT");
    ASSERT_EQ(run.status, 0) << run.err;
    const std::vector<std::string> names = Entries(dir / stem);
    EXPECT_GT(names.size(), 5u);
    for (const std::string& name : names) EXPECT_TRUE(cli::IsReportFileName(name)) << name;
  }
}

// Two outputs of one run at one file (any spelling), or an output in the
// report's folder under a report file's name: refused before anything is
// written.
TEST(CliOutputs, TwoOutputsOfOneRunAtOneFileAreRefused) {
  const fs::path dir = ScratchDir();
  const fs::path in = dir / "in.csv";
  FreeRotation(in);
  fs::create_directories(dir / "sub");
  const std::string cases[] = {
      "--json " + Q(dir / "cal.json") + " --export px4 --export-file " + Q(dir / "cal.json"),
      "--json " + Q(dir / "cal.json") + " --export px4 --export-file " +
          Q(dir / "sub" / ".." / "cal.json"),
      "--json " + Q(dir / "r" / "result.json") + " --report " + Q(dir / "r"),
      "--export px4 --export-file " + Q(dir / "r" / "px4.params") + " --report " +
          Q(dir / "r" / "."),
  };
  for (const std::string& outputs : cases) {
    const std::string cmd = "calibrate " + Q(in) + " -q --units uT --field 48.5 " + outputs;
    const testing::ProgramRun run = RunMagcal(cmd);
    EXPECT_EQ(run.status, 2) << cmd << "\n" << run.err;
    EXPECT_THAT(Entries(dir), ::testing::ElementsAre("in.csv", "sub")) << cmd;
  }
}

// An export that cannot be made (readings of unknown units) is found before
// the JSON and the report are written: exit status 2 and nothing written.
TEST(CliOutputs, ExportThatCannotBeMadeLeavesNoOtherOutput) {
  const fs::path dir = ScratchDir();
  const fs::path in = dir / "in.csv";
  FreeRotation(in);
  const std::string cmd = "calibrate " + Q(in) + " -q --json " + Q(dir / "cal.json") +
                          " --report " + Q(dir / "r") + " --export px4 --export-file " +
                          Q(dir / "mag.params");
  const testing::ProgramRun run = RunMagcal(cmd);
  EXPECT_EQ(run.status, 2) << run.err;
  EXPECT_THAT(run.err, HasSubstr("--units"));
  EXPECT_FALSE(fs::exists(dir / "cal.json"));
  EXPECT_FALSE(fs::exists(dir / "mag.params"));
  EXPECT_TRUE(!fs::exists(dir / "r") || fs::is_empty(dir / "r"));
}

// apply, export, batch and calibrate's --static: an output that is an input
// by another spelling, a symbolic link or a hard link is refused, the input
// kept.
TEST(CliOutputs, EveryCommandRefusesAnOutputThatIsAnInput) {
  const fs::path dir = ScratchDir();
  const fs::path in = dir / "in.csv";
  FreeRotation(in);
  testing::ProgramRun run =
      RunMagcal("calibrate " + Q(in) + " -q --units uT --json " + Q(dir / "cal.json"));
  ASSERT_EQ(run.status, 0) << run.err;
  fs::create_hard_link(dir / "cal.json", dir / "hard.json");
  fs::create_symlink(dir / "in.csv", dir / "soft.csv");
  fs::create_directories(dir / "out");
  WriteText(dir / "out" / "summary.csv", ReadText(in));
  const std::string in_text = ReadText(in), cal_text = ReadText(dir / "cal.json");
  const std::string cases[] = {
      "apply " + Q(dir / "cal.json") + " " + Q(in) + " -q -o " + Q(dir / "hard.json"),
      "apply " + Q(dir / "cal.json") + " " + Q(in) + " -q -o " + Q(dir / "soft.csv"),
      "apply " + Q(dir / "cal.json") + " " + Q(in) + " -q -o " + Q(dir / "." / "in.csv"),
      "export " + Q(dir / "cal.json") + " --format px4 -o " + Q(dir / "hard.json"),
      "batch " + Q(dir / "out" / "summary.csv") + " -o " + Q(dir / "out"),
      "calibrate " + Q(in) + " -q --static " + Q(in) + " --rate 10 --report " +
          Q(dir / "rep") + " --json " + Q(dir / "soft.csv"),
  };
  for (const std::string& cmd : cases) {
    run = RunMagcal(cmd);
    EXPECT_EQ(run.status, 2) << cmd << "\n" << run.err;
    EXPECT_THAT(run.err, HasSubstr("names the input file")) << cmd;
    EXPECT_EQ(ReadText(in), in_text) << cmd;
    EXPECT_EQ(ReadText(dir / "cal.json"), cal_text) << cmd;
    EXPECT_THAT(Entries(dir), ::testing::ElementsAre("cal.json", "hard.json", "in.csv",
                                                     "out", "soft.csv"))
        << cmd;
    EXPECT_THAT(Entries(dir / "out"), ::testing::ElementsAre("summary.csv")) << cmd;
  }
}

// A run ended by SIGINT or SIGTERM while it writes leaves neither its output
// nor the output's temporary file.
TEST(CliOutputs, InterruptedRunLeavesNoTemporaryFile) {
  for (const int sig : {SIGINT, SIGTERM}) {
    const fs::path dir = ScratchDir();
    const fs::path out = dir / "out.csv";
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      // The child: the program, writing far more rows than it will finish.
      const std::string path = out.string();
      freopen("/dev/null", "w", stdout);
      freopen("/dev/null", "w", stderr);
      execl(MAGCAL_PROGRAM, MAGCAL_PROGRAM, "simulate", "--free", "200000000", "-q", "-o",
            path.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    // Until its temporary file has data in it (at most 30 s).
    bool writing = false;
    for (int i = 0; i < 3000 && !writing; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      for (const auto& e : fs::directory_iterator(dir)) {
        std::error_code ec;
        if (e.path().filename().string().rfind("out.csv.tmp-", 0) == 0 &&
            fs::file_size(e.path(), ec) > 0) {
          writing = true;
        }
      }
    }
    EXPECT_TRUE(writing);
    kill(pid, sig);
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == sig) << status;
    EXPECT_THAT(Entries(dir), ::testing::IsEmpty()) << "signal " << sig;
  }
}

}  // namespace
}  // namespace magcal
