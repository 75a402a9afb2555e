// Where and when the Earth's field is taken from the World Magnetic Model
// (magcal/geomagnetic.h): the --location and --date options of `field` and
// `calibrate`, and the field a calibration takes from them or from a
// flight log's GNSS fixes.
#ifndef MAGCAL_CLI_LOCATION_H_
#define MAGCAL_CLI_LOCATION_H_

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "magcal/flight_log.h"
#include "magcal/geomagnetic.h"
#include "magcal/units.h"
#include "magcal/warning.h"

namespace magcal::cli {

// LAT,LON[,HEIGHT_KM]; throws CLI::ValidationError naming `option` and what
// was expected.
GeoPosition ParseLocation(const std::string& text,
                          const std::string& option = "--location");
// YYYY-MM-DD or a decimal year; "" gives today's (UTC). *label: the date
// as given, or today's with "(today, UTC)". Throws CLI::ValidationError.
double ParseDate(const std::string& text, std::string* label,
                 const std::string& option = "--date");

// True where the model's refusal (WorldMagneticModel's
// std::invalid_argument, `what`) is of the year rather than the place.
bool IsYearError(const std::string& what);
// The model's field at a place and year the command line gave: a place or
// year outside the model is a CLI::ValidationError naming --location or
// --date.
EarthField ModelFieldAt(const GeoPosition& where, double year);

// The field a calibration takes from the model.
struct ModelField {
  bool used = false;
  double field = 0.0;   // F in the data's units, where used
  EarthField earth;     // the model's field, where used
  nlohmann::json json;  // the JSON's field_source; null: not consulted
  std::string text;     // the report's line; empty: not consulted
  std::vector<Warning> warnings;
};

// The model's field in `units` at --location (`location`) or
// else at the log's GNSS fixes (`gps`), on --date (`date`) or else on the
// fixes' UTC day or else today. Not consulted (json null) with --field
// (`field_given`) or where neither a location nor a 3-D fix is there.
// Throws CLI::ValidationError for a --location or --date that cannot be
// read or lies outside the model, and for --location on readings without
// units (raw); a log whose own date lies outside the model gets a warning
// (field_not_from_model) and no field.
ModelField FieldFromModel(const std::string& location, const std::string& date,
                          bool field_given, FieldUnits units,
                          const std::vector<GpsFix>& gps);

// The model's field_source and its warnings into a command's JSON (nothing
// where the model was not consulted).
void AddFieldSource(const ModelField& model, nlohmann::json* json);

// calibrate's and imu's --location and --date (into *location, *date).
void AddLocationOptions(CLI::App* cmd, std::string* location,
                        std::string* date);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_LOCATION_H_
