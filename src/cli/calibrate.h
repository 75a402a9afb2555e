// `magcal calibrate` callable without the command line (tests, fuzzers): the
// pipeline (magcal/pipeline.h) and its two views, and the command-line
// options that configure it.
#ifndef MAGCAL_CLI_CALIBRATE_H_
#define MAGCAL_CLI_CALIBRATE_H_

#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "magcal/pipeline.h"
#include "magcal/sweep_data.h"

namespace magcal::cli {

using magcal::CalibrateOptions;

struct CalibrateOutput {
  CalibrateResults results;
  nlohmann::json json;  // ToJson(results), the README's contract
  std::string report;   // TextReport(data, results)
};

// Calibrate, then the JSON and (with `text_report`; else report stays
// empty) the text views. results.timings gets the views' stages too
// ("json", "text").
CalibrateOutput RunCalibrate(const Dataset& data,
                             const CalibrateOptions& options,
                             bool text_report = true);

// The options `calibrate` and `report` share: --method, --gauge, --field,
// --robust, --bias-correction, --model, --no-fallback, --weighting,
// --reverse-angles. Each enumerated option is parsed by its enum's
// FromString. With `imu`, --method also takes "imu" (the joint fit with the
// accelerometer, cli/commands/imu.h), which sets *imu and leaves
// options->method. With `planar`, --model also takes "planar" (the 2-D
// calibration, magcal/planar_fit.h), which sets *planar and leaves
// options->fit.model.
void AddCalibrateOptions(CLI::App* cmd, CalibrateOptions* options,
                         bool* imu = nullptr, bool* planar = nullptr);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_CALIBRATE_H_
