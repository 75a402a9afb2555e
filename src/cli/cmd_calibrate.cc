// magcal calibrate FILE.csv [--json OUT|-]
#include <iostream>
#include <memory>
#include <string>

#include "cli/calibrate.h"
#include "cli/commands.h"
#include "cli/io.h"
#include "magcal/csv.h"

namespace magcal::cli {
namespace {
// The warning that says why there is no calibration ("no calibration: ..."),
// else all warnings.
std::string NoCalibrationReason(const nlohmann::json& json) {
  const std::string prefix = "no calibration: ";
  std::string all;
  for (const auto& w : json.at("warnings")) {
    const std::string text = w.get<std::string>();
    if (text.rfind(prefix, 0) == 0) return text.substr(prefix.size());
    all += (all.empty() ? "" : "; ") + text;
  }
  return all.empty() ? "no estimator applies to these data" : all;
}
}  // namespace

Runner AddCalibrateCommand(CLI::App& app) {
  struct Args {
    std::string input;
    std::string json_path;
    bool quiet = false;
    InputOptions input_options;
    CalibrateOptions options;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate",
      "Calibrate from a CSV file: turntable (sweep,angle_deg,bx,by,bz) or "
      "free rotation (bx,by,bz)");
  cmd->add_option("file", args->input, "Input CSV file")->required();
  cmd->add_option("--json", args->json_path,
                  "Write the result as JSON to this file ('-' = stdout)");
  cmd->add_flag("-q,--quiet", args->quiet, "Do not print the report");
  AddInputOptions(cmd, &args->input_options);
  return [args]() {
    const Dataset data = ReadCsv(args->input, args->input_options.Resolve());
    const CalibrateOutput out = RunCalibrate(data, args->options);
    if (out.json.at("calibration").at("method") == "none") {
      // No calibration: say why, write no output file, exit 1 (a script
      // must not take the identity for a result).
      if (!args->quiet) std::cerr << out.report;
      std::cerr << "magcal: error: " << data.source
                << ": no calibration could be computed: "
                << NoCalibrationReason(out.json) << "\n";
      return 1;
    }
    const bool json_to_stdout = args->json_path == "-";
    if (!args->json_path.empty()) {
      WriteFileAtomic(args->json_path, out.json.dump(2) + "\n");
    }
    if (!args->quiet) (json_to_stdout ? std::cerr : std::cout) << out.report;
    return 0;
  };
}

}  // namespace magcal::cli
