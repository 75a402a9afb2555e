// Shared helpers for magcal's tests.
#ifndef MAGCAL_TESTS_TEST_UTIL_H_
#define MAGCAL_TESTS_TEST_UTIL_H_

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "magcal/simulator.h"
#include "magcal/warning.h"

namespace magcal {
// gtest prints a code by its name.
inline void PrintTo(WarningCode code, std::ostream* os) {
  *os << ToString(code);
}
}  // namespace magcal

namespace magcal::testing {

// Compares two Eigen objects element by element: relative tolerance where
// |expected| > 1, absolute below (manif's approach near zero).
template <typename A, typename B>
::testing::AssertionResult EigenNear(const A& actual, const B& expected,
                                     double tol) {
  if (actual.rows() != expected.rows() || actual.cols() != expected.cols()) {
    return ::testing::AssertionFailure() << "size mismatch";
  }
  for (Eigen::Index i = 0; i < actual.rows(); ++i) {
    for (Eigen::Index j = 0; j < actual.cols(); ++j) {
      const double a = actual(i, j), e = expected(i, j);
      const double scale = std::max(1.0, std::abs(e));
      if (!(std::abs(a - e) <= tol * scale)) {
        return ::testing::AssertionFailure()
               << "element (" << i << "," << j << "): " << a << " vs " << e
               << " (diff " << a - e << ", tol " << tol * scale << ")\n"
               << "actual:\n" << actual << "\nexpected:\n" << expected;
      }
    }
  }
  return ::testing::AssertionSuccess();
}

// A sensor that is not diagonal and has no round numbers: scale differences,
// non-orthogonality and soft iron, offset of a few uT.
// The warnings' messages, for matching their words.
inline std::vector<std::string> Messages(const std::vector<Warning>& warnings) {
  std::vector<std::string> out;
  for (const Warning& w : warnings) out.push_back(w.message);
  return out;
}

// The warnings' codes, in order.
inline std::vector<WarningCode> Codes(const std::vector<Warning>& warnings) {
  std::vector<WarningCode> out;
  for (const Warning& w : warnings) out.push_back(w.code);
  return out;
}

inline SensorModel NonDiagonalSensor() {
  SensorModel s;
  s.w << 1.0731, 0.0213, -0.0147,
         0.0089, 0.9418, 0.0311,
        -0.0262, 0.0175, 1.1123;
  s.offset << 3.719, -1.284, 0.4517;
  return s;
}

inline std::string TestDataPath(const std::string& name) {
  return std::string(MAGCAL_TEST_DATA_DIR) + "/" + name;
}

// A real recording, "folder/file": the project's copy in tests/data where it
// carries one (permissively licensed, tests/data/README.md), else the one in
// ../shared/data (MAGCAL_SHARED_DATA_DIR), read in place.
inline std::string RealDataPath(const std::string& name) {
  const std::string local = TestDataPath(name);
  if (std::filesystem::exists(local)) return local;
  return std::string(MAGCAL_SHARED_DATA_DIR) + "/" + name;
}

// A folder under the test temp dir named after the running test.
inline std::filesystem::path TestDirName(const std::string& suffix = "") {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::filesystem::path(::testing::TempDir()) /
         (std::string("magcal_") + info->test_suite_name() + "_" + info->name() +
          suffix);
}

// A fresh empty folder for the running test's files.
inline std::filesystem::path ScratchDir() {
  const std::filesystem::path dir = TestDirName();
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

inline std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The numbers of a MATLAB assignment `NAME = [a b c; d e f; ...];` in
// `text` (the first line that starts with it), row by row; a test failure
// and none where there is no such line.
inline std::vector<double> MatlabArray(const std::string& text,
                                       const std::string& name) {
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind(name + " = [", 0) != 0) continue;
    std::string inside = line.substr(line.find('[') + 1);
    inside = inside.substr(0, inside.find(']'));
    for (char& ch : inside) {
      if (ch == ';') ch = ' ';
    }
    std::istringstream in(inside);
    std::vector<double> v;
    double x;
    while (in >> x) v.push_back(x);
    return v;
  }
  ADD_FAILURE() << "no " << name << " in\n" << text;
  return {};
}

// The parameters of a firmware file: PX4's QGroundControl lines (vehicle,
// component, name, value, type; tab-separated) or ArduPilot's NAME,VALUE
// lines; comments and blank lines skipped.
inline std::map<std::string, double> FirmwareValues(const std::string& text) {
  std::map<std::string, double> v;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const std::size_t comma = line.find(',');
    if (comma != std::string::npos && line.find('\t') == std::string::npos) {
      v[line.substr(0, comma)] = std::stod(line.substr(comma + 1));
      continue;
    }
    std::istringstream f(line);
    int system = 0, component = 0;
    std::string name;
    double value = 0.0;
    f >> system >> component >> name >> value;
    v[name] = value;
  }
  return v;
}

// Runs the built magcal program with `args` (shell-quoted by the caller),
// capturing its exit status, standard output and standard error.
struct ProgramRun {
  int status = -1;
  std::string out;
  std::string err;
};
inline ProgramRun RunMagcal(const std::string& args) {
  const std::filesystem::path dir = TestDirName("_run");
  std::filesystem::create_directories(dir);
  const std::string out = (dir / "stdout").string(), err = (dir / "stderr").string();
  const std::string cmd = std::string("'") + MAGCAL_PROGRAM + "' " + args +
                          " >'" + out + "' 2>'" + err + "' </dev/null";
  const int raw = std::system(cmd.c_str());
  ProgramRun r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = ReadText(out);
  r.err = ReadText(err);
  std::filesystem::remove_all(dir);
  return r;
}

}  // namespace magcal::testing

#endif  // MAGCAL_TESTS_TEST_UTIL_H_
