// The README's "From a PX4 log to parameters" walk-through, run as written:
// its commands are read from the README's sh block and run one by one in a
// scratch folder with the program first on the PATH; then the parameters
// are checked against the simulated truth.
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_util.h"

namespace magcal {
namespace {

using ::testing::HasSubstr;

// The lines of the first ```sh block after `heading` in the README.
std::vector<std::string> WalkthroughCommands(const std::string& heading) {
  const std::filesystem::path readme =
      std::filesystem::path(MAGCAL_EXAMPLES_DATA_DIR) / ".." / ".." / "README.md";
  std::istringstream in(testing::ReadText(readme));
  std::vector<std::string> commands;
  std::string line;
  bool in_section = false, in_block = false;
  while (std::getline(in, line)) {
    if (line == heading) in_section = true;
    if (!in_section) continue;
    if (!in_block && line == "```sh") {
      in_block = true;
    } else if (in_block && line == "```") {
      break;
    } else if (in_block && !line.empty()) {
      commands.push_back(line);
    }
  }
  return commands;
}

TEST(ReadmeWalkthrough, FromAPx4LogToParameters) {
  const std::vector<std::string> commands =
      WalkthroughCommands("## From a PX4 log to parameters");
  ASSERT_EQ(commands.size(), 4u) << "the README's walk-through block changed";
  const auto dir = testing::ScratchDir();
  const std::string bin = std::filesystem::path(MAGCAL_PROGRAM).parent_path().string();
  for (const std::string& command : commands) {
    ASSERT_EQ(command.rfind("magcal ", 0), 0u) << command;
    const std::string run = "cd '" + dir.string() + "' && PATH='" + bin + "':\"$PATH\" " +
                            command + " > out.txt 2> err.txt < /dev/null";
    const int raw = std::system(run.c_str());
    ASSERT_TRUE(WIFEXITED(raw) && WEXITSTATUS(raw) == 0)
        << command << "\n" << testing::ReadText(dir / "err.txt");
    if (command.find("--list") != std::string::npos) {
      EXPECT_THAT(testing::ReadText(dir / "out.txt"), HasSubstr("[0] sensor_mag instance 0"));
    }
  }
  // The parameters: PX4's offset is magcal's, in gauss. The simulated offset
  // (0.137, -0.213, 0.0745 gauss) is recovered within 5 of the fit's own
  // standard errors (30 positions of 200 samples at 0.0005 gauss: about
  // 0.0005 / sqrt(6000) x a design factor of a few, some 1e-5 gauss).
  std::map<std::string, double> p;
  std::istringstream params(testing::ReadText(dir / "mag.params"));
  std::string line;
  while (std::getline(params, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream f(line);
    std::string vehicle, component, name, value;
    f >> vehicle >> component >> name >> value;
    p[name] = std::stod(value);
  }
  const nlohmann::json j = nlohmann::json::parse(testing::ReadText(dir / "cal.json"));
  EXPECT_EQ(j.at("units"), "gauss");
  const double truth[3] = {0.137, -0.213, 0.0745};
  const char* const names[3] = {"CAL_MAG0_XOFF", "CAL_MAG0_YOFF", "CAL_MAG0_ZOFF"};
  for (int k = 0; k < 3; ++k) {
    const double std_k = j.at("fit").at("offset_std")[k].get<double>();
    EXPECT_GT(std_k, 0.0);
    EXPECT_NEAR(p.at(names[k]), truth[k], 5.0 * std_k) << names[k];
  }
  EXPECT_EQ(j.at("static_detect").at("intervals").get<int>(), 30);
  // The calibrated field: |B| = 0.485 gauss on average, within 5 standard
  // errors of the mean of n samples of noise about 0.0005.
  std::istringstream rows(testing::ReadText(dir / "calibrated.csv"));
  std::getline(rows, line);
  EXPECT_EQ(line, "t_s,Bx,By,Bz,|B|");
  double sum = 0.0;
  int n = 0;
  while (std::getline(rows, line)) {
    sum += std::stod(line.substr(line.rfind(',') + 1));
    ++n;
  }
  ASSERT_GT(n, 6000);
  // The hand turns are samples too: their norms are as good (the field is
  // the same), so the mean over all rows is within a few noise standard
  // errors plus the calibration's own error (offset_std-sized) of F.
  EXPECT_NEAR(sum / n, 0.485, 5.0 * 0.0005 / std::sqrt(n) + 1e-4);
}

// "A vehicle's compasses", run as written: both compasses into the slots
// their stored IDs own, the field from the model at the fix.
TEST(ReadmeWalkthrough, AVehiclesCompasses) {
  const std::vector<std::string> commands =
      WalkthroughCommands("## A vehicle's compasses");
  ASSERT_EQ(commands.size(), 3u) << "the README's walk-through block changed";
  const auto dir = testing::ScratchDir();
  const std::string bin =
      std::filesystem::path(MAGCAL_PROGRAM).parent_path().string();
  for (const std::string& command : commands) {
    ASSERT_EQ(command.rfind("magcal ", 0), 0u) << command;
    const std::string run = "cd '" + dir.string() + "' && PATH='" + bin +
                            "':\"$PATH\" " + command +
                            " > out.txt 2> err.txt < /dev/null";
    const int raw = std::system(run.c_str());
    ASSERT_TRUE(WIFEXITED(raw) && WEXITSTATUS(raw) == 0)
        << command << "\n"
        << testing::ReadText(dir / "err.txt");
  }
  const std::string params = testing::ReadText(dir / "all.params");
  // Compass 0 (device 396825) is stored in CAL_MAG1_ID, compass 1 (589858)
  // in CAL_MAG0_ID.
  EXPECT_THAT(params, HasSubstr("\tCAL_MAG1_ID\t396825\t6\n"));
  EXPECT_THAT(params, HasSubstr("\tCAL_MAG0_ID\t589858\t6\n"));
  // Compass 1 is mounted turned 180 deg about z (4 ROTATION_YAW_180),
  // compass 0 straight.
  EXPECT_THAT(params, HasSubstr("\tCAL_MAG0_ROT\t4\t6\n"));
  EXPECT_THAT(params, HasSubstr("\tCAL_MAG1_ROT\t0\t6\n"));
  // The battery current's field: compensated by current (type 2), compass
  // 0's x coefficient -1000 k = -2.13 G/kA (k = 0.00213 gauss/A) within 4
  // standard errors; the standard error, 0.0005 sqrt(3) / (9.8 A sqrt(3000))
  // = 1.6e-6 gauss/A (tests/estimators/test_current_fit.cc), is 1.6e-3 G/kA.
  EXPECT_THAT(params, HasSubstr("\tCAL_MAG_COMP_TYP\t2\t6\n"));
  // Compass 0's offset, 0.137 gauss in x, within 4 standard errors: 0.0005
  // gauss of noise over 3000 directions gives about 0.0005 sqrt(3 / 3000) =
  // 1.6e-5.
  std::istringstream in(params);
  std::string line;
  double xoff = 0.0, xcomp = 0.0;
  while (std::getline(in, line)) {
    std::istringstream f(line);
    std::string sys, comp, name;
    double value = 0.0;
    f >> sys >> comp >> name >> value;
    if (name == "CAL_MAG1_XOFF") xoff = value;
    if (name == "CAL_MAG1_XCOMP") xcomp = value;
  }
  EXPECT_NEAR(xoff, 0.137, 6.4e-5);
  EXPECT_NEAR(xcomp, -2.13, 6.4e-3);
  const nlohmann::json j =
      nlohmann::json::parse(testing::ReadText(dir / "vehicle.json"));
  EXPECT_EQ(j["compasses"].size(), 2u);
  EXPECT_EQ(j["field_source"]["position_from"], "gps");
  EXPECT_TRUE(std::filesystem::exists(dir / "vehicle-report" / "index.html"));
  EXPECT_TRUE(std::filesystem::exists(dir / "vehicle-report" / "compass1" /
                                      "index.html"));
}

}  // namespace
}  // namespace magcal
