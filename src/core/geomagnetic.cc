// The World Magnetic Model through GeographicLib (magcal/geomagnetic.h).
#include "magcal/geomagnetic.h"

#include <GeographicLib/MagneticModel.hpp>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "internal/civil_time.h"
#include "internal/enum_table.h"

// The folders the build tells this file (CMakeLists.txt): where the model is
// installed, and the source tree's copy for a build that is not installed.
#ifndef MAGCAL_MAGNETIC_INSTALL_DIR
#define MAGCAL_MAGNETIC_INSTALL_DIR ""
#endif
#ifndef MAGCAL_MAGNETIC_SOURCE_DIR
#define MAGCAL_MAGNETIC_SOURCE_DIR ""
#endif

namespace magcal {
namespace {

constexpr const char* kModelName = "wmm2025";
// NOAA's validity in height (km) and the declination's zones (nT).
constexpr double kMinHeightKm = -1.0, kMaxHeightKm = 850.0;
constexpr double kBlackoutNt = 2000.0, kCautionNt = 6000.0;

constexpr internal::EnumName<DeclinationZone> kZoneNames[] = {
    {DeclinationZone::kNormal, "normal"},
    {DeclinationZone::kCaution, "caution"},
    {DeclinationZone::kBlackout, "blackout"},
};

bool HasModel(const std::string& dir) {
  if (dir.empty()) return false;
  std::ifstream f(dir + "/" + kModelName + ".wmm");
  return f.good();
}

struct Loaded {
  std::unique_ptr<GeographicLib::MagneticModel> model;
  std::string directory;
};

const Loaded& Model() {
  static std::once_flag once;
  static Loaded loaded;
  static std::string error;
  std::call_once(once, [] {
    std::vector<std::string> tried;
    const char* env = std::getenv("MAGCAL_MAGNETIC_PATH");
    if (env != nullptr && *env != '\0') {
      tried.emplace_back(env);
    } else {
      tried.emplace_back(MAGCAL_MAGNETIC_INSTALL_DIR);
      tried.emplace_back(MAGCAL_MAGNETIC_SOURCE_DIR);
    }
    std::string list, unreadable;
    for (const std::string& dir : tried) {
      if (dir.empty()) continue;
      list += (list.empty() ? "" : ", ") + dir;
      if (!HasModel(dir)) continue;
      try {
        loaded.model =
            std::make_unique<GeographicLib::MagneticModel>(kModelName, dir);
        loaded.directory = dir;
        return;
      } catch (const std::exception& e) {
        // The next folder may hold a good copy.
        unreadable += std::string("; ") + dir + ": " + e.what();
      }
    }
    error = std::string("the World Magnetic Model (") + kModelName +
            ".wmm and " + kModelName + ".wmm.cof) is in none of: " + list +
            " (set MAGCAL_MAGNETIC_PATH to the folder that holds it)" +
            unreadable;
  });
  if (!loaded.model) throw std::runtime_error(error);
  return loaded;
}

std::string Range(const char* what, double value, const char* range) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s %.10g is outside %s", what, value, range);
  return buf;
}

bool IsLeap(int y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }

}  // namespace

const char* ToString(DeclinationZone zone) {
  return internal::NameOf(zone, kZoneNames);
}

MagneticModelInfo WorldMagneticModelInfo() {
  const Loaded& m = Model();
  MagneticModelInfo info;
  info.name = m.model->MagneticModelName();
  info.description = m.model->Description();
  info.release_date = m.model->DateTime();
  info.directory = m.directory;
  info.min_year = m.model->MinTime();
  info.max_year = m.model->MaxTime();
  return info;
}

EarthField WorldMagneticModel(const GeoPosition& where, double year) {
  if (!(where.latitude_deg >= -90.0 && where.latitude_deg <= 90.0)) {
    throw std::invalid_argument(
        Range("latitude", where.latitude_deg, "[-90, 90] deg"));
  }
  if (!std::isfinite(where.longitude_deg)) {
    throw std::invalid_argument("longitude must be finite");
  }
  if (!(where.height_km >= kMinHeightKm && where.height_km <= kMaxHeightKm)) {
    throw std::invalid_argument(
        Range("height", where.height_km,
              "the model's -1 to 850 km above the WGS84 ellipsoid"));
  }
  const Loaded& m = Model();
  const double t0 = m.model->MinTime(), t1 = m.model->MaxTime();
  if (!(year >= t0 && year < t1)) {
    char range[128];
    std::snprintf(range, sizeof range, "the model's years [%.1f, %.1f) (%s)",
                  t0, t1, kModelName);
    throw std::invalid_argument(Range("year", year, range));
  }
  // GeographicLib: east, north, up and their rates.
  double bx, by, bz, bxt, byt, bzt;
  (*m.model)(year, where.latitude_deg, where.longitude_deg,
             where.height_km * 1000.0, bx, by, bz, bxt, byt, bzt);
  EarthField f;
  f.north_nt = by;
  f.east_nt = bx;
  f.down_nt = -bz;
  f.north_nt_per_year = byt;
  f.east_nt_per_year = bxt;
  f.down_nt_per_year = -bzt;
  double h, total, d, i, ht, ft, dt, it;
  GeographicLib::MagneticModel::FieldComponents(bx, by, bz, bxt, byt, bzt, h,
                                                total, d, i, ht, ft, dt, it);
  f.horizontal_nt = h;
  f.total_nt = total;
  f.declination_deg = d;
  f.inclination_deg = i;
  f.horizontal_nt_per_year = ht;
  f.total_nt_per_year = ft;
  f.declination_deg_per_year = dt;
  f.inclination_deg_per_year = it;
  f.zone = h < kBlackoutNt  ? DeclinationZone::kBlackout
           : h < kCautionNt ? DeclinationZone::kCaution
                            : DeclinationZone::kNormal;
  return f;
}

double DecimalYear(int year, int month, int day) {
  static constexpr int kDays[] = {31, 28, 31, 30, 31, 30,
                                  31, 31, 30, 31, 30, 31};
  if (month < 1 || month > 12 || day < 1 ||
      day > kDays[month - 1] + (month == 2 && IsLeap(year) ? 1 : 0)) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%04d-%02d-%02d is not a date", year, month,
                  day);
    throw std::invalid_argument(buf);
  }
  int day_of_year = day;
  for (int k = 1; k < month; ++k)
    day_of_year += kDays[k - 1] + (k == 2 && IsLeap(year) ? 1 : 0);
  const double days = IsLeap(year) ? 366.0 : 365.0;
  return year + (day_of_year - 1) / days;
}

double DecimalYearOfUnixTime(double seconds) {
  // Beyond a million years either way (or not finite): no date.
  if (!(std::abs(seconds) < 3.2e13)) return std::nan("");
  const double days = std::floor(seconds / 86400.0);
  const internal::CivilDate d =
      internal::CivilFromDays(static_cast<std::int64_t>(days));
  const std::int64_t jan1 = internal::DaysFromCivil(d.year, 1, 1);
  const double in_year = IsLeap(static_cast<int>(d.year)) ? 366.0 : 365.0;
  return static_cast<double>(d.year) +
         (seconds / 86400.0 - static_cast<double>(jan1)) / in_year;
}

double UnixTimeOfDecimalYear(double year) {
  if (!(std::abs(year) < 1e6)) return std::nan("");
  const double y = std::floor(year);
  const std::int64_t jan1 =
      internal::DaysFromCivil(static_cast<std::int64_t>(y), 1, 1);
  const double in_year = IsLeap(static_cast<int>(y)) ? 366.0 : 365.0;
  return (static_cast<double>(jan1) + (year - y) * in_year) * 86400.0;
}

}  // namespace magcal
