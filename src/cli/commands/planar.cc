// calibrate --model planar: the 2-D calibration of a vehicle that turns
// about one axis only (magcal/planar_fit.h), cli/commands/calibrate_run.h.
#include <CLI/CLI.hpp>
#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cli/commands/calibrate_run.h"
#include "cli/io.h"
#include "cli/views/format.h"
#include "internal/text_format.h"
#include "magcal/planar_fit.h"

namespace magcal::cli {
namespace {

using internal::Format;

// The readings the plane is fitted to: free rotation's samples, a
// turntable's step means.
std::vector<Eigen::Vector3d> Readings(const Dataset& data) {
  std::vector<Eigen::Vector3d> r;
  if (data.kind == DataKind::kTurntable) {
    for (const Step& s : data.steps) r.push_back(s.mean);
  } else {
    for (const Sample& s : data.samples) r.push_back(s.b);
  }
  return r;
}

const char kAxes[3] = {'x', 'y', 'z'};

}  // namespace

int CalibratePlanar(const CalibrateInput& input,
                    const CalibrateOutputs& outputs,
                    const std::vector<Dataset>& datasets,
                    const std::vector<int>& indices, const LogContents& log,
                    const CalibrateOptions& options, const ModelField& model) {
  if (datasets.size() > 1) {
    throw CLI::ValidationError(
        "--model", "planar takes one compass at a time: give --instance N");
  }
  if (!outputs.report_dir.empty()) {
    throw CLI::ValidationError(outputs.report_option,
                               "the report of a planar calibration is not "
                               "built yet: use --json and the text report");
  }
  if (input.static_detect) {
    throw CLI::ValidationError("--static-detect",
                               "does not apply to --model planar (a vehicle "
                               "turning, not still positions)");
  }
  if (options.method != CalibrationMethod::kFit) {
    throw CLI::ValidationError("--method",
                               "--model planar is its own estimator: leave "
                               "out --method");
  }
  if (input.current_compensation == "on") {
    throw CLI::ValidationError("--current-compensation",
                               "on is not built for --model planar yet");
  }
  const Dataset& data = datasets.front();
  const bool firmware =
      outputs.export_options.given &&
      (outputs.export_options.options.format == ExportFormat::kPx4 ||
       outputs.export_options.options.format == ExportFormat::kArduPilot);
  if (firmware && !(options.field_magnitude > 0.0 && model.used)) {
    // Without V the held axis's offset holds the vertical field's reading:
    // the firmware's tilt compensation would have no vertical field.
    throw CLI::ValidationError(
        "--export",
        "a firmware's planar calibration needs the vertical field, F sin I: "
        "give --location (or a log with GPS), whose World Magnetic Model "
        "gives F and the inclination (--field alone gives no inclination)");
  }
  std::vector<int> taken;
  const SeriesSlot slot =
      SlotFor(outputs.export_options, log, indices.front(), &taken);
  PlanarFitOptions po;
  po.field_magnitude =
      options.field_magnitude > 0.0 ? options.field_magnitude : 0.0;
  if (model.used) po.inclination_deg = model.earth.inclination_deg;
  const PlanarFitResult f = FitPlanar(Readings(data), po);

  const std::string units = ToString(data.units);
  nlohmann::json j = {
      {"source", data.source}, {"model", "planar"}, {"units", units}};
  nlohmann::json p = {{"status", ToString(f.status)},
                      {"points", f.points},
                      {"flatness", f.flatness}};
  std::string text = "magcal calibrate --model planar: " + data.source + "\n";
  if (!f.message.empty()) p["message"] = f.message;
  if (f.IsSolutionUsable()) {
    p["turning_axis"] = ToJson(f.normal);
    p["nearest_axis"] = std::string(1, kAxes[f.nearest_axis]);
    p["axis_tilt_deg"] = f.axis_tilt_deg;
    p["matrix2"] = ToJson(f.matrix2);
    p["matrix2_std"] = ToJson(f.matrix2_std);  // a, b, d
    p["center"] = ToJson(f.center);
    p["center_std"] = ToJson(f.center_std);
    p["basis"] = ToJson(f.basis);
    p["horizontal_field"] = f.horizontal;
    p["horizontal_field_known"] = f.horizontal_known;
    p["vertical_field"] =
        f.vertical_known ? nlohmann::json(f.vertical) : nlohmann::json(nullptr);
    p["vertical_offset"] = f.vertical_known ? "from_inclination" : "held";
    p["residual_rms"] = f.residual_rms;
    p["heading_error_deg"] = {{"calibration", f.heading_error_deg},
                              {"per_reading", f.heading_noise_deg}};
    j["calibration"] = {
        {"matrix", ToJson(f.calibration.matrix)},
        {"offset", ToJson(f.calibration.offset)},
        {"units", units},
        {"method", "planar"},
        {"source", data.source},
        {"field", f.vertical_known ? nlohmann::json(po.field_magnitude)
                                   : nlohmann::json(nullptr)},
        {"valid_for", "level operation: the attitude recorded"}};
    if (std::isfinite(po.inclination_deg)) j["dip_deg"] = po.inclination_deg;
    if (f.nearest_axis != 2 && f.vertical_known) {
      // Taken as pointing down; a compass on its side may have it up.
      const std::string axis(1, kAxes[f.nearest_axis]);
      const std::vector<Warning> w = {
          {WarningCode::kPlanarAxisAssumed,
           "the turning axis is the sensor's +" + axis +
               ", taken as pointing down: where it points up, the vertical "
               "field's sign, and so the held axis's offset, is wrong"}};
      AppendWarnings(w, &j);
      text += "  warning: " + w.front().message + "\n";
    }
    text += Format(
        "  planar (2-D) calibration, valid for the attitude recorded: %d "
        "readings turning about %c (axis %.2f deg from it), flatness %.2g\n",
        f.points, kAxes[f.nearest_axis], f.axis_tilt_deg, f.flatness);
    text += Format(
        "  in the plane: A = [%.6g %.6g; 0 %.6g], centre (%.6g, %.6g) "
        "+- (%.2g, %.2g) %s; residual RMS %.3g %s\n",
        f.matrix2(0, 0), f.matrix2(0, 1), f.matrix2(1, 1), f.center(0),
        f.center(1), f.center_std(0), f.center_std(1), units.c_str(),
        f.residual_rms, units.c_str());
    text += Format(
        "  level heading error: %.3f deg (1 sigma, from the standard "
        "errors), %.3f deg per reading (noise)\n",
        f.heading_error_deg, f.heading_noise_deg);
    text += f.vertical_known
                ? Format(
                      "  the turning axis held: its offset from the vertical "
                      "field F sin I = %.6g %s (the axis taken as pointing "
                      "down); a tilt brings its error into the heading\n",
                      f.vertical, units.c_str())
                : std::string(
                      "  the turning axis held: no field and "
                      "inclination known, its offset is the mean "
                      "(calibrated part 0), magnitudes relative\n");
    text += Format("  M = [%.6g %.6g %.6g; %.6g %.6g %.6g; %.6g %.6g %.6g]\n",
                   f.calibration.matrix(0, 0), f.calibration.matrix(0, 1),
                   f.calibration.matrix(0, 2), f.calibration.matrix(1, 0),
                   f.calibration.matrix(1, 1), f.calibration.matrix(1, 2),
                   f.calibration.matrix(2, 0), f.calibration.matrix(2, 1),
                   f.calibration.matrix(2, 2));
    text +=
        Format("  o = (%.6g, %.6g, %.6g) %s\n", f.calibration.offset(0),
               f.calibration.offset(1), f.calibration.offset(2), units.c_str());
  } else {
    text += std::string("  planar calibration failed: ") + ToString(f.status) +
            ": " + f.message + "\n";
  }
  j["planar"] = p;
  if (!slot.json.is_null()) j["firmware_slot"] = slot.json;
  AddFieldSource(model, &j);
  if (!model.text.empty()) text += "  " + model.text + "\n";

  std::optional<ExportInput> in;
  ExportResult rendered;
  const bool exporting = outputs.export_options.given;
  if (exporting && f.IsSolutionUsable()) {
    ExportInput e;
    e.calibration = f.calibration;
    e.units = data.units;
    e.field_given = f.vertical_known;
    e.field_magnitude = f.vertical_known ? po.field_magnitude : 1.0;
    e.source = data.source;
    e.keeps_rotation = true;
    e.planar = true;
    e.dip_deg = po.inclination_deg;
    // A log whose firmware compensated the current while logging: its
    // stored coefficients zeroed (the readings are raw).
    AddCurrentToExport(CurrentRun{}, log, &e);
    e.method = std::string(
                   "planar (2-D, valid for level operation; the turning "
                   "axis ") +
               kAxes[f.nearest_axis] + " held" +
               (f.vertical_known ? ", its offset from the inclination)" : ")");
    in = e;
    rendered = RenderExport(e, slot.export_options);
  }
  WriteResults(
      outputs.json_path, j,
      !outputs.print_report || (exporting && outputs.export_path == "-"), text);
  if (exporting && outputs.export_path == "-" && outputs.print_report)
    std::cerr << text;
  if (exporting) {
    if (in) {
      WriteExport(rendered, *in, slot.export_options, outputs.export_path);
    } else {
      std::cerr << "export: nothing written: the data determine no planar "
                   "calibration\n";
    }
  }
  return f.IsSolutionUsable() ? 0 : kExitNoCalibration;
}

}  // namespace magcal::cli
