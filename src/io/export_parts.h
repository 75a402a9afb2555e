// The parts of the firmware export (magcal/firmware_export.h) that its
// files share: the numbers' text, which formats are symmetric, and the
// joint fit's accelerometer and dropped rotation.
#ifndef MAGCAL_IO_EXPORT_PARTS_H_
#define MAGCAL_IO_EXPORT_PARTS_H_

#include <Eigen/Core>
#include <cstdio>
#include <string>

#include "magcal/firmware_export.h"

namespace magcal::internal {

// Nine significant digits: a float round-trips (the consumers store float).
inline std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}
// Seventeen for the double formats (JSON, MATLAB).
inline std::string Num17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

inline bool NeedsSymmetric(ExportFormat f) {
  return f == ExportFormat::kPx4 || f == ExportFormat::kArduPilot;
}

// The largest heading error (deg) over headings 0-359 of a level body whose
// field is turned by q^T (the exported field q^T B), under the dip.
double LevelHeadingError(const Eigen::Matrix3d& q, double dip_deg);

// The accelerometer's part of the file into r (ExportInput::
// has_accelerometer): the firmware's per-axis offset and scale in m/s^2
// with the tilt error the cross-axis terms leave, or M_a and o_a of the
// readings as recorded. Throws std::invalid_argument for PX4 and ArduPilot
// with accel_axes other than the identity.
void ExportAccelerometer(const ExportInput& in, const ExportOptions& o,
                         ExportResult* r);

// The lines of ExportInput::has_current_compensation in o.format's file
// (PX4 CAL_MAGn_*COMP and CAL_MAG_COMP_TYP, ArduPilot COMPASS_MOT* and
// COMPASS_MOTCT, MATLAB k_current, C magcal_current_per_amp, the JSON's
// current_per_amp member); empty without.
std::string CurrentCompensationLines(const ExportInput& in,
                                     const ExportOptions& o,
                                     const ExportResult& r);

}  // namespace magcal::internal

#endif  // MAGCAL_IO_EXPORT_PARTS_H_
