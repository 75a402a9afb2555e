// `calibrate` on a log of several compasses (cli/commands/calibrate_run.h):
// each compass's firmware slot, its mounting check, and the vehicle's run.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include "cli/commands/calibrate_run.h"
#include "cli/commands/mounting_check.h"
#include "cli/progress.h"
#include "magcal/firmware_export.h"

namespace magcal::cli {
namespace {

// "&amp;" etc. for the vehicle's index page.
std::string Html(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// The vehicle's index page's cells of compass `e` (its JSON): the mounting
// rotation found and the battery current's compensation (taken out of the
// readings or not; whether they then calibrate is the status column).
std::string MountingCell(const nlohmann::json& e) {
  if (!e.contains("mounting")) return "-";
  const nlohmann::json& m = e["mounting"];
  std::string s = m.value("status", std::string("-"));
  if (m.contains("best") && s == "determined") {
    s = std::to_string(m["best"]["id"].get<int>()) + " " +
        m["best"]["name"].get<std::string>();
    if (m.contains("agrees") && m["agrees"].is_boolean())
      s += m["agrees"].get<bool>() ? " (as logged)" : " (not as logged)";
  }
  return s;
}

std::string CurrentCell(const nlohmann::json& e) {
  if (!e.contains("current_compensation")) return "-";
  const nlohmann::json& c = e["current_compensation"];
  std::string s = c.value("status", std::string("-"));
  if (c.contains("heading_error_deg") &&
      c["heading_error_deg"]["without"].is_number() &&
      c["heading_error_deg"]["with"].is_number()) {
    char buf[96];
    std::snprintf(buf, sizeof buf,
                  ": heading error %.2f deg without, %.2f with",
                  c["heading_error_deg"]["without"].get<double>(),
                  c["heading_error_deg"]["with"].get<double>());
    s += buf;
    if (!c["heading_error_deg"].value("horizontal_field_known", true))
      s += " (F for the horizontal field)";
  }
  return s + (c.value("applied", false) ? "; taken out" : "; not taken out");
}

}  // namespace

// The report folder of compass k of a log of several (--report DIR).
std::string CompassFolder(const std::string& dir, int k) {
  return (std::filesystem::path(dir) / ("compass" + std::to_string(k)))
      .string();
}

// The firmware whose log `log` is: PX4 for a ULog, ArduPilot for a
// DataFlash log; false for a CSV file.
bool LogFirmware(const LogContents& log, ExportFormat* format) {
  if (log.format == LogFormat::kULog) *format = ExportFormat::kPx4;
  if (log.format == LogFormat::kDataFlash) *format = ExportFormat::kArduPilot;
  return log.format != LogFormat::kNotALog;
}

// As said at SeriesSlot. Refuses (CLI::ValidationError), where the export
// is the log's own firmware's, an --export-instance that the device's
// stored ID binds elsewhere or that holds another device's ID, and a
// compass with no slot left. `taken`: the slots given to the compasses
// before it (this one's added).
SeriesSlot SlotFor(const ExportCommandOptions& given, const LogContents& log,
                   int index, std::vector<int>* taken) {
  SeriesSlot out;
  out.export_options = given;
  ExportFormat f = ExportFormat::kPx4;
  if (!LogFirmware(log, &f) || index < 0 ||
      index >= static_cast<int>(log.device_ids.size()))
    return out;
  const bool exporting = given.given && given.options.format == f;
  const std::uint32_t id = log.device_ids[index];
  const CompassSlot c = FindCompassSlot(
      f, log.parameters, id, log.instances[index], *taken, log.external[index]);
  const std::string series =
      log.magnetometers[index] +
      (id != 0 ? " (device ID " + std::to_string(id) + ")" : "");
  std::string reason = c.reason;
  int slot = c.slot;
  if (id == 0) {
    // Nothing binds the series to a slot: the one asked for, else the
    // series' instance, said as a guess.
    slot = exporting && given.instance_given
               ? given.options.instance
               : std::min(log.instances[index], MaxExportInstance(f));
    reason = "the log gives no device ID for it: slot " + std::to_string(slot) +
             (exporting && given.instance_given
                  ? " as " + given.instance_option + " gives"
                  : " by its instance number") +
             "; check that the firmware's slot " + std::to_string(slot) +
             " is this compass";
    if (std::find(taken->begin(), taken->end(), slot) != taken->end()) {
      // Another compass of this run has that slot: never two in one.
      if (exporting) {
        throw CLI::ValidationError(
            given.instance_option,
            series + " has no device ID, and its slot " + std::to_string(slot) +
                " is another compass's of this log: give --instance N "
                "and --export-instance of a free slot");
      }
      out.note = "firmware slot: " + series +
                 ": none: it has no device ID and slot " +
                 std::to_string(slot) + " is another compass's";
      return out;
    }
    const CompassSlot free =
        FindCompassSlot(f, log.parameters, 0, slot, *taken);
    if (free.slot != slot) {
      reason += " (its stored ID is another device's)";
    }
  } else if (exporting && given.instance_given) {
    const int n = given.options.instance;
    if (c.by_id && c.slot != n) {
      throw CLI::ValidationError(
          given.instance_option,
          std::to_string(n) + ": " + series + " owns slot " +
              std::to_string(c.slot) + " (" + c.reason +
              "): the firmware would not apply slot " + std::to_string(n) +
              " to it; give " + std::to_string(c.slot) +
              " or leave the option out");
    }
    if (!c.by_id &&
        FindCompassSlot(f, log.parameters, 0, n, *taken).slot != n) {
      throw CLI::ValidationError(
          given.instance_option,
          std::to_string(n) + ": that slot holds another device's ID (" +
              std::string(f == ExportFormat::kPx4
                              ? "CAL_MAG" + std::to_string(n) + "_ID"
                              : "COMPASS_DEV_ID*") +
              "), not that of " + series);
    }
    if (!c.by_id)
      reason = "given by " + given.instance_option + " (" + c.reason + ")";
    slot = n;
  } else if (slot < 0) {
    if (exporting) {
      throw CLI::ValidationError(given.instance_option,
                                 series + ": no sensor slot: " + c.reason);
    }
    out.note = "firmware slot: " + series + ": none: " + c.reason;
    return out;
  }
  taken->push_back(slot);
  out.known = true;
  out.firmware.format = f;
  out.firmware.instance = slot;
  out.firmware.device_id = id;
  out.firmware.priority = c.priority;
  if (exporting) {
    out.firmware.system_id = given.options.system_id;
    out.firmware.component_id = given.options.component_id;
    out.export_options.options = out.firmware;
  }
  const std::string slot_name =
      f == ExportFormat::kPx4
          ? "CAL_MAG" + std::to_string(slot) + "_*"
          : "COMPASS_*" +
                (slot == 0 ? std::string() : std::to_string(slot + 1));
  out.json = {{"format", ToString(f)},
              {"slot", slot},
              {"parameters", slot_name},
              {"device_id", id},
              {"by_id", c.by_id},
              {"priority", c.priority >= 0 ? nlohmann::json(c.priority)
                                           : nlohmann::json(nullptr)},
              {"reason", reason}};
  out.note = "firmware slot: " + series + " to " + slot_name + ": " + reason;
  return out;
}

// The mounting check of a log's compass (CheckLogMounting) into its JSON
// ("mounting", its warning) and report, and for PX4 the rotation found
// into the export of the log's own firmware.
void AddMounting(const CalibrateInput& input, const Dataset& data,
                 const LogContents& log, int index, const SeriesSlot& slot,
                 const ModelField& model, CalibrateOutput* out,
                 ExportCommandOptions* export_options) {
  if (log.format == LogFormat::kNotALog || !out->results.calibration) return;
  const MountingResult m =
      CheckLogMounting(data, *out->results.calibration, log, index,
                       slot.known ? slot.firmware.instance : -1,
                       model.used ? model.earth.inclination_deg
                                  : std::numeric_limits<double>::quiet_NaN());
  if (m.json.is_null()) return;
  out->json["mounting"] = m.json;
  AppendWarnings(m.warnings, &out->json);
  for (const Warning& w : m.warnings)
    InsertReportLine("warning: " + w.message, &out->report);
  if (!m.line.empty()) InsertReportLine(m.line, &out->report);
  if (m.export_rotation >= 0 && log.format == LogFormat::kULog &&
      export_options->given &&
      export_options->options.format == ExportFormat::kPx4) {
    export_options->options.rotation = m.export_rotation;
  }
}

// A log of several compasses (--instance all, the default for one): each
// calibrated as a dataset of its own under the one field, reported with its
// device ID and slot, and all exported into one file (none where one
// compass determines no calibration). Exit status 0 where every compass is
// calibrated, else kExitNoCalibration.
int CalibrateCompasses(const CalibrateInput& input,
                       const CalibrateOutputs& outputs,
                       const std::vector<Dataset>& datasets,
                       const std::vector<int>& indices, const LogContents& log,
                       const CalibrateOptions& options, const ModelField& model,
                       StageTimer* timer) {
  const ExportCommandOptions& given = outputs.export_options;
  const bool exporting = given.given;
  const int n = static_cast<int>(datasets.size());
  const std::string many =
      input.file + " has " + std::to_string(n) + " compasses";
  if (exporting && given.instance_given) {
    throw CLI::ValidationError(
        given.instance_option,
        "names one slot, and " + many +
            ", each exported to the slot its device ID owns: give "
            "--instance N to export one compass (to a slot its stored ID "
            "does not bind elsewhere)");
  }
  if (exporting &&
      MaxExportInstance(given.options.format) !=
          std::numeric_limits<int>::max() &&
      n > MaxExportInstance(given.options.format) + 1) {
    throw CLI::ValidationError(
        "--export",
        many + ", and " + std::string(ToString(given.options.format)) +
            " has " +
            std::to_string(MaxExportInstance(given.options.format) + 1) +
            " compass slots: give --instance N, one run a compass");
  }
  if (exporting && MaxExportInstance(given.options.format) ==
                       std::numeric_limits<int>::max()) {
    throw CLI::ValidationError(
        "--export", std::string(ToString(given.options.format)) +
                        " holds one calibration a file, and " + many +
                        ": give --instance N, one run a compass");
  }
  // The slots first: a refusal before any fit.
  std::vector<SeriesSlot> slots;
  std::vector<int> taken;
  for (int k = 0; k < n; ++k)
    slots.push_back(SlotFor(given, log, indices[k], &taken));
  ExportFormat own = ExportFormat::kPx4;
  std::vector<std::string> export_notes(n);
  if (exporting && !(LogFirmware(log, &own) && own == given.options.format)) {
    // Another firmware's format than the log's: its slots in the log's
    // order, said as a guess.
    for (int k = 0; k < n; ++k) {
      slots[k].export_options.options.instance = k;
      export_notes[k] = log.magnetometers[indices[k]] + " to slot " +
                        std::to_string(k) + " of " +
                        ToString(given.options.format) +
                        " in the log's order (the log is another firmware's: "
                        "check the slots)";
    }
  } else {
    for (int k = 0; k < n; ++k) export_notes[k] = slots[k].note;
  }
  std::vector<CompassRun> runs;
  nlohmann::json compasses = nlohmann::json::array();
  std::string text;
  std::vector<std::string> failed;
  for (int k = 0; k < n; ++k) {
    runs.push_back(RunCompass(input, outputs, datasets[k], log, options, model,
                              outputs.print_report, timer));
    CalibrateOutput& out = runs.back().out;
    const int index = indices[k];
    AddMounting(input, runs.back().Readings(datasets[k]), log, index, slots[k],
                model, &out, &slots[k].export_options);
    const std::uint32_t id = log.device_ids[index];
    if (!slots[k].note.empty()) InsertReportLine(slots[k].note, &out.report);
    nlohmann::json entry = {{"log_index", index},
                            {"series", log.magnetometers[index]},
                            {"device_id", id}};
    if (!slots[k].json.is_null()) entry["firmware_slot"] = slots[k].json;
    entry.update(out.json);
    out.json = entry;
    compasses.push_back(entry);
    if (!out.results.calibration || runs.back().current.failed)
      failed.push_back(log.magnetometers[index]);
    text += "== compass " + std::to_string(k + 1) + " of " + std::to_string(n) +
            ": " + log.magnetometers[index] +
            (id != 0 ? ", device ID " + std::to_string(id)
                     : ", no device ID in the log") +
            " ==\n" + out.report + (k + 1 < n ? "\n" : "");
  }
  nlohmann::json json = {{"source", input.file},
                         {"compasses", compasses},
                         {"status", failed.empty() ? "ok" : "no_calibration"},
                         {"calibrated", n - static_cast<int>(failed.size())}};
  if (!failed.empty()) json["failed"] = failed;
  if (!model.json.is_null()) AddFieldSource(model, &json);
  json["log_series"] = {{"magnetometers", log.magnetometers},
                        {"instances", indices}};
  // Every output made in memory before the first is written.
  std::string export_text;
  std::vector<ExportInput> export_inputs;
  std::vector<ExportResult> export_results;
  bool any_current = false;
  for (const CompassRun& run : runs) any_current |= run.current.applied;
  if (exporting && failed.empty()) {
    // The firmware's compensation type applies to every compass: where one
    // is compensated, the others get k = 0 (not a stored coefficient left
    // in force).
    for (int k = 0; k < n; ++k) {
      export_inputs.push_back(ExportInputOf(*runs[k].out.results.calibration,
                                            runs[k].out.results.units,
                                            datasets[k].source));
      export_inputs.back().has_current_compensation = any_current;
      AddCurrentToExport(runs[k].current, log, &export_inputs.back());
      export_results.push_back(
          RenderExport(export_inputs.back(), slots[k].export_options));
    }
    export_text = JoinExports(given.options.format, export_results);
  }
  if (!outputs.report_dir.empty()) {
    std::string rows;
    for (int k = 0; k < n; ++k) {
      const std::string folder = CompassFolder(outputs.report_dir, k);
      const StillRecording still = runs[k].Still(datasets[k]);
      RunReport(runs[k].Calibrated(datasets[k]), runs[k].out.results, folder,
                input.report, ProgressWanted(outputs.quiet_progress),
                &runs[k].out.json,
                runs[k].Context(log, slots[k], &still, any_current));
      const nlohmann::json& e = compasses[k];
      rows +=
          "<tr><td><a href=\"compass" + std::to_string(k) + "/index.html\">" +
          Html(log.magnetometers[indices[k]]) + "</a></td><td>" +
          std::to_string(log.device_ids[indices[k]]) + "</td><td>" +
          Html(e.contains("firmware_slot")
                   ? e["firmware_slot"]["parameters"].get<std::string>() +
                         ": " + e["firmware_slot"]["reason"].get<std::string>()
                   : std::string("-")) +
          "</td><td>" + Html(MountingCell(e)) + "</td><td>" +
          Html(CurrentCell(e)) + "</td><td>" +
          (runs[k].out.results.calibration && !runs[k].current.failed
               ? "calibrated"
               : "no calibration") +
          "</td></tr>\n";
    }
    const std::string page =
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>magcal: " +
        Html(input.file) + "</title></head><body>\n<h1>" + Html(input.file) +
        ": " + std::to_string(n) + " compasses</h1>\n" +
        (model.text.empty() ? std::string()
                            : "<p>" + Html(model.text) + "</p>\n") +
        "<table border=\"1\">\n<tr><th>series</th><th>device ID</th><th>export "
        "slot</th><th>mounting</th><th>battery "
        "current</th><th>status</th></tr>\n" +
        rows +
        "</table>\n<p>Each compass's report: its folder. The run's JSON: "
        "<a href=\"result.json\">result.json</a>.</p>\n</body></html>\n";
    WriteFileAtomic(
        (std::filesystem::path(outputs.report_dir) / "result.json").string(),
        json.dump(2) + "\n");
    WriteFileAtomic(
        (std::filesystem::path(outputs.report_dir) / "index.html").string(),
        page);
    std::cerr
        << "report: "
        << (std::filesystem::path(outputs.report_dir) / "index.html").string()
        << " (" << n << " compasses)\n";
    timer->Lap("report");
  }
  const bool export_to_stdout = exporting && outputs.export_path == "-";
  if (export_to_stdout && outputs.print_report) {
    WriteResults(outputs.json_path, json, true, text);
    std::cerr << text;
  } else {
    WriteResults(outputs.json_path, json, !outputs.print_report, text);
  }
  if (exporting) {
    if (!failed.empty()) {
      std::cerr << "export: nothing written: " << failed.size() << " of " << n
                << " compasses determine no calibration (";
      for (std::size_t i = 0; i < failed.size(); ++i)
        std::cerr << (i ? ", " : "") << failed[i];
      std::cerr << ")"
                << (static_cast<int>(failed.size()) < n
                        ? "; give --instance N to export the others one by one"
                        : "")
                << "\n";
    } else {
      WriteFileAtomic(outputs.export_path, export_text);
      for (int k = 0; k < n; ++k) {
        for (const Warning& w : export_results[k].warnings) {
          std::cerr << "export: " << log.magnetometers[indices[k]]
                    << ": warning: " << w.message << "\n";
        }
      }
      for (const std::string& note : export_notes) {
        if (!note.empty()) std::cerr << "export: " << note << "\n";
      }
    }
  }
  timer->Lap("write");
  if (input.timings) PrintTimings(timer->timings(), std::cerr);
  return failed.empty() ? 0 : kExitNoCalibration;
}

}  // namespace magcal::cli
