// libFuzzer target: the whole `magcal calibrate` pipeline (ReadCsv, then
// RunCalibrate and the JSON text) on an arbitrary byte buffer. A usable
// calibration must be finite; the JSON must serialize. Built by
// scripts/fuzz.sh.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "cli/calibrate.h"
#include "magcal/csv.h"
#include "magcal/error.h"

namespace {

void CheckFinite(const nlohmann::json& values) {
  for (const auto& v : values) {
    if (v.is_array()) {
      CheckFinite(v);
    } else if (!v.is_number() || !std::isfinite(v.get<double>())) {
      std::abort();
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(bytes), size));
  magcal::Dataset data;
  try {
    data = magcal::ReadCsv(in, "fuzz.csv");
  } catch (const magcal::InputError&) {
    return 0;
  }
  const magcal::cli::CalibrateOutput out = magcal::cli::RunCalibrate(data, {});
  const nlohmann::json& c = out.json.at("calibration");
  if (c.is_null() != !out.results.calibration) std::abort();
  if (!c.is_null()) {
    CheckFinite(c.at("matrix"));
    CheckFinite(c.at("offset"));
    CheckFinite(c.at("bias"));
  }
  // What the program writes: throws (a crash here) on invalid UTF-8.
  const std::string text = out.json.dump(2);
  if (text.empty() || out.report.empty()) std::abort();
  return 0;
}
