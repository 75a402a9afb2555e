// Units: the one definition of pi and of the degree-radian factors, and the
// units of the magnetic field a recording can be in.
#ifndef MAGCAL_UNITS_H_
#define MAGCAL_UNITS_H_

#include <string>

namespace magcal {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegToRad = kPi / 180.0;
inline constexpr double kRadToDeg = 180.0 / kPi;
// Standard gravity (m/s^2), for accelerometer readings in g.
inline constexpr double kStandardGravity = 9.80665;

// The units of a recording's field readings: from a column-name suffix
// (bx_ut, mag_x_gauss; ReadCsv), the log format (PX4 gauss, ArduPilot
// milligauss) or the user (--units). kRaw: not known (counts, or units
// nobody said). They are shown in reports and converted by the firmware
// export (magcal/firmware_export.h); no estimator depends on them.
enum class FieldUnits { kRaw, kGauss, kMilligauss, kMicrotesla, kNanotesla };

// "raw", "gauss", "mG", "uT", "nT".
const char* ToString(FieldUnits units);
// Accepts the names above and the column suffixes, in any case: raw,
// gauss (or g), mg (milligauss), ut, nt. False (and *units untouched) for
// any other text.
bool FieldUnitsFromString(const std::string& text, FieldUnits* units);
// Gauss per unit: 1, 1e-3, 1e-2 (1 uT = 10 mG), 1e-5; 0 for kRaw.
double GaussPerUnit(FieldUnits units);

}  // namespace magcal

#endif  // MAGCAL_UNITS_H_
