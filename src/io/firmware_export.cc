// The firmware export of magcal/firmware_export.h.
#include "magcal/firmware_export.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "io/export_parts.h"

namespace magcal {
namespace {

using internal::NeedsSymmetric;
using internal::Num;
using internal::Num17;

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
        << (in.planar ? " (the planar calibration's rotation onto the "
                        "sensor's axes, lost)"
            : in.keeps_rotation ? " (the fixture rotation of the known-angle "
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
  out << "# Onboard parameters for Vehicle " << o.system_id << "\n#\n"
      << "# Vehicle-Id Component-Id Name Value Type\n";
  const std::string ids = std::to_string(o.system_id) + "\t" +
                          std::to_string(o.component_id) + "\t";
  out << Preamble(in, r, "#", "B = S (raw - offset) (PX4 Magnetometer::Correct), gauss");
  const Eigen::Matrix3d& s = r.calibration.matrix;
  const std::string p = "CAL_MAG" + std::to_string(o.instance) + "_";
  const char axes[3] = {'X', 'Y', 'Z'};
  auto line = [&](const std::string& name, double v) {
    out << ids << p << name << "\t" << Num(v) << "\t9\n";
  };
  for (int j = 0; j < 3; ++j) line(std::string(1, axes[j]) + "OFF", r.calibration.offset(j));
  for (int j = 0; j < 3; ++j) line(std::string(1, axes[j]) + "SCALE", s(j, j));
  line("XODIAG", s(0, 1));
  line("YODIAG", s(0, 2));
  line("ZODIAG", s(1, 2));
  if (o.device_id != 0) {
    // MAV_PARAM_TYPE_INT32 (6): the device the slot is bound to, and its
    // priority (PX4 Magnetometer::ParametersSave writes both).
    out << ids << p << "ID\t" << static_cast<std::int32_t>(o.device_id)
        << "\t6\n";
    if (o.priority >= 0 && o.priority <= 100)
      out << ids << p << "PRIO\t" << o.priority << "\t6\n";
  }
  if (o.rotation >= 0) out << ids << p << "ROT\t" << o.rotation << "\t6\n";
  out << internal::CurrentCompensationLines(in, o, r);
  if (in.has_accelerometer) {
    // PX4 Accelerometer::Correct: (raw - offset) .* scale, m/s^2.
    const std::string a = "CAL_ACC" + std::to_string(o.instance) + "_";
    for (int j = 0; j < 3; ++j) {
      out << ids << a << axes[j] << "OFF\t" << Num(r.accelerometer.offset(j))
          << "\t9\n";
    }
    for (int j = 0; j < 3; ++j) {
      out << ids << a << axes[j] << "SCALE\t"
          << Num(r.accelerometer.matrix(j, j)) << "\t9\n";
    }
  }
  return out.str();
}

std::string ArduPilotFile(const ExportInput& in, const ExportOptions& o,
                          const ExportResult& r) {
  std::ostringstream out;
  out << Preamble(in, r, "#",
                  "B = D (raw + OFS), D = [DIA ODI] (ArduPilot "
                  "AP_Compass_Backend::correct_field), milligauss");
  const std::string n = o.instance == 0 ? "" : std::to_string(o.instance + 1);
  if (o.device_id != 0) {
    out << "# for the compass of COMPASS_DEV_ID" << n << " " << o.device_id
        << " (set by the firmware on detection)\n";
  }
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
  out << internal::CurrentCompensationLines(in, o, r);
  if (in.has_accelerometer) {
    // AP_InertialSensor: accel -= INS_ACCOFFS; accel *= INS_ACCSCAL (sensor
    // frame, m/s^2).
    for (int j = 0; j < 3; ++j) {
      out << "INS_ACC" << n << "OFFS_" << axes[j] << ","
          << Num(r.accelerometer.offset(j)) << "\n";
    }
    for (int j = 0; j < 3; ++j) {
      out << "INS_ACC" << n << "SCAL_" << axes[j] << ","
          << Num(r.accelerometer.matrix(j, j)) << "\n";
    }
  }
  return out.str();
}

std::string MatlabFile(const ExportInput& in, const ExportOptions& o,
                       const ExportResult& r) {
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
  // MATLAB magcal's third output: the calibrated field's magnitude, F where
  // given, else that of the det-1 scaling (the sensor's mean scale).
  out << "expmfs = "
      << Num17((in.field_given ? in.field_magnitude : r.scale) * r.units_factor)
      << ";\n";
  if (in.has_accelerometer) {
    const Eigen::Matrix3d aa = r.accelerometer.matrix.transpose();
    out << "% the accelerometer: G = (D_acc - b_acc) * A_acc, its units\n";
    out << "A_acc = [";
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) out << Num17(aa(i, j)) << (j < 2 ? " " : "");
      out << (i < 2 ? "; " : "");
    }
    out << "];\nb_acc = [" << Num17(r.accelerometer.offset(0)) << " "
        << Num17(r.accelerometer.offset(1)) << " "
        << Num17(r.accelerometer.offset(2)) << "];\n";
  }
  out << internal::CurrentCompensationLines(in, o, r);
  return out.str();
}

// A C float literal of v: Num's digits with a '.' where they have neither
// a point nor an exponent ("0" is "0.f", "12" "12.f": "0f" is not C).
std::string CFloat(double v) {
  std::string t = Num(v);
  if (t.find_first_of(".eE") == std::string::npos) t += ".";
  return t + "f";
}

// The C arrays <prefix>offset[3] and <prefix>matrix[3][3] of `c`.
void CArrays(const std::string& prefix, const Calibration& c,
             std::ostringstream* out) {
  const Eigen::Vector3d& o = c.offset;
  *out << "static const float " << prefix << "offset[3] = {" << CFloat(o(0))
       << ", " << CFloat(o(1)) << ", " << CFloat(o(2)) << "};\n";
  *out << "static const float " << prefix << "matrix[3][3] = {\n";
  for (int i = 0; i < 3; ++i) {
    *out << "    {";
    for (int j = 0; j < 3; ++j) {
      *out << CFloat(c.matrix(i, j)) << (j < 2 ? ", " : "");
    }
    *out << "}" << (i < 2 ? "," : "") << "\n";
  }
  *out << "};\n";
}

std::string CFile(const ExportInput& in, const ExportOptions& o,
                  const ExportResult& r) {
  std::ostringstream out;
  out << "/*\n"
      << Preamble(in, r, " *",
                  "B[i] = sum_j magcal_matrix[i][j] * (raw[j] - magcal_offset[j])")
      << " */\n#ifndef MAGCAL_CALIBRATION_PARAMS_H_\n"
      << "#define MAGCAL_CALIBRATION_PARAMS_H_\n\n";
  CArrays("magcal_", r.calibration, &out);
  if (in.has_accelerometer) {
    out << "/* the accelerometer: G[i] = sum_j magcal_accel_matrix[i][j] * "
           "(raw[j] - magcal_accel_offset[j]), its units */\n";
    CArrays("magcal_accel_", r.accelerometer, &out);
  }
  out << internal::CurrentCompensationLines(in, o, r);
  out << "\n#endif /* MAGCAL_CALIBRATION_PARAMS_H_ */\n";
  return out.str();
}

// Each row and each column one +1 or -1, the rest 0.
bool IsSignedPermutation(const Eigen::Matrix3d& p) {
  for (int i = 0; i < 3; ++i) {
    int row = 0, column = 0;
    for (int j = 0; j < 3; ++j) {
      if (p(i, j) != 0.0 && std::abs(p(i, j)) != 1.0) return false;
      row += p(i, j) != 0.0;
      column += p(j, i) != 0.0;
    }
    if (row != 1 || column != 1) return false;
  }
  return true;
}

std::string JsonFile(const ExportInput& in, const ExportOptions& options,
                     const ExportResult& r) {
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
      << "  \"field\": "
      << (in.field_given ? Num17(in.field_magnitude) : "null") << ",\n"
      << "  \"scale\": " << Num17(r.scale) << ",\n"
      << "  \"rotation_dropped_deg\": " << Num17(r.dropped_rotation_deg)
      << ",\n";
  if (in.has_accelerometer) {
    const Eigen::Matrix3d& am = r.accelerometer.matrix;
    const Eigen::Vector3d& ao = r.accelerometer.offset;
    out << "  \"accelerometer\": {\"apply\": \"g = M (a - o), a as recorded\", "
           "\"matrix\": [";
    for (int i = 0; i < 3; ++i) {
      out << "[" << Num17(am(i, 0)) << ", " << Num17(am(i, 1)) << ", "
          << Num17(am(i, 2)) << "]" << (i < 2 ? ", " : "");
    }
    // recorded_axes: P, so that a reader gets back the fit's M_a = M P^T
    // and o_a = P o, and knows the readings' axes are not the body's.
    out << "], \"offset\": [" << Num17(ao(0)) << ", " << Num17(ao(1)) << ", "
        << Num17(ao(2))
        << "], \"ms2_per_unit\": " << Num17(in.accel_ms2_per_unit)
        << ", \"recorded_axes\": " << str(AxesMappingText(in.accel_axes))
        << "},\n";
    if (std::isfinite(in.dip_deg)) {
      out << "  \"dip_deg\": " << Num17(in.dip_deg) << ",\n";
    }
  }
  out << internal::CurrentCompensationLines(in, options, r);
  out << "  \"method\": " << str(in.method) << ",\n"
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
  if (o.system_id < 1 || o.system_id > 255 || o.component_id < 1 ||
      o.component_id > 255) {
    throw std::invalid_argument(
        "export --system-id and --component-id must be MAVLink ids, 1-255");
  }
  const int max_instance = MaxExportInstance(o.format);
  if (o.instance < 0 || o.instance > max_instance) {
    throw std::invalid_argument(
        std::string("export --instance ") + std::to_string(o.instance) +
        ": " + ToString(o.format) + " has sensor slots 0 to " +
        std::to_string(max_instance));
  }
}

// The file of the format o.format into r->text.
}  // namespace

std::string AxesMappingText(const Eigen::Matrix3d& p) {
  if (!IsSignedPermutation(p)) return "";
  std::string s;
  for (int j = 0; j < 3; ++j) {
    for (int k = 0; k < 3; ++k) {
      if (p(j, k) != 0.0) {
        s += p(j, k) > 0.0 ? '+' : '-';
        s += static_cast<char>('x' + k);
      }
    }
  }
  return s;
}

namespace {

void WriteText(const ExportInput& in, const ExportOptions& o, ExportResult* r) {
  switch (o.format) {
    case ExportFormat::kPx4:
      r->text = Px4File(in, o, *r);
      break;
    case ExportFormat::kArduPilot:
      r->text = ArduPilotFile(in, o, *r);
      break;
    case ExportFormat::kMatlab:
      r->text = MatlabFile(in, o, *r);
      break;
    case ExportFormat::kC:
      r->text = CFile(in, o, *r);
      break;
    case ExportFormat::kJson:
      r->text = JsonFile(in, o, *r);
      break;
  }
}

}  // namespace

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
  if (in.has_accelerometer &&
      (!in.accelerometer.matrix.allFinite() ||
       !in.accelerometer.offset.allFinite() ||
       !(in.accelerometer.matrix.determinant() > 0.0) ||
       !(in.accel_ms2_per_unit > 0.0 && std::isfinite(in.accel_ms2_per_unit)) ||
       !IsSignedPermutation(in.accel_axes))) {
    throw std::invalid_argument(
        "export: the accelerometer's matrix must be finite with a positive "
        "determinant, its units' factor positive and its axes a signed "
        "permutation");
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
    if (in.planar || in.rotation_to_accelerometer) {
      std::string heading;
      if (std::isfinite(in.dip_deg)) {
        r.dropped_heading_error_deg =
            internal::LevelHeadingError(r.dropped_rotation, in.dip_deg);
        heading = ", a level heading error of up to " +
                  Num(r.dropped_heading_error_deg) + " deg";
      }
      r.warnings.push_back(
          {WarningCode::kRotationDropped,
           std::string(in.planar ? "the planar calibration's rotation onto "
                                   "the sensor's axes, which keeps the level "
                                   "field level ("
                                 : "the magnetometer's rotation into the "
                                   "accelerometer's axes (") +
               Num(r.dropped_rotation_deg) + " deg) is not in this form: the " +
               ToString(o.format) + " field is rotated by it" + heading +
               " (use a format that keeps it: matlab, c, json)"});
    } else {
      r.warnings.push_back(
          {WarningCode::kRotationDropped,
           "the known-angle calibration's rotation to the fixture (" +
               Num(r.dropped_rotation_deg) + " deg) is not in this form: the " +
               ToString(o.format) +
               " field is rotated by it (set the board alignment separately)"});
    }
  }
  if (in.has_accelerometer) internal::ExportAccelerometer(in, o, &r);
  CheckLimits(in, o, &r);
  WriteText(in, o, &r);
  return r;
}

}  // namespace magcal
