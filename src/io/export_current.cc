// The current compensation's lines of the firmware export
// (ExportInput::has_current_compensation, magcal/current_compensation.h).
#include <sstream>
#include <string>

#include "io/export_parts.h"

namespace magcal::internal {

std::string CurrentCompensationLines(const ExportInput& in,
                                     const ExportOptions& o,
                                     const ExportResult& r) {
  if (!in.has_current_compensation) return "";
  const Eigen::Vector3d k = r.units_factor * in.current_per_amp;
  const char axes[3] = {'X', 'Y', 'Z'};
  std::ostringstream out;
  switch (o.format) {
    case ExportFormat::kPx4: {
      // Magnetometer::Correct: S ((b + P comp) - offset), P the current in
      // kA (VehicleMagnetometer::UpdatePowerCompensation, battery 0).
      const std::string ids = std::to_string(o.system_id) + "\t" +
                              std::to_string(o.component_id) + "\t";
      const std::string p = "CAL_MAG" + std::to_string(o.instance) + "_";
      for (int j = 0; j < 3; ++j) {
        out << ids << p << axes[j] << "COMP\t" << Num(-1e3 * k(j)) << "\t9\n";
      }
      out << ids << "CAL_MAG_COMP_TYP\t" << in.current_compensation_type
          << "\t6\n";
      break;
    }
    case ExportFormat::kArduPilot: {
      // correct_field: D (raw + OFS) + mot I, mot in mG/A (COMPASS_MOTCT 2:
      // the battery's current).
      const std::string n =
          o.instance == 0 ? "" : std::to_string(o.instance + 1);
      const Eigen::Vector3d mot = -(r.calibration.matrix * k);
      for (int j = 0; j < 3; ++j)
        out << "COMPASS_MOT" << n << "_" << axes[j] << "," << Num(mot(j))
            << "\n";
      out << "COMPASS_MOTCT," << in.current_compensation_type << "\n";
      break;
    }
    case ExportFormat::kMatlab:
      out << "% the battery current's field, readings' units per A: C = (D - "
             "I * k_current - b) * A, I the current (A)\n"
          << "k_current = [" << Num17(k(0)) << " " << Num17(k(1)) << " "
          << Num17(k(2)) << "];\n";
      break;
    case ExportFormat::kC:
      out << "/* the battery current's field, readings' units per A: raw[j] "
             "-= magcal_current_per_amp[j] * current before the above */\n"
          << "static const float magcal_current_per_amp[3] = {" << Num(k(0))
          << "f, " << Num(k(1)) << "f, " << Num(k(2)) << "f};\n";
      break;
    case ExportFormat::kJson:
      out << "  \"current_per_amp\": [" << Num17(k(0)) << ", " << Num17(k(1))
          << ", " << Num17(k(2)) << "],\n";
      break;
  }
  return out.str();
}

}  // namespace magcal::internal
