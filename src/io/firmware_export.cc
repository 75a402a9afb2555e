// The firmware export of magcal/firmware_export.h.
#include "magcal/firmware_export.h"

#include <cmath>
#include <limits>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include <Eigen/LU>

namespace magcal {
namespace {

// Nine significant digits: a float round-trips (the consumers store float).
std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}
// Seventeen for the double formats (JSON, MATLAB).
std::string Num17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

bool NeedsSymmetric(ExportFormat f) {
  return f == ExportFormat::kPx4 || f == ExportFormat::kArduPilot;
}

// The lines every file opens with, after the comment marker `c`.
std::string Preamble(const ExportInput& in, const ExportResult& r,
                     const std::string& c, const std::string& apply) {
  std::ostringstream out;
  out << c << " magcal calibration"
      << (in.source.empty() ? "" : " of " + in.source)
      << (in.method.empty() ? "" : ", estimator " + in.method) << "\n";
  out << c << " apply: " << apply << "\n";
  out << c << " readings in " << ToString(in.units);
  if (in.field_given) {
    out << "; the calibrated field has magnitude " << Num(in.field_magnitude)
        << " " << ToString(in.units) << " (--field)";
  } else {
    out << "; no field magnitude was given: the matrix is scaled to det 1 "
           "(factor " << Num(r.scale) << "), the calibrated field keeps the "
           "sensor's mean scale";
  }
  out << "\n";
  if (r.dropped_rotation_deg > 0.0) {
    out << c << " the symmetric form rotates the calibrated field by "
        << Num(r.dropped_rotation_deg) << " deg against magcal's M"
        << (in.keeps_rotation ? " (the fixture rotation of the known-angle "
                                "fit, lost)"
                              : " (the norm fit does not determine it)")
        << "\n";
  }
  for (const Warning& w : r.warnings)
    out << c << " WARNING: " << w.message << "\n";
  return out.str();
}

std::string Px4File(const ExportInput& in, const ExportOptions& o,
                    const ExportResult& r) {
  // QGroundControl's parameter file: tab-separated vehicle id, component id,
  // name, value, MAVLink type (9 = MAV_PARAM_TYPE_REAL32).
  std::ostringstream out;
  out << "# Onboard parameters for Vehicle 1\n#\n"
      << "# Vehicle-Id Component-Id Name Value Type\n";
  out << Preamble(in, r, "#", "B = S (raw - offset) (PX4 Magnetometer::Correct), gauss");
  const Eigen::Matrix3d& s = r.calibration.matrix;
  const std::string p = "CAL_MAG" + std::to_string(o.instance) + "_";
  const char axes[3] = {'X', 'Y', 'Z'};
  auto line = [&](const std::string& name, double v) {
    out << "1\t1\t" << p << name << "\t" << Num(v) << "\t9\n";
  };
  for (int j = 0; j < 3; ++j) line(std::string(1, axes[j]) + "OFF", r.calibration.offset(j));
  for (int j = 0; j < 3; ++j) line(std::string(1, axes[j]) + "SCALE", s(j, j));
  line("XODIAG", s(0, 1));
  line("YODIAG", s(0, 2));
  line("ZODIAG", s(1, 2));
  return out.str();
}

std::string ArduPilotFile(const ExportInput& in, const ExportOptions& o,
                          const ExportResult& r) {
  std::ostringstream out;
  out << Preamble(in, r, "#",
                  "B = D (raw + OFS), D = [DIA ODI] (ArduPilot "
                  "AP_Compass_Backend::correct_field), milligauss");
  const std::string n = o.instance == 0 ? "" : std::to_string(o.instance + 1);
  const Eigen::Matrix3d& d = r.calibration.matrix;
  const char axes[3] = {'X', 'Y', 'Z'};
  for (int j = 0; j < 3; ++j) {
    out << "COMPASS_OFS" << n << "_" << axes[j] << "," << Num(-r.calibration.offset(j)) << "\n";
  }
  for (int j = 0; j < 3; ++j) {
    out << "COMPASS_DIA" << n << "_" << axes[j] << "," << Num(d(j, j)) << "\n";
  }
  out << "COMPASS_ODI" << n << "_X," << Num(d(0, 1)) << "\n"
      << "COMPASS_ODI" << n << "_Y," << Num(d(0, 2)) << "\n"
      << "COMPASS_ODI" << n << "_Z," << Num(d(1, 2)) << "\n";
  // The scale is in D; COMPASS_SCALE 1 applies no further factor.
  out << "COMPASS_SCALE" << n << ",1\n";
  return out.str();
}

std::string MatlabFile(const ExportInput& in, const ExportResult& r) {
  std::ostringstream out;
  out << Preamble(in, r, "%", "C = (D - b) * A (MATLAB magcal), rows of readings");
  const Eigen::Matrix3d a = r.calibration.matrix.transpose();
  out << "A = [";
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out << Num17(a(i, j)) << (j < 2 ? " " : "");
    out << (i < 2 ? "; " : "");
  }
  out << "];\nb = [" << Num17(r.calibration.offset(0)) << " "
      << Num17(r.calibration.offset(1)) << " " << Num17(r.calibration.offset(2))
      << "];\n";
  return out.str();
}

std::string CFile(const ExportInput& in, const ExportResult& r) {
  std::ostringstream out;
  out << "/*\n"
      << Preamble(in, r, " *",
                  "B[i] = sum_j magcal_matrix[i][j] * (raw[j] - magcal_offset[j])")
      << " */\n#ifndef MAGCAL_CALIBRATION_PARAMS_H_\n"
      << "#define MAGCAL_CALIBRATION_PARAMS_H_\n\n";
  const Eigen::Vector3d& o = r.calibration.offset;
  out << "static const float magcal_offset[3] = {" << Num(o(0)) << "f, "
      << Num(o(1)) << "f, " << Num(o(2)) << "f};\n";
  out << "static const float magcal_matrix[3][3] = {\n";
  for (int i = 0; i < 3; ++i) {
    out << "    {";
    for (int j = 0; j < 3; ++j) {
      out << Num(r.calibration.matrix(i, j)) << "f" << (j < 2 ? ", " : "");
    }
    out << "}" << (i < 2 ? "," : "") << "\n";
  }
  out << "};\n\n#endif /* MAGCAL_CALIBRATION_PARAMS_H_ */\n";
  return out.str();
}

std::string JsonFile(const ExportInput& in, const ExportResult& r) {
  // Written by hand (no JSON library in the core): numbers, strings without
  // quotes or control characters escaped below.
  auto str = [](const std::string& s) {
    std::string e = "\"";
    for (char ch : s) {
      const auto u = static_cast<unsigned char>(ch);
      if (ch == '"' || ch == '\\') {
        e += '\\';
        e += ch;
      } else if (u < 0x20) {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\u%04x", u);
        e += buf;
      } else {
        e += ch;
      }
    }
    return e + "\"";
  };
  std::ostringstream out;
  const Eigen::Matrix3d& m = r.calibration.matrix;
  const Eigen::Vector3d& o = r.calibration.offset;
  out << "{\n  \"format\": \"magcal-calibration\",\n"
      << "  \"apply\": \"B = M (b - o)\",\n"
      << "  \"matrix\": [";
  for (int i = 0; i < 3; ++i) {
    out << "[" << Num17(m(i, 0)) << ", " << Num17(m(i, 1)) << ", " << Num17(m(i, 2))
        << "]" << (i < 2 ? ", " : "");
  }
  out << "],\n  \"offset\": [" << Num17(o(0)) << ", " << Num17(o(1)) << ", "
      << Num17(o(2)) << "],\n"
      << "  \"units\": " << str(ToString(in.units)) << ",\n"
      << "  \"field\": " << (in.field_given ? Num17(in.field_magnitude) : "null") << ",\n"
      << "  \"scale\": " << Num17(r.scale) << ",\n"
      << "  \"rotation_dropped_deg\": " << Num17(r.dropped_rotation_deg) << ",\n"
      << "  \"method\": " << str(in.method) << ",\n"
      << "  \"source\": " << str(in.source) << ",\n"
      << "  \"warnings\": [";
  for (std::size_t i = 0; i < r.warnings.size(); ++i) {
    out << (i ? ", " : "") << str(r.warnings[i].message);
  }
  out << "]\n}\n";
  return out.str();
}

// The consumers' limits, as warnings.
void CheckLimits(const ExportInput& in, const ExportOptions& o, ExportResult* r) {
  const Eigen::Matrix3d& s = r->calibration.matrix;
  const Eigen::Vector3d& off = r->calibration.offset;
  auto warn = [r](const std::string& w) {
    r->warnings.push_back({WarningCode::kExportLimit, w});
    r->within_limits = false;
  };
  if (o.format == ExportFormat::kPx4) {
    // Magnetometer::set_scale keeps its old scale unless all three are
    // positive; mag_calibration warns of offsets beyond MAG_MAX_OFFSET_LEN
    // (1.3 gauss: the sensor saturates in some directions).
    if (!(s(0, 0) > 0 && s(1, 1) > 0 && s(2, 2) > 0)) {
      warn("PX4 ignores CAL_MAGn_*SCALE unless all three are positive (Magnetometer::set_scale)");
    }
    if (off.cwiseAbs().maxCoeff() > 1.3) {
      warn("an offset beyond 1.3 gauss: PX4's calibration warns of it (MAG_MAX_OFFSET_LEN): the sensor may saturate");
    }
  } else if (o.format == ExportFormat::kArduPilot) {
    // CompassCalibrator::fit_acceptable: field radius 150-950 mG, offsets
    // below COMPASS_OFFS_MAX (default 1800 mG), diagonals 0.2-5, |ODI| < 1.
    // The calibrated field's magnitude: F, or the det-1 scale's.
    const double f = (in.field_given ? in.field_magnitude : r->scale) * r->units_factor;
    if (!(f > 150.0 && f < 950.0)) {
      warn("calibrated field magnitude " + Num(f) +
           " mG outside ArduPilot's 150-950 mG (CompassCalibrator::fit_acceptable)");
    }
    if (off.cwiseAbs().maxCoeff() >= 1800.0) {
      warn("an offset of 1800 mG or more: beyond ArduPilot's COMPASS_OFFS_MAX default");
    }
    for (int j = 0; j < 3; ++j) {
      if (!(s(j, j) > 0.2 && s(j, j) < 5.0)) {
        warn("COMPASS_DIA outside ArduPilot's 0.2-5 (CompassCalibrator::fit_acceptable)");
        break;
      }
    }
    if (std::abs(s(0, 1)) >= 1.0 || std::abs(s(0, 2)) >= 1.0 || std::abs(s(1, 2)) >= 1.0) {
      warn("COMPASS_ODI of magnitude 1 or more: ArduPilot accepts less than 1");
    }
  }
}

// For the firmware formats (px4, ardupilot): their units factor (gauss,
// milligauss per input unit) into r->units_factor. Throws where the
// readings' units are not known or the instance is beyond the format's
// sensor slots.
void CheckFirmwareInput(const ExportInput& in, const ExportOptions& o,
                        ExportResult* r) {
  if (o.format != ExportFormat::kPx4 && o.format != ExportFormat::kArduPilot) return;
  const double gauss = GaussPerUnit(in.units);
  if (!(gauss > 0.0)) {
    throw std::invalid_argument(
        std::string("export --format ") + ToString(o.format) +
        ": the readings' units are not known (" + ToString(in.units) +
        "): the firmware takes " +
        (o.format == ExportFormat::kPx4 ? "gauss" : "milligauss") +
        "; give --units gauss|mG|uT|nT (or calibrate a file whose column "
        "names say, e.g. bx_ut)");
  }
  r->units_factor = o.format == ExportFormat::kPx4 ? gauss : gauss * 1e3;
  const int max_instance = MaxExportInstance(o.format);
  if (o.instance < 0 || o.instance > max_instance) {
    throw std::invalid_argument(
        std::string("export --instance ") + std::to_string(o.instance) +
        ": " + ToString(o.format) + " has sensor slots 0 to " +
        std::to_string(max_instance));
  }
}

// The file of the format o.format into r->text.
void WriteText(const ExportInput& in, const ExportOptions& o, ExportResult* r) {
  switch (o.format) {
    case ExportFormat::kPx4:
      r->text = Px4File(in, o, *r);
      break;
    case ExportFormat::kArduPilot:
      r->text = ArduPilotFile(in, o, *r);
      break;
    case ExportFormat::kMatlab:
      r->text = MatlabFile(in, *r);
      break;
    case ExportFormat::kC:
      r->text = CFile(in, *r);
      break;
    case ExportFormat::kJson:
      r->text = JsonFile(in, *r);
      break;
  }
}

}  // namespace

const char* ToString(ExportFormat format) {
  switch (format) {
    case ExportFormat::kPx4:
      return "px4";
    case ExportFormat::kArduPilot:
      return "ardupilot";
    case ExportFormat::kMatlab:
      return "matlab";
    case ExportFormat::kC:
      return "c";
    case ExportFormat::kJson:
      break;
  }
  return "json";
}

int MaxExportInstance(ExportFormat format) {
  switch (format) {
    case ExportFormat::kPx4:
      return 3;
    case ExportFormat::kArduPilot:
      return 2;
    default:
      return std::numeric_limits<int>::max();
  }
}

bool ExportFormatFromString(const std::string& text, ExportFormat* format) {
  for (ExportFormat f : {ExportFormat::kPx4, ExportFormat::kArduPilot,
                         ExportFormat::kMatlab, ExportFormat::kC, ExportFormat::kJson}) {
    if (text == ToString(f)) {
      *format = f;
      return true;
    }
  }
  return false;
}

ExportResult ExportCalibration(const ExportInput& in, const ExportOptions& o) {
  const Eigen::Matrix3d& m = in.calibration.matrix;
  if (!m.allFinite() || !in.calibration.offset.allFinite() || !(m.determinant() > 0.0)) {
    throw std::invalid_argument(
        "export: the calibration matrix must be finite with a positive "
        "determinant");
  }
  if (in.field_given && !(in.field_magnitude > 0.0 && std::isfinite(in.field_magnitude))) {
    throw std::invalid_argument("export: the field magnitude must be positive");
  }
  ExportResult r;
  const bool symmetric = NeedsSymmetric(o.format) || !in.keeps_rotation;
  Eigen::Matrix3d p = m;
  if (symmetric) {
    p = ToGauge(m, Gauge::kSymmetric);
    r.dropped_rotation = m * p.inverse();  // M = Q P
    r.dropped_rotation_deg = RotationVectorDeg(r.dropped_rotation).norm();
    if (r.dropped_rotation_deg < 1e-9) r.dropped_rotation_deg = 0.0;
  }
  r.scale = in.field_given ? 1.0 : 1.0 / std::cbrt(p.determinant());
  CheckFirmwareInput(in, o, &r);
  r.calibration.matrix = r.scale * p;
  r.calibration.offset = r.units_factor * in.calibration.offset;
  if (in.keeps_rotation && r.dropped_rotation_deg > 0.0) {
    r.warnings.push_back(
        {WarningCode::kRotationDropped,
         "the known-angle calibration's rotation to the fixture (" +
             Num(r.dropped_rotation_deg) + " deg) is not in this form: the " +
             ToString(o.format) +
             " field is rotated by it (set the board alignment separately)"});
  }
  CheckLimits(in, o, &r);
  WriteText(in, o, &r);
  return r;
}

}  // namespace magcal
