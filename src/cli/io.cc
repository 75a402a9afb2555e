// Output files written whole, and the options that say how to read a CSV file.
#include "cli/io.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <stdexcept>

namespace magcal::cli {

void RefuseOverwritingInputs(
    const std::vector<std::string>& inputs,
    const std::vector<std::pair<std::string, std::string>>& outputs) {
  namespace fs = std::filesystem;
  for (const auto& [option, path] : outputs) {
    if (path.empty() || path == "-") continue;
    for (const std::string& input : inputs) {
      std::error_code ec;
      const bool same = path == input || fs::equivalent(path, input, ec);
      if (same) {
        throw CLI::ValidationError(option + " " + path + " names the input file " +
                                   input + ": it would be overwritten (nothing written)");
      }
    }
  }
}

void WriteFileAtomic(const std::string& path, const std::string& content) {
  if (path == "-") {
    std::cout << content;
    std::cout.flush();
    return;
  }
  std::random_device rd;
  char suffix[32];
  std::snprintf(suffix, sizeof suffix, ".tmp-%08x", rd());
  const std::string tmp = path + suffix;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      throw std::runtime_error(path + ": cannot write: " + std::strerror(errno));
    }
    out << content;
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw std::runtime_error(path + ": write failed");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot rename into place: " + why);
  }
}

void WriteResults(const std::string& json_path, const nlohmann::json& json,
                  bool quiet, const std::string& report) {
  const bool json_to_stdout = json_path == "-";
  if (!json_path.empty()) WriteFileAtomic(json_path, json.dump(2) + "\n");
  if (!quiet) (json_to_stdout ? std::cerr : std::cout) << report;
}

ReadOptions InputOptions::Resolve() const {
  ReadOptions r = read;
  if (!columns.empty()) {
    std::stringstream ss(columns);
    std::string name;
    int i = 0;
    while (std::getline(ss, name, ',')) {
      if (i >= 3) break;
      r.field_columns[i++] = name;
    }
    if (i != 3 || std::getline(ss, name)) {
      throw CLI::ValidationError("--columns",
                                 "expected three column names, e.g. mx,my,mz");
    }
  }
  return r;
}

void AddInputOptions(CLI::App* cmd, InputOptions* options) {
  cmd->add_option("--columns", options->columns,
                  "Names of the three field columns (default bx,by,bz)");
  cmd->add_option("--skip-lines", options->read.skip_lines,
                  "Lines to skip before the header (a preamble)");
  cmd->add_option("--skip-rows", options->read.skip_rows,
                  "Data rows to skip after the header");
}

}  // namespace magcal::cli
