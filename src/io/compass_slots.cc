// The export formats' names and sensor slots, where a firmware keeps a
// compass's calibration (FindCompassSlot, ArduPilotSlotWhileLogging), and
// several compasses' exports in one file (JoinExports), of
// magcal/firmware_export.h.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "magcal/firmware_export.h"
#include "magcal/flight_log.h"

namespace magcal {
namespace {

// The parameter that holds slot n's device ID.
std::string SlotIdName(ExportFormat format, int n) {
  if (format == ExportFormat::kPx4)
    return "CAL_MAG" + std::to_string(n) + "_ID";
  return n == 0 ? "COMPASS_DEV_ID" : "COMPASS_DEV_ID" + std::to_string(n + 1);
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
  for (ExportFormat f :
       {ExportFormat::kPx4, ExportFormat::kArduPilot, ExportFormat::kMatlab,
        ExportFormat::kC, ExportFormat::kJson}) {
    if (text == ToString(f)) {
      *format = f;
      return true;
    }
  }
  return false;
}

CompassSlot FindCompassSlot(
    ExportFormat format,
    const std::vector<std::pair<std::string, double>>& parameters,
    std::uint32_t device_id, int preferred, const std::vector<int>& taken,
    int external) {
  CompassSlot c;
  const bool px4 = format == ExportFormat::kPx4;
  if (!px4 && format != ExportFormat::kArduPilot) {
    c.slot = 0;
    c.reason = std::string(ToString(format)) + " has no sensor slots";
    return c;
  }
  const int slots = MaxExportInstance(format) + 1;
  std::vector<double> ids(slots);
  for (int n = 0; n < slots; ++n)
    ids[n] = LastParameter(parameters, SlotIdName(format, n));
  const auto is_taken = [&taken](int n) {
    return std::find(taken.begin(), taken.end(), n) != taken.end();
  };
  const std::string device = "device " + std::to_string(device_id);
  // Stored as int32 (PX4) or float (a DataFlash log): compared as uint32.
  // A value outside int32's and uint32's range (a float PARM) is no ID.
  const auto stored_id = [](double v) -> std::uint32_t {
    if (!(v >= -2147483648.0 && v < 4294967296.0)) return 0;
    return static_cast<std::uint32_t>(static_cast<std::int64_t>(v));
  };
  const auto holds = [&](int n) {
    return stored_id(ids[n]) != 0 && stored_id(ids[n]) == device_id;
  };
  if (!px4 && device_id != 0) {
    // ArduPilot 4.1 on (Compass::_reorder_compass_params): at every boot the
    // slots are reordered so that slot p holds the compass of priority p+1,
    // COMPASS_PRIO<p+1>_ID.
    for (int p = 0; p < slots; ++p) {
      const std::string name = "COMPASS_PRIO" + std::to_string(p + 1) + "_ID";
      if (stored_id(LastParameter(parameters, name)) != device_id) continue;
      if (is_taken(p)) {
        c.reason = name + " holds " + device +
                   ", whose slot another compass of this log takes";
        return c;
      }
      c.slot = p;
      c.by_id = true;
      c.reason = name + " holds " + device + ": ArduPilot keeps it in slot " +
                 std::to_string(p) +
                 " (its slots are ordered by priority at every boot)";
      for (int n = 0; n < slots; ++n) {
        if (n != p && holds(n)) {
          c.reason += "; until the next boot the log's " +
                      SlotIdName(format, n) +
                      " holds it: load this file after a reboot";
        }
      }
      return c;
    }
  }
  for (int n = 0; device_id != 0 && n < slots; ++n) {
    if (!holds(n)) continue;
    if (is_taken(n)) {
      c.reason = SlotIdName(format, n) + " holds " + device +
                 ", whose slot another compass of this log takes";
      return c;
    }
    c.slot = n;
    c.by_id = true;
    c.reason = SlotIdName(format, n) + " holds " + device;
    break;
  }
  if (c.slot < 0) {
    const auto is_free = [&](int n) {
      return stored_id(ids[n]) == 0 && !is_taken(n);
    };
    const std::string what =
        device_id == 0
            ? "the log gives no device ID"
            : "no " + std::string(px4 ? "CAL_MAGn_ID" : "COMPASS_DEV_ID*") +
                  " holds " + device;
    if (preferred >= 0 && preferred < slots && is_free(preferred)) {
      c.slot = preferred;
      c.reason = what + ": the series' own slot " + std::to_string(preferred) +
                 ", free";
    } else {
      for (int n = 0; n < slots && c.slot < 0; ++n) {
        if (is_free(n)) c.slot = n;
      }
      if (c.slot < 0) {
        c.reason =
            what + ", and every slot holds another device's ID or is taken";
        return c;
      }
      c.reason = what + ": the first free slot, " + std::to_string(c.slot);
    }
  }
  if (px4) {
    const std::string slot = "CAL_MAG" + std::to_string(c.slot);
    const double stored = LastParameter(parameters, slot + "_PRIO");
    if (std::isnan(stored) &&
        !std::isnan(LastParameter(parameters, slot + "_EN"))) {
      // PX4 before 1.12: CAL_MAGn_EN, no priority parameter to write.
      c.priority = -1;
    } else if (c.by_id && stored >= 0.0 && stored <= 100.0) {
      c.priority = static_cast<int>(stored);
    } else {
      c.priority = external == 1 ? 75 : 50;
    }
  }
  return c;
}

std::string JoinExports(ExportFormat format,
                        const std::vector<ExportResult>& exports) {
  if (exports.size() > 1 &&
      MaxExportInstance(format) == std::numeric_limits<int>::max()) {
    throw std::invalid_argument(std::string("export: ") + ToString(format) +
                                " holds one calibration a file");
  }
  std::string text;
  for (std::size_t i = 0; i < exports.size(); ++i) {
    std::string t = exports[i].text;
    if (i > 0 && format == ExportFormat::kPx4) {
      // QGroundControl's three header lines once.
      for (int line = 0; line < 3; ++line) {
        const std::size_t end = t.find('\n');
        t.erase(0, end == std::string::npos ? t.size() : end + 1);
      }
    }
    if (i > 0) {
      // A parameter of every compass (the compensation's type) once.
      std::string kept;
      std::size_t pos = 0;
      while (pos < t.size()) {
        std::size_t end = t.find('\n', pos);
        end = end == std::string::npos ? t.size() : end + 1;
        const std::string line = t.substr(pos, end - pos);
        const bool global =
            line.find("CAL_MAG_COMP_TYP") != std::string::npos ||
            line.rfind("COMPASS_MOTCT,", 0) == 0;
        if (!global || text.find(line) == std::string::npos) kept += line;
        pos = end;
      }
      t = kept;
    }
    text += t;
  }
  return text;
}

int ArduPilotSlotWhileLogging(
    const std::vector<std::pair<std::string, double>>& parameters,
    std::uint32_t device_id, int instance) {
  for (int n = 0; device_id != 0 && n < 3; ++n) {
    const double v =
        LastParameter(parameters, SlotIdName(ExportFormat::kArduPilot, n));
    if (v > 0.0 && v < 4294967296.0 &&
        static_cast<std::uint32_t>(v) == device_id)
      return n;
  }
  return instance;
}

}  // namespace magcal
