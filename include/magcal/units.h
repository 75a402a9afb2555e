// Angle units: the one definition of pi and of the degree-radian factors.
#ifndef MAGCAL_UNITS_H_
#define MAGCAL_UNITS_H_

namespace magcal {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegToRad = kPi / 180.0;
inline constexpr double kRadToDeg = 180.0 / kPi;

}  // namespace magcal

#endif  // MAGCAL_UNITS_H_
