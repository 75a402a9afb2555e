// JSON and report of the known-angle turntable fit for `magcal calibrate
// --turntable` (include/magcal/turntable_fit.h).
#ifndef MAGCAL_CLI_TURNTABLE_JSON_H_
#define MAGCAL_CLI_TURNTABLE_JSON_H_

#include <ostream>

#include <nlohmann/json.hpp>

#include "magcal/sweep_data.h"
#include "magcal/turntable_fit.h"

namespace magcal::cli {

// The `turntable` object of the calibrate JSON (keys in the README).
nlohmann::json TurntableJson(const TurntableFitResult& r);
void TurntableReport(const TurntableFitResult& r, std::ostream& out);

// Runs the fit on `data` and adds json["turntable"], the report section and
// any warnings (prefixed "turntable: "). Free-rotation data get a
// turntable.failure and no fit.
void AddTurntableFit(const Dataset& data, const TurntableFitOptions& options,
                     nlohmann::json* json, nlohmann::json* warnings,
                     std::ostream& report);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_TURNTABLE_JSON_H_
