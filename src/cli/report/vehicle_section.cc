// The page's section on the compass in its vehicle, from the run's JSON:
// the log's series and device ID, the firmware slot, the field from the
// World Magnetic Model, the mounting rotation, the battery current's field
// and the still intervals found.
#include <cmath>
#include <string>
#include <vector>

#include "cli/report/report_parts.h"
#include "internal/text_format.h"

namespace magcal::cli::internal {
namespace {

// A number of the JSON, or "-" where null or absent.
std::string Value(const nlohmann::json& j, const char* key, int digits) {
  if (!j.contains(key) || !j[key].is_number()) return "-";
  return magcal::internal::Format("%.*f", digits, j[key].get<double>());
}

std::string General(const nlohmann::json& v) {
  return v.is_number() ? Short(v.get<double>()) : std::string("-");
}

// "(a, b, c)" of a JSON array of three numbers.
std::string Triple(const nlohmann::json& v) {
  if (!v.is_array() || v.size() != 3) return "-";
  return "(" + General(v[0]) + ", " + General(v[1]) + ", " + General(v[2]) +
         ")";
}

std::string Text(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : "";
}

// `s` ending in one full stop.
std::string Sentence(const std::string& s) {
  return !s.empty() && s.back() == '.' ? s : s + ".";
}

// ", device ID N (0xN)" of `j`'s device_id, or that the log gives none.
std::string DeviceId(const nlohmann::json& j) {
  if (!j.contains("device_id") || !j["device_id"].is_number()) return "";
  const auto id = j["device_id"].get<std::uint64_t>();
  return id != 0 ? ", device ID " + std::to_string(id) +
                       magcal::internal::Format(
                           " (0x%llx)", static_cast<unsigned long long>(id))
                 : std::string(", no device ID in the log");
}

// "47.37000 deg N" of a signed latitude (`pos`, `neg`: N, S).
std::string Degrees(const nlohmann::json& j, const char* key, char pos,
                    char neg) {
  if (!j.contains(key) || !j[key].is_number()) return "-";
  const double v = j[key].get<double>();
  return magcal::internal::Format("%.5f deg %c", std::abs(v),
                                  v < 0.0 ? neg : pos);
}

bool Calibrated(const nlohmann::json& r) {
  return r.contains("calibration") && !r["calibration"].is_null();
}

std::string SeriesItem(const nlohmann::json& r) {
  if (r.contains("series")) {
    // One compass of a log of several.
    return "Series <code>" + Html(Text(r, "series")) + "</code>" + DeviceId(r) +
           ".";
  }
  if (!r.contains("log_series")) return "";
  const nlohmann::json& l = r["log_series"];
  if (!l.contains("magnetometers") || !l.contains("instance")) return "";
  const int k = l["instance"].get<int>();
  std::string s = "Series " + std::to_string(k) + " of the log's " +
                  std::to_string(l["magnetometers"].size()) +
                  " magnetometer series:";
  for (std::size_t i = 0; i < l["magnetometers"].size(); ++i) {
    const std::string name = l["magnetometers"][i].get<std::string>();
    s += (i ? ", " : " ") + std::string(static_cast<int>(i) == k ? "<b>" : "") +
         "<code>" + Html(name) + "</code>" +
         (static_cast<int>(i) == k ? "</b>" : "");
  }
  return s + " (--instance N for another, --instance all for every one).";
}

std::string SlotItem(const nlohmann::json& r) {
  if (!r.contains("firmware_slot")) return "";
  const nlohmann::json& f = r["firmware_slot"];
  std::string s =
      "Firmware slot: <code>" + Html(Text(f, "parameters")) + "</code>";
  // A log's one compass: its device ID here (a vehicle's: in its series).
  if (!r.contains("series")) s += DeviceId(f);
  if (f.contains("priority") && f["priority"].is_number())
    s += ", priority " + std::to_string(f["priority"].get<int>());
  return s + ": " + Html(Text(f, "reason")) + ".";
}

std::string FieldItem(const nlohmann::json& r) {
  if (!r.contains("field_source")) return "";
  const nlohmann::json& f = r["field_source"];
  if (Text(f, "from") != "world_magnetic_model") {
    return "Field: not from the World Magnetic Model: " +
           Html(Sentence(Text(f, "reason")));
  }
  const std::string where =
      Text(f, "position_from") == "gps"
          ? "the log's GPS, " +
                (f.contains("fixes") && f["fixes"].get<long long>() != 1
                     ? "median of " +
                           std::to_string(f["fixes"].get<long long>()) +
                           " 3-D fixes"
                     : std::string("its one 3-D fix"))
          : std::string("--location");
  const std::string above =
      Text(f, "height_above") == "ellipsoid"        ? " above the ellipsoid"
      : Text(f, "height_above") == "mean_sea_level" ? " above mean sea level"
                                                    : std::string();
  const std::string zone = Text(f, "declination_zone");
  return "Field from the World Magnetic Model (WMM2025) at " +
         Degrees(f, "latitude_deg", 'N', 'S') + ", " +
         Degrees(f, "longitude_deg", 'E', 'W') + ", " +
         Value(f, "height_km", 3) + " km" + above + " (" + Html(where) +
         "), year " + Value(f, "year", 3) +
         ": F = " + General(f.value("field", nlohmann::json())) + " " +
         Html(Text(f, "units")) + " (" + Value(f, "total_nt", 1) +
         " nT), inclination " + Value(f, "inclination_deg", 2) +
         " deg, declination " + Value(f, "declination_deg", 2) +
         " deg (true heading = magnetic heading + declination" +
         (zone.empty() || zone == "normal"
              ? std::string()
              : "; the model's declination zone: " + Html(zone)) +
         ").";
}

std::string MountingItem(const nlohmann::json& r) {
  if (!r.contains("mounting")) return "";
  const nlohmann::json& m = r["mounting"];
  std::string s = "Mounting rotation: <b>" + Html(Text(m, "status")) + "</b>";
  if (m.contains("best") && Text(m, "status") == "determined") {
    const nlohmann::json& b = m["best"];
    const nlohmann::json& q = m["second"];
    s += ": " + std::to_string(b["id"].get<int>()) + " <code>" +
         Html(b["name"].get<std::string>()) +
         "</code> aligns the calibrated field's dip" +
         (m.value("against_inclination", false)
              ? " with the model's inclination (" +
                    Value(m, "inclination_deg", 2) + " deg)"
              : std::string(" (constant over the attitudes)")) +
         ", RMS " + Value(b, "dip_rms_deg", 2) + " deg; next " +
         std::to_string(q["id"].get<int>()) + " <code>" +
         Html(q["name"].get<std::string>()) + "</code>, RMS " +
         Value(q, "dip_rms_deg", 2) + " deg" +
         (m.contains("margin") && m["margin"].is_number()
              ? " (" + Value(m, "margin", 1) + " times the best's)"
              : std::string()) +
         ", over " + std::to_string(m.value("samples", 0)) +
         " samples tilted up to " + Value(m, "tilt_range_deg", 1) + " deg";
    if (m.contains("parameter") && m["parameter"].is_string()) {
      s += "; the log's <code>" + Html(m["parameter"].get<std::string>()) +
           "</code> = " + Value(m, "logged", 0);
      if (m.contains("agrees") && m["agrees"].is_boolean())
        s += m["agrees"].get<bool>() ? ", the same"
                                     : ", <b>another</b> (see the warnings)";
    }
    if (m.contains("export_rotation") && Calibrated(r))
      s += "; the PX4 parameters carry rotation " +
           std::to_string(m["export_rotation"].get<int>());
    return s + ".";
  }
  return s + ": " + Html(Sentence(Text(m, "reason")));
}

std::string CurrentItem(const nlohmann::json& r) {
  if (!r.contains("current_compensation")) return "";
  const nlohmann::json& c = r["current_compensation"];
  std::string s = "Battery current: <b>" + Html(Text(c, "status")) + "</b>";
  if (!c.contains("per_amp"))
    return s + ": " + Html(Sentence(Text(c, "message")));
  const std::string units = Html(Text(c, "units"));
  s += ": k = " + Triple(c["per_amp"]) + " &plusmn; " +
       Triple(c["per_amp_std"]) + " " + units;
  if (c.contains("current_a"))
    s += " over " + Value(c["current_a"], "min", 1) + "-" +
         Value(c["current_a"], "max", 1) + " A";
  if (c.contains("heading_error_deg")) {
    s += "; heading error up to " +
         Value(c["heading_error_deg"], "without", 2) + " deg without it, " +
         Value(c["heading_error_deg"], "with", 2) + " deg (1 sigma) with it";
    if (!c["heading_error_deg"].value("horizontal_field_known", true))
      s += " (no inclination known: F stands in for the horizontal field)";
  }
  if (c.contains("norm_rms_relative")) {
    const nlohmann::json& n = c["norm_rms_relative"];
    if (n["without"].is_number() && n["with"].is_number())
      s += magcal::internal::Format(
          "; norm spread %.3g %% without, %.3g %% with",
          100.0 * n["without"].get<double>(), 100.0 * n["with"].get<double>());
  }
  if (!c.value("applied", false)) {
    s += "; not applied (see the warnings)";
  } else if (Calibrated(r)) {
    s += "; <b>applied</b>: the calibration's offset is the one at zero "
         "current, and "
         "the firmware parameters carry k";
  } else {
    s += "; taken out of the readings, but they determine no calibration";
  }
  return s + ".";
}

std::string StillItem(const nlohmann::json& r) {
  if (!r.contains("static_detect")) return "";
  return "Still intervals (--static-detect): " +
         Html(Sentence(Text(r["static_detect"], "summary"))) +
         " The figure of the <a href='#fig-still_intervals'>still "
         "intervals</a> shows them "
         "over the recording.";
}

}  // namespace

void VehicleSection(const nlohmann::json& result, std::ostream& h) {
  std::vector<std::string> items;
  for (std::string (*item)(const nlohmann::json&) :
       {SeriesItem, SlotItem, FieldItem, MountingItem, CurrentItem,
        StillItem}) {
    const std::string s = item(result);
    if (!s.empty()) items.push_back(s);
  }
  if (items.empty()) return;
  // A CSV recording's still intervals alone: not a vehicle's.
  const bool recording_only =
      items.size() == 1 && result.contains("static_detect");
  h << "<section id='vehicle'>\n<h2>"
    << (recording_only ? "The recording" : "The compass in its vehicle")
    << "</h2>\n<ul>\n";
  for (const std::string& s : items) h << "<li>" << s << "</li>\n";
  h << "</ul>\n</section>\n";
}

}  // namespace magcal::cli::internal
