// The World Magnetic Model (magcal/geomagnetic.h) against NOAA's own test
// values of WMM2025 (data/magnetic/WMM2025_TestValues.txt, all 100 points:
// 2025.0 to 2029.5, heights 0 to 98 km, latitudes -87 to 89 deg).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "magcal/geomagnetic.h"

namespace magcal {
namespace {

// One row of the test values: year, height km, latitude, longitude, D, I
// (deg), H, X, Y, Z, F (nT), then the rates dD/dt, dI/dt (deg/year), dH/dt,
// dX/dt, dY/dt, dZ/dt, dF/dt (nT/year).
std::vector<std::vector<double>> TestValues() {
  std::ifstream in(std::string(MAGCAL_MAGNETIC_DATA_DIR) +
                   "/WMM2025_TestValues.txt");
  std::vector<std::vector<double>> rows;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::vector<double> row;
    for (double x; fields >> x;) row.push_back(x);
    rows.push_back(row);
  }
  return rows;
}

double AngleDiff(double a, double b) { return std::remainder(a - b, 360.0); }

TEST(WorldMagneticModel, NoaasHundredTestValues) {
  const std::vector<std::vector<double>> rows = TestValues();
  ASSERT_EQ(rows.size(), 100u);
  // The angles are printed to 0.01 deg: within half of that (the rounding;
  // 1e-9 for the binary noise of the comparison). The intensities are printed
  // to 1e-6 nT, beyond what the double-precision evaluation of a degree-12
  // series reproduces across implementations: GeographicLib's and NOAA's
  // agree to 7e-4 nT (1e-8 of the field) in X and H; 1e-3 nT here. The rates
  // to 2e-6 (the printed 1e-6 and its rounding).
  const double kAngle = 0.005 + 1e-9, kIntensity = 1e-3, kRate = 2e-6;
  for (const std::vector<double>& v : rows) {
    ASSERT_EQ(v.size(), 18u);
    const EarthField f = WorldMagneticModel({v[2], v[3], v[1]}, v[0]);
    const std::string at = "year " + std::to_string(v[0]) + " lat " +
                           std::to_string(v[2]) + " lon " +
                           std::to_string(v[3]);
    EXPECT_LE(std::abs(AngleDiff(f.declination_deg, v[4])), kAngle) << at;
    EXPECT_LE(std::abs(f.inclination_deg - v[5]), kAngle) << at;
    EXPECT_NEAR(f.horizontal_nt, v[6], kIntensity) << at;
    EXPECT_NEAR(f.north_nt, v[7], kIntensity) << at;
    EXPECT_NEAR(f.east_nt, v[8], kIntensity) << at;
    EXPECT_NEAR(f.down_nt, v[9], kIntensity) << at;
    EXPECT_NEAR(f.total_nt, v[10], kIntensity) << at;
    EXPECT_NEAR(f.declination_deg_per_year, v[11], kRate) << at;
    EXPECT_NEAR(f.inclination_deg_per_year, v[12], kRate) << at;
    EXPECT_NEAR(f.horizontal_nt_per_year, v[13], kRate) << at;
    EXPECT_NEAR(f.north_nt_per_year, v[14], kRate) << at;
    EXPECT_NEAR(f.east_nt_per_year, v[15], kRate) << at;
    EXPECT_NEAR(f.down_nt_per_year, v[16], kRate) << at;
    EXPECT_NEAR(f.total_nt_per_year, v[17], kRate) << at;
    // The components make the magnitudes and angles.
    EXPECT_NEAR(std::hypot(f.north_nt, f.east_nt), f.horizontal_nt, 1e-6);
    EXPECT_NEAR(std::hypot(f.horizontal_nt, f.down_nt), f.total_nt, 1e-6);
  }
}

TEST(WorldMagneticModel, TheZonesOfAWeakHorizontalField) {
  // NOAA's test point at 89 N 121 W has H = 1504 nT (blackout); 80 N 96 W
  // 2164 nT (caution); 43 N 93 E 24301 nT.
  EXPECT_EQ(WorldMagneticModel({89, -121, 28}, 2025.0).zone,
            DeclinationZone::kBlackout);
  EXPECT_EQ(WorldMagneticModel({80, -96, 48}, 2025.0).zone,
            DeclinationZone::kCaution);
  EXPECT_EQ(WorldMagneticModel({43, 93, 65}, 2025.0).zone,
            DeclinationZone::kNormal);
  EXPECT_STREQ(ToString(DeclinationZone::kBlackout), "blackout");
}

TEST(WorldMagneticModel, OutsideTheModelIsRefusedWithTheRange) {
  auto message = [](const GeoPosition& p, double year) {
    try {
      WorldMagneticModel(p, year);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  EXPECT_NE(message({48, 11, 0}, 2030.0).find("[2025.0, 2030.0)"),
            std::string::npos);
  EXPECT_NE(message({48, 11, 0}, 2024.99).find("year 2024.99"),
            std::string::npos);
  EXPECT_NE(message({90.5, 11, 0}, 2026.0).find("latitude 90.5"),
            std::string::npos);
  EXPECT_NE(message({48, NAN, 0}, 2026.0).find("longitude"), std::string::npos);
  EXPECT_NE(message({48, 11, 851}, 2026.0).find("height 851"),
            std::string::npos);
  EXPECT_NE(message({48, 11, -1.5}, 2026.0).find("height -1.5"),
            std::string::npos);
  // The edges of the model are inside it.
  EXPECT_NO_THROW(WorldMagneticModel({-90, 0, -1}, 2025.0));
  EXPECT_NO_THROW(WorldMagneticModel({90, 360, 850}, 2029.999));
}

TEST(WorldMagneticModel, InfoNamesTheModelAndItsYears) {
  const MagneticModelInfo info = WorldMagneticModelInfo();
  EXPECT_EQ(info.name, "wmm2025");
  EXPECT_EQ(info.release_date, "2024-11-13");
  EXPECT_EQ(info.min_year, 2025.0);
  EXPECT_EQ(info.max_year, 2030.0);
  EXPECT_FALSE(info.directory.empty());
}

TEST(DecimalYear, NoaasConventionDayOfYearOverDaysInYear) {
  EXPECT_EQ(DecimalYear(2025, 1, 1), 2025.0);
  // 2028 is a leap year: 2 July is day 184, (184 - 1) / 366 = 0.5.
  EXPECT_EQ(DecimalYear(2028, 7, 2), 2028.5);
  // 2026: 2 July is day 183, 182 / 365.
  EXPECT_DOUBLE_EQ(DecimalYear(2026, 7, 2), 2026.0 + 182.0 / 365.0);
  EXPECT_DOUBLE_EQ(DecimalYear(2027, 12, 31), 2027.0 + 364.0 / 365.0);
  EXPECT_NO_THROW(DecimalYear(2028, 2, 29));
  EXPECT_THROW(DecimalYear(2027, 2, 29), std::invalid_argument);
  EXPECT_THROW(DecimalYear(2100, 2, 29), std::invalid_argument);
  EXPECT_THROW(DecimalYear(2026, 13, 1), std::invalid_argument);
  EXPECT_THROW(DecimalYear(2026, 4, 31), std::invalid_argument);
}

}  // namespace
}  // namespace magcal
