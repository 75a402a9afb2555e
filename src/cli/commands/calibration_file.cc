// Reading a calibration back from magcal's JSON.
#include "cli/commands/calibration_file.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli/commands/commands.h"
#include "cli/commands/imu_options.h"
#include "magcal/error.h"

namespace magcal::cli {
namespace {

[[noreturn]] void Fail(const std::string& path, const std::string& message) {
  throw InputError(path, 0, 0, message);
}

double Number(const nlohmann::json& v, const std::string& path, const std::string& key) {
  if (!v.is_number() || !std::isfinite(v.get<double>())) {
    Fail(path, "'" + key + "': expected a finite number, found " + v.dump());
  }
  return v.get<double>();
}

Eigen::Vector3d Vector(const nlohmann::json& v, const std::string& path,
                       const std::string& key) {
  if (!v.is_array() || v.size() != 3) {
    Fail(path, "'" + key + "': expected an array of 3 numbers, found " +
                   v.dump().substr(0, 80));
  }
  Eigen::Vector3d out;
  for (int j = 0; j < 3; ++j) out(j) = Number(v[j], path, key);
  return out;
}

}  // namespace

ExportInput CalibrationFile::ToExportInput() const {
  ExportInput in;
  in.calibration = calibration;
  in.units = units;
  in.field_magnitude = field_magnitude;
  in.field_given = field_given;
  in.keeps_rotation =
      method == "turntable" || method == "imu" || method == "planar";
  in.planar = method == "planar";
  in.rotation_to_accelerometer = method == "imu";
  in.dip_deg = dip_deg;
  in.has_accelerometer = has_accelerometer;
  in.accelerometer = accelerometer;
  in.accel_ms2_per_unit = accel_ms2_per_unit;
  in.accel_axes = accel_axes;
  in.method = method;
  in.source = source;
  in.has_current_compensation = has_current_compensation;
  in.current_per_amp = current_per_amp;
  return in;
}

namespace {

// The JSON object in the file `path`.
nlohmann::json ReadJsonObject(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    Fail(path, "cannot open file for reading: " + std::string(std::strerror(errno)));
  }
  std::stringstream text;
  text << in.rdbuf();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text.str());
  } catch (const nlohmann::json::parse_error& e) {
    Fail(path, "not JSON at byte " + std::to_string(e.byte) +
                   ": expected the JSON of magcal calibrate --json or of "
                   "magcal export --format json");
  }
  if (!j.is_object()) Fail(path, "expected a JSON object");
  return j;
}

// The calibration object of `j`: the whole of an export's JSON, the
// "calibration" of calibrate's.
const nlohmann::json* CalibrationObject(const nlohmann::json& j, const std::string& path) {
  const nlohmann::json* c = nullptr;
  if (j.value("format", "") == "magcal-calibration") {
    c = &j;
  } else if (j.contains("calibration")) {
    if (j["calibration"].is_null()) {
      Fail(path, "holds no calibration (the data did not determine one): " +
                     j.value("no_calibration_reason", std::string("no reason given")));
    }
    c = &j["calibration"];
    if (!c->is_object()) Fail(path, "'calibration': expected an object");
  } else {
    Fail(path, "no 'calibration' key: expected the JSON of magcal calibrate "
               "--json or of magcal export --format json");
  }
  return c;
}

}  // namespace

namespace {

// The joint fit's accelerometer and dip (magcal calibrate --method imu
// --json, or the export's JSON): "accelerometer" {matrix, offset,
// ms2_per_unit or gravity, sign}, "dip_deg".
void ReadAccelerometer(const nlohmann::json& j, const std::string& path,
                       CalibrationFile* f) {
  if (!j.contains("accelerometer") || !j["accelerometer"].is_object()) {
    Fail(path,
         "'accelerometer' is missing: the JSON of calibrate --method "
         "imu holds it");
  }
  const nlohmann::json& a = j["accelerometer"];
  if (!a.contains("matrix") || !a["matrix"].is_array() ||
      a["matrix"].size() != 3) {
    Fail(path, "'accelerometer.matrix': expected 3 rows of 3 numbers");
  }
  for (int i = 0; i < 3; ++i) {
    f->accelerometer.matrix.row(i) =
        Vector(a["matrix"][i], path, "accelerometer.matrix").transpose();
  }
  if (!a.contains("offset")) Fail(path, "'accelerometer.offset' is missing");
  f->accelerometer.offset = Vector(a["offset"], path, "accelerometer.offset");
  // m/s^2 per unit: as the file says, else from its |g| (AccelMs2PerUnit).
  if (a.contains("ms2_per_unit")) {
    f->accel_ms2_per_unit =
        Number(a["ms2_per_unit"], path, "accelerometer.ms2_per_unit");
  } else if (a.contains("gravity")) {
    f->accel_ms2_per_unit = AccelMs2PerUnit(
        "", Number(a["gravity"], path, "accelerometer.gravity"));
  }
  if (!(f->accel_ms2_per_unit > 0.0)) {
    Fail(path, "'accelerometer.ms2_per_unit': expected a positive number");
  }
  if (a.contains("sign")) {
    const double sign = Number(a["sign"], path, "accelerometer.sign");
    if (sign != 1.0 && sign != -1.0) {
      Fail(path, "'accelerometer.sign': expected 1 or -1");
    }
    f->accel_axes *= sign;
  }
  if (a.contains("axes")) {
    if (!a["axes"].is_string()) {
      Fail(path, "'accelerometer.axes': expected a string like +y+x-z");
    }
    try {
      f->accel_axes = f->accel_axes * AccelAxesOf(a["axes"].get<std::string>(),
                                                  "accelerometer.axes");
    } catch (const CLI::ValidationError&) {
      Fail(path,
           "'accelerometer.axes': expected the body's x, y and z as signed "
           "axes, each once, like +y+x-z");
    }
  }
  if (a.contains("recorded_axes")) {
    // The export's JSON: M and o calibrate the readings as recorded, M =
    // M_a P and o = P^T o_a.
    const nlohmann::json& r = a["recorded_axes"];
    Eigen::Matrix3d p;
    try {
      if (!r.is_string()) throw CLI::ValidationError("", "");
      p = AccelAxesOf(r.get<std::string>(), "accelerometer.recorded_axes");
    } catch (const CLI::ValidationError&) {
      Fail(path,
           "'accelerometer.recorded_axes': expected the body's x, y and z "
           "as signed axes, each once, like +y+x-z");
    }
    f->accelerometer.matrix = f->accelerometer.matrix * p.transpose();
    f->accelerometer.offset = p * f->accelerometer.offset;
    f->accel_axes = f->accel_axes * p;
  }
  if (!(f->accelerometer.matrix.determinant() > 0.0)) {
    Fail(path,
         "'accelerometer.matrix': expected a matrix with a positive "
         "determinant");
  }
  if (j.contains("dip_deg") && j["dip_deg"].is_number()) {
    f->dip_deg = j["dip_deg"].get<double>();
  }
  f->has_accelerometer = true;
}

}  // namespace

CalibrationFile ReadCalibrationFile(const std::string& path) {
  const nlohmann::json j = ReadJsonObject(path);
  CalibrationFile f;
  const nlohmann::json* c = CalibrationObject(j, path);
  if (!c->contains("matrix")) Fail(path, "'calibration.matrix' is missing");
  if (!c->contains("offset")) Fail(path, "'calibration.offset' is missing");
  const nlohmann::json& m = (*c)["matrix"];
  if (!m.is_array() || m.size() != 3) {
    Fail(path, "'matrix': expected 3 rows of 3 numbers");
  }
  for (int i = 0; i < 3; ++i) {
    f.calibration.matrix.row(i) = Vector(m[i], path, "matrix").transpose();
  }
  f.calibration.offset = Vector((*c)["offset"], path, "offset");
  if (c->contains("units") && (*c)["units"].is_string()) {
    if (!FieldUnitsFromString((*c)["units"].get<std::string>(), &f.units)) {
      Fail(path, "'units': expected gauss, mG, uT, nT or raw, found " +
                     (*c)["units"].dump());
    }
  }
  if (c->contains("field") && !(*c)["field"].is_null()) {
    f.field_magnitude = Number((*c)["field"], path, "field");
    f.field_given = f.field_magnitude > 0.0;
    if (!f.field_given) Fail(path, "'field': expected a positive number or null");
  }
  if (c->contains("method") && (*c)["method"].is_string()) {
    f.method = (*c)["method"].get<std::string>();
  }
  if (c->contains("source") && (*c)["source"].is_string()) {
    f.source = (*c)["source"].get<std::string>();
  }
  if (!(f.calibration.matrix.determinant() > 0.0)) {
    Fail(path, "'matrix': expected a matrix with a positive determinant");
  }
  if (f.method == "imu") ReadAccelerometer(j, path, &f);
  if (f.method == "planar" && j.contains("dip_deg") && j["dip_deg"].is_number())
    f.dip_deg = j["dip_deg"].get<double>();
  // The current's field: calibrate's (where applied) or the export's.
  if (j.contains("current_compensation") &&
      j["current_compensation"].is_object() &&
      j["current_compensation"].value("applied", false)) {
    if (!j["current_compensation"].contains("per_amp")) {
      Fail(path, "'current_compensation.per_amp' is missing");
    }
    f.current_per_amp = Vector(j["current_compensation"]["per_amp"], path,
                               "current_compensation.per_amp");
    f.has_current_compensation = true;
  } else if (j.contains("current_per_amp")) {
    f.current_per_amp = Vector(j["current_per_amp"], path, "current_per_amp");
    f.has_current_compensation = true;
  }
  return f;
}

}  // namespace magcal::cli
