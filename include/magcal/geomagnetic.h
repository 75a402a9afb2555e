// The Earth's main field at a place and time from the World Magnetic Model
// (WMM2025 of NOAA's NCEI and the British Geological Survey), evaluated by
// GeographicLib's MagneticModel. The coefficients ship with magcal
// (data/magnetic: NOAA's WMM.COF, public domain, and its conversion to
// GeographicLib's format by scripts/wmm_to_geographiclib.py). What a
// calibration needs from it: the field's magnitude F (the norm fit's
// --field), its inclination (the joint fit's dip) and its declination
// (magnetic to true heading). The model is the main field only: local
// anomalies of the crust and the vehicle's own field are not in it.
#ifndef MAGCAL_GEOMAGNETIC_H_
#define MAGCAL_GEOMAGNETIC_H_

#include <string>

namespace magcal {

// A place: geodetic latitude and longitude on WGS84 (deg) and the height
// above the ellipsoid (km).
struct GeoPosition {
  double latitude_deg = 0.0;
  double longitude_deg = 0.0;
  double height_km = 0.0;
};

// Where the horizontal field is weak, the declination is unreliable: NOAA's
// blackout zone (H below 2000 nT, near the magnetic poles) and its caution
// zone (2000 to 6000 nT).
enum class DeclinationZone { kNormal, kCaution, kBlackout };
const char* ToString(DeclinationZone zone);  // "normal", "caution", "blackout"

struct EarthField {
  // North (X), east (Y) and down (Z) components, the horizontal intensity H
  // and the total F, nT.
  double north_nt = 0.0, east_nt = 0.0, down_nt = 0.0;
  double horizontal_nt = 0.0, total_nt = 0.0;
  // The inclination (dip, positive below the horizontal) and the
  // declination (positive east of true north), deg.
  double inclination_deg = 0.0, declination_deg = 0.0;
  // Their secular variation, per year.
  double north_nt_per_year = 0.0, east_nt_per_year = 0.0,
         down_nt_per_year = 0.0, horizontal_nt_per_year = 0.0,
         total_nt_per_year = 0.0, inclination_deg_per_year = 0.0,
         declination_deg_per_year = 0.0;
  DeclinationZone zone = DeclinationZone::kNormal;
};

// The model's name ("wmm2025"), its description, release date, the years it
// is valid for ([min_year, max_year)) and the folder it was read from.
struct MagneticModelInfo {
  std::string name, description, release_date, directory;
  double min_year = 0.0, max_year = 0.0;
};

// The field at `where` at the decimal year `year` (2025.5: 2 July 2025).
// Throws std::invalid_argument, saying which and the range, for a latitude
// outside [-90, 90], a longitude that is not finite, a height outside the
// model's -1 to 850 km, or a year outside [min_year, max_year); throws
// std::runtime_error naming the folders tried where the model's files
// cannot be read. The folder: the environment's MAGCAL_MAGNETIC_PATH where
// set, else the installed share/magcal/magnetic, else the source tree's
// data/magnetic. Thread-safe (the model is read once).
EarthField WorldMagneticModel(const GeoPosition& where, double year);
MagneticModelInfo WorldMagneticModelInfo();

// NOAA's decimal year of a calendar date: year + (day of the year - 1) /
// (days in the year), so 2025-01-01 is 2025.0 and 2028-07-02 is 2028.5.
// Throws std::invalid_argument for a date that does not exist.
double DecimalYear(int year, int month, int day);
// The decimal year of a UTC time given as seconds since 1970-01-01 (Unix
// time): NOAA's convention with the time of day, year + (day of the year - 1
// + the day's fraction) / (days in the year).
double DecimalYearOfUnixTime(double seconds);
// Its inverse (for writers of logs): the Unix time of a decimal year.
double UnixTimeOfDecimalYear(double year);

}  // namespace magcal

#endif  // MAGCAL_GEOMAGNETIC_H_
