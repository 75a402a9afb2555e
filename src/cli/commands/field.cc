// magcal field --location LAT,LON[,HEIGHT_KM] [--date YYYY-MM-DD|YEAR]
//   [--json OUT|-]: the Earth's field there from the World Magnetic Model.
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli/commands/commands.h"
#include "cli/io.h"
#include "cli/location.h"
#include "internal/text_format.h"
#include "magcal/geomagnetic.h"
#include "magcal/warning.h"

namespace magcal::cli {
namespace {

struct FieldArgs {
  std::string location;
  std::string date;
  std::string json_path;
  bool quiet = false;
};

std::string Report(const EarthField& f, const MagneticModelInfo& info,
                   const GeoPosition& p, double year,
                   const std::string& date_label,
                   const std::vector<Warning>& warnings) {
  std::ostringstream out;
  out << "magcal field: " << info.description << " (" << info.name
      << ", released " << info.release_date << ")\n";
  out << internal::Format(
      "  at %.6g deg %s, %.6g deg %s, %.6g km above the WGS84 "
      "ellipsoid; %s (year %.4f)\n",
      std::abs(p.latitude_deg), p.latitude_deg < 0.0 ? "S" : "N",
      std::abs(p.longitude_deg), p.longitude_deg < 0.0 ? "W" : "E", p.height_km,
      date_label.c_str(), year);
  out << internal::Format(
      "  F  total        %10.1f nT   (%.4f uT, %.5f gauss)\n", f.total_nt,
      f.total_nt / 1e3, f.total_nt / 1e5);
  out << internal::Format("  H  horizontal   %10.1f nT\n", f.horizontal_nt);
  out << internal::Format("  X  north        %10.1f nT\n", f.north_nt);
  out << internal::Format("  Y  east         %10.1f nT\n", f.east_nt);
  out << internal::Format("  Z  down         %10.1f nT\n", f.down_nt);
  out << internal::Format(
      "  I  inclination  %10.2f deg (the dip: below the horizontal "
      "where positive)\n",
      f.inclination_deg);
  out << internal::Format(
      "  D  declination  %10.2f deg (%s of true north: true heading = "
      "magnetic heading + D)\n",
      f.declination_deg, f.declination_deg < 0.0 ? "west" : "east");
  out << internal::Format("  a year: F %+.1f nT, I %+.3f deg, D %+.3f deg\n",
                          f.total_nt_per_year, f.inclination_deg_per_year,
                          f.declination_deg_per_year);
  out << internal::Format(
      "  for calibrate: --field %.4f --units uT (the model's main "
      "field; local anomalies are not in it)\n",
      f.total_nt / 1e3);
  for (const Warning& w : warnings) out << "  warning: " << w.message << "\n";
  return out.str();
}

nlohmann::json FieldJson(const EarthField& f, const MagneticModelInfo& info,
                         const GeoPosition& p, double year,
                         const std::string& date_label) {
  nlohmann::json j;
  j["model"] = info.name;
  j["model_release_date"] = info.release_date;
  j["latitude_deg"] = p.latitude_deg;
  j["longitude_deg"] = p.longitude_deg;
  j["height_km"] = p.height_km;
  j["date"] = date_label;
  j["year"] = year;
  j["total_nt"] = f.total_nt;
  j["horizontal_nt"] = f.horizontal_nt;
  j["north_nt"] = f.north_nt;
  j["east_nt"] = f.east_nt;
  j["down_nt"] = f.down_nt;
  j["inclination_deg"] = f.inclination_deg;
  j["declination_deg"] = f.declination_deg;
  j["declination_zone"] = ToString(f.zone);
  j["per_year"] = {{"total_nt", f.total_nt_per_year},
                   {"horizontal_nt", f.horizontal_nt_per_year},
                   {"north_nt", f.north_nt_per_year},
                   {"east_nt", f.east_nt_per_year},
                   {"down_nt", f.down_nt_per_year},
                   {"inclination_deg", f.inclination_deg_per_year},
                   {"declination_deg", f.declination_deg_per_year}};
  return j;
}

void AddFieldOptions(CLI::App* cmd, FieldArgs* args) {
  cmd->add_option("--location", args->location,
                  "LAT,LON[,HEIGHT_KM]: geodetic latitude and longitude "
                  "(deg, WGS84; south and west negative) and the height above "
                  "the ellipsoid (km, default 0)")
      ->required()
      ->allow_extra_args(false);
  cmd->add_option("--date", args->date,
                  "YYYY-MM-DD or a decimal year (2026.5); default today (UTC)");
  AddJsonOption(cmd, &args->json_path);
  cmd->add_flag("-q,--quiet", args->quiet, "Do not print the field");
}

int RunField(const FieldArgs& args) {
  const GeoPosition where = ParseLocation(args.location);
  std::string date_label;
  const double year = ParseDate(args.date, &date_label);
  const MagneticModelInfo info = WorldMagneticModelInfo();
  const EarthField f = ModelFieldAt(where, year);
  std::vector<Warning> warnings;
  if (f.zone != DeclinationZone::kNormal) {
    warnings.push_back(
        {WarningCode::kWeakHorizontalField,
         internal::Format(
             "the horizontal field is %.0f nT, in NOAA's %s zone (below %s "
             "nT): the declination is unreliable here, and a compass's "
             "heading with it",
             f.horizontal_nt, ToString(f.zone),
             f.zone == DeclinationZone::kBlackout ? "2000" : "6000")});
  }
  nlohmann::json j = FieldJson(f, info, where, year, date_label);
  AppendWarnings(warnings, &j);
  WriteResults(args.json_path, j, args.quiet,
               Report(f, info, where, year, date_label, warnings));
  return 0;
}

}  // namespace

Runner AddFieldCommand(CLI::App& app) {
  return AddCommand<FieldArgs>(
      app, "field",
      "The Earth's field at a place and date from the World Magnetic Model "
      "(WMM2025): total intensity, inclination (dip), declination, north, "
      "east and down components",
      AddFieldOptions, RunField);
}

}  // namespace magcal::cli
