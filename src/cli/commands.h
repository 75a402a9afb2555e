// The magcal program's subcommands. Each Add*Command registers a subcommand
// on the app and returns the function that runs it after parsing; the
// function returns the exit status: 0 with a usable calibration (or for
// commands that calibrate nothing), 1 bad input, 2 usage, 3 the input was
// read but does not determine a calibration (calibrate, report: the JSON
// and the report are still written and say why). Usage errors are CLI11's;
// InputError and other exceptions are caught in main.
#ifndef MAGCAL_CLI_COMMANDS_H_
#define MAGCAL_CLI_COMMANDS_H_

#include <functional>

#include <CLI/CLI.hpp>

#include "cli/html_report.h"

namespace magcal::cli {

using Runner = std::function<int()>;

// Exit status: the input was read but determines no calibration.
constexpr int kExitNoCalibration = 3;

Runner AddAllanCommand(CLI::App& app);
Runner AddCalibrateCommand(CLI::App& app);
Runner AddSimulateCommand(CLI::App& app);
Runner AddReportCommand(CLI::App& app);

// The report options shared by `report` and `calibrate --report`.
void AddReportOptions(CLI::App* cmd, ReportCommandOptions* options);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_COMMANDS_H_
