// The --location and --date options and the field from the World Magnetic
// Model (cli/location.h).
#include "cli/location.h"

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <sstream>
#include <stdexcept>

#include "cli/io.h"
#include "internal/text_format.h"
#include "magcal/units.h"

namespace magcal::cli {
namespace {

// A whole number or a decimal, nothing else; false otherwise.
bool ParseNumber(const std::string& text, double* value) {
  if (text.empty()) return false;
  char* end = nullptr;
  errno = 0;
  *value = std::strtod(text.c_str(), &end);
  return errno == 0 && end == text.c_str() + text.size() &&
         std::isfinite(*value);
}

std::string PlaceText(const GeoPosition& p) {
  return internal::Format(
      "%.6g deg %s, %.6g deg %s, %.4g km", std::abs(p.latitude_deg),
      p.latitude_deg < 0.0 ? "S" : "N", std::abs(p.longitude_deg),
      p.longitude_deg < 0.0 ? "W" : "E", p.height_km);
}

}  // namespace

GeoPosition ParseLocation(const std::string& text, const std::string& option) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(text);
  while (std::getline(in, part, ',')) parts.push_back(part);
  if (!text.empty() && text.back() == ',') parts.emplace_back();
  GeoPosition p;
  if (parts.size() < 2 || parts.size() > 3 ||
      !ParseNumber(parts[0], &p.latitude_deg) ||
      !ParseNumber(parts[1], &p.longitude_deg) ||
      (parts.size() == 3 && !ParseNumber(parts[2], &p.height_km))) {
    throw CLI::ValidationError(
        option,
        "expected LAT,LON[,HEIGHT_KM] (deg, deg, km above the WGS84 "
        "ellipsoid, e.g. 48.14,11.58,0.52), found '" +
            text + "'");
  }
  return p;
}

double ParseDate(const std::string& text, std::string* label,
                 const std::string& option) {
  int y = 0, m = 0, d = 0;
  char tail = 0;
  if (text.empty()) {
    const std::time_t now =
        std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
    std::tm utc{};
    gmtime_r(&now, &utc);
    y = utc.tm_year + 1900;
    m = utc.tm_mon + 1;
    d = utc.tm_mday;
    *label = internal::Format("%04d-%02d-%02d (today, UTC)", y, m, d);
    return DecimalYear(y, m, d);
  }
  *label = text;
  if (text.size() == 10 &&
      std::sscanf(text.c_str(), "%4d-%2d-%2d%c", &y, &m, &d, &tail) == 3) {
    try {
      return DecimalYear(y, m, d);
    } catch (const std::invalid_argument& e) {
      throw CLI::ValidationError(option, e.what());
    }
  }
  double year = 0.0;
  if (ParseNumber(text, &year)) return year;
  throw CLI::ValidationError(
      option,
      "expected YYYY-MM-DD or a decimal year (2026.5), found '" + text + "'");
}

bool IsYearError(const std::string& what) { return what.rfind("year", 0) == 0; }

EarthField ModelFieldAt(const GeoPosition& where, double year) {
  try {
    return WorldMagneticModel(where, year);
  } catch (const std::invalid_argument& e) {
    throw CLI::ValidationError(IsYearError(e.what()) ? "--date" : "--location",
                               e.what());
  }
}

ModelField FieldFromModel(const std::string& location, const std::string& date,
                          bool field_given, FieldUnits units,
                          const std::vector<GpsFix>& gps) {
  ModelField m;
  if (field_given) return m;  // --field overrides the model
  GeoPosition where;
  std::string where_from, when_label;
  double year = 0.0;
  std::size_t fixes = 0;
  bool ellipsoid = false;
  double gps_year = std::nan("");
  if (!location.empty()) {
    where = ParseLocation(location);
    where_from = "--location";
  } else if (LogPosition(gps, &where, &gps_year, &fixes, &ellipsoid)) {
    where_from = "gps";
  } else {
    if (!date.empty()) {
      throw CLI::ValidationError(
          "--date",
          "needs a place for the model's field: --location, or a "
          "log with GPS fixes (this input has none)");
    }
    return m;
  }
  std::string when_from;
  if (!date.empty()) {
    year = ParseDate(date, &when_label);
    when_from = "--date";
  } else if (where_from == "gps" && std::isfinite(gps_year)) {
    year = gps_year;
    when_label = internal::Format("%.4f (the first fix's UTC time)", year);
    when_from = "gps";
  } else {
    year = ParseDate("", &when_label);
    when_from = "today";
  }
  const double gauss_per_unit = GaussPerUnit(units);
  if (!(gauss_per_unit > 0.0)) {
    throw CLI::ValidationError(
        "--location",
        "needs --units: the readings' units give the model's "
        "field in them (the file's are not known)");
  }
  m.json = {{"from", "world_magnetic_model"},
            {"position_from", where_from},
            {"latitude_deg", where.latitude_deg},
            {"longitude_deg", where.longitude_deg},
            {"height_km", where.height_km},
            {"date_from", when_from},
            {"year", year}};
  if (where_from == "gps") {
    m.json["fixes"] = fixes;
    m.json["height_above"] = ellipsoid ? "ellipsoid" : "mean_sea_level";
  }
  try {
    m.earth = WorldMagneticModel(where, year);
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    const bool year_error = IsYearError(what);
    // What the user typed is a usage error; the log's own place or date a
    // warning.
    // (Today's date outside the model is not the user's doing either.)
    const bool from_user =
        year_error ? when_from == "--date" : where_from != "gps";
    if (from_user) {
      throw CLI::ValidationError(year_error ? "--date" : "--location", what);
    }
    m.json["from"] = nullptr;
    m.json["reason"] = what;
    m.warnings.push_back(
        {WarningCode::kFieldNotFromModel,
         (where_from == "gps" ? "the log's GPS puts it at "
                              : std::string("--location puts it at ")) +
             PlaceText(where) + " on " + when_label + ", but " + what +
             ": the field is not taken from the model (F = 1, relative); "
             "give --field F" +
             (year_error ? ", or --date YYYY-MM-DD to evaluate the model on "
                           "another day"
                         : ", or --location")});
    m.text = "field: " + m.warnings.back().message;
    return m;
  }
  m.used = true;
  m.field = m.earth.total_nt * 1e-5 / gauss_per_unit;
  m.json["total_nt"] = m.earth.total_nt;
  m.json["inclination_deg"] = m.earth.inclination_deg;
  m.json["declination_deg"] = m.earth.declination_deg;
  m.json["declination_zone"] = ToString(m.earth.zone);
  m.json["field"] = m.field;
  m.json["units"] = ToString(units);
  m.text = internal::Format(
      "field: F = %.6g %s from the World Magnetic Model (WMM2025) at %s (%s), "
      "%s: inclination %.2f deg, declination %.2f deg",
      m.field, ToString(units), PlaceText(where).c_str(),
      where_from == "gps"
          ? (fixes == 1 ? std::string("the log's GPS, its one 3-D fix")
                        : internal::Format(
                              "the log's GPS, median of %zu 3-D fixes", fixes))
                .c_str()
          : "--location",
      when_label.c_str(), m.earth.inclination_deg, m.earth.declination_deg);
  return m;
}

void AddFieldSource(const ModelField& model, nlohmann::json* json) {
  if (model.json.is_null()) return;
  (*json)["field_source"] = model.json;
  AppendWarnings(model.warnings, json);
}

void AddLocationOptions(CLI::App* cmd, std::string* location,
                        std::string* date) {
  cmd->add_option("--location", *location,
                  "LAT,LON[,HEIGHT_KM]: take the field F from the World "
                  "Magnetic Model there (deg, WGS84, km above the ellipsoid; "
                  "a log's GPS gives it where this is not given; --field "
                  "overrides)");
  cmd->add_option("--date", *date,
                  "YYYY-MM-DD or a decimal year for the model's field "
                  "(default: the log's GPS time, else today)");
}

}  // namespace magcal::cli
