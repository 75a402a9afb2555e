// magcal: calibrate 3-axis magnetometers from turntable or free-rotation data.
#include <CLI/CLI.hpp>
#include <chrono>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "cli/commands/commands.h"
#include "cli/io.h"
#include "cli/suggest.h"
#include "magcal/error.h"

int main(int argc, char** argv) {
  magcal::cli::MainStart() = std::chrono::steady_clock::now();
  // An interrupted run leaves no temporary file behind.
  magcal::cli::InstallSignalCleanup();
  CLI::App app{
      "magcal: calibration of 3-axis magnetometers (multi-position static "
      "test, ellipsoid fits)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "magcal 0.1.0");
  // Runners in the order their subcommands were added.
  const std::vector<magcal::cli::Runner> runners = {
      magcal::cli::AddCalibrateCommand(app),
      magcal::cli::AddSimulateCommand(app),
      magcal::cli::AddReportCommand(app),
      magcal::cli::AddAllanCommand(app),
      magcal::cli::AddExportCommand(app),
      magcal::cli::AddApplyCommand(app),
      magcal::cli::AddBatchCommand(app),
      magcal::cli::AddImuCommand(app),
      magcal::cli::AddFieldCommand(app),
  };
  const std::vector<CLI::App*> subcommands =
      app.get_subcommands([](CLI::App*) { return true; });
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    if (code != 0) {
      std::cerr << magcal::cli::Suggestions(
          app, std::vector<std::string>(argv + 1, argv + argc));
    }
    return code == 0 ? 0 : 2;
  }
  try {
    for (std::size_t i = 0; i < runners.size(); ++i) {
      if (subcommands[i]->parsed()) return runners[i]();
    }
  } catch (const CLI::ValidationError& e) {
    std::cerr << "magcal: " << e.what() << "\n";
    return 2;
  } catch (const magcal::InputError& e) {
    std::cerr << "magcal: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "magcal: error: " << e.what() << "\n";
    return 1;
  }
  return 2;
}
