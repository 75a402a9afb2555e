// `magcal field` run as a program: the World Magnetic Model's field at a
// place and date, as text and JSON, and its usage errors.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "magcal/geomagnetic.h"
#include "test_util.h"

namespace magcal {
namespace {

using testing::RunMagcal;

TEST(FieldCli, JsonHoldsTheLibrarysField) {
  // NOAA's test point 2025.5, 22 km, 37 S 140 E.
  const testing::ProgramRun r =
      RunMagcal("field --location=-37,140,22 --date 2025.5 --json -");
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  const EarthField f = WorldMagneticModel({-37, 140, 22}, 2025.5);
  EXPECT_EQ(j["model"], "wmm2025");
  EXPECT_EQ(j["year"].get<double>(), 2025.5);
  EXPECT_EQ(j["latitude_deg"].get<double>(), -37.0);
  EXPECT_EQ(j["height_km"].get<double>(), 22.0);
  EXPECT_DOUBLE_EQ(j["total_nt"].get<double>(), f.total_nt);
  EXPECT_DOUBLE_EQ(j["inclination_deg"].get<double>(), f.inclination_deg);
  EXPECT_DOUBLE_EQ(j["declination_deg"].get<double>(), f.declination_deg);
  EXPECT_DOUBLE_EQ(j["north_nt"].get<double>(), f.north_nt);
  EXPECT_DOUBLE_EQ(j["east_nt"].get<double>(), f.east_nt);
  EXPECT_DOUBLE_EQ(j["down_nt"].get<double>(), f.down_nt);
  EXPECT_DOUBLE_EQ(j["per_year"]["declination_deg"].get<double>(),
                   f.declination_deg_per_year);
  EXPECT_EQ(j["declination_zone"], "normal");
  EXPECT_TRUE(j["warnings"].empty());
  // NOAA's values there: F 59492.006517 nT, I -68.62, D 9.28 deg.
  EXPECT_NEAR(j["total_nt"].get<double>(), 59492.006517, 1e-3);
  EXPECT_NEAR(j["inclination_deg"].get<double>(), -68.62, 0.005);
  EXPECT_NEAR(j["declination_deg"].get<double>(), 9.28, 0.005);
}

TEST(FieldCli, TextGivesTheFieldForCalibrateAndTheDateAsADay) {
  // 2025-07-02 is day 183 of 365: year 2025 + 182/365.
  const testing::ProgramRun r =
      RunMagcal("field --location 26,81,63 --date 2025-07-02");
  ASSERT_EQ(r.status, 0) << r.err;
  const EarthField f = WorldMagneticModel({26, 81, 63}, 2025 + 182.0 / 365.0);
  char want[64];
  std::snprintf(want, sizeof want, "--field %.4f --units uT", f.total_nt / 1e3);
  EXPECT_NE(r.out.find(want), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("2025-07-02"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("inclination"), std::string::npos);
}

TEST(FieldCli, WeakHorizontalFieldIsWarned) {
  const testing::ProgramRun r =
      RunMagcal("field --location 89,-121,28 --date 2025.0 --json -");
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["declination_zone"], "blackout");
  ASSERT_EQ(j["warning_codes"].size(), 1u);
  EXPECT_EQ(j["warning_codes"][0], "weak_horizontal_field");
}

TEST(FieldCli, UsageErrorsNameTheOptionAndExpectation) {
  struct Case {
    const char* args;
    const char* says;
  } cases[] = {
      {"field --location 48.1 --date 2026.0", "LAT,LON[,HEIGHT_KM]"},
      {"field --location 48.1,x --date 2026.0", "found '48.1,x'"},
      {"field --location 48,11,0,1 --date 2026.0", "LAT,LON[,HEIGHT_KM]"},
      {"field --location 91,0 --date 2026.0", "latitude 91"},
      {"field --location 48,11,900 --date 2026.0", "height 900"},
      {"field --location 48,11 --date 2031.0", "[2025.0, 2030.0)"},
      {"field --location 48,11 --date 2026-02-29", "2026-02-29 is not a date"},
      {"field --location 48,11 --date tomorrow", "YYYY-MM-DD"},
      {"field --date 2026.0", "--location"},
  };
  for (const Case& c : cases) {
    const testing::ProgramRun r = RunMagcal(c.args);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_TRUE(r.out.empty()) << c.args;
  }
}

TEST(FieldCli, WithoutADateTodaysIsTakenAndSaid) {
  const testing::ProgramRun r = RunMagcal("field --location 48,11 --json -");
  if (r.status == 2 &&
      r.err.find("outside the model's years") != std::string::npos) {
    GTEST_SKIP() << "today is outside WMM2025's years";
  }
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_NE(j["date"].get<std::string>().find("(today, UTC)"),
            std::string::npos);
}

}  // namespace
}  // namespace magcal
