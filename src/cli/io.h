// File output for the magcal program: nothing half-written.
#ifndef MAGCAL_CLI_IO_H_
#define MAGCAL_CLI_IO_H_

#include <array>
#include <string>

#include <CLI/CLI.hpp>

#include "magcal/csv.h"

namespace magcal::cli {

// Writes `content` to `path` ("-" = standard output) through a temporary file
// in the same folder that is renamed into place, so that a failure leaves no
// partial file. Throws std::runtime_error naming the path on failure.
void WriteFileAtomic(const std::string& path, const std::string& content);

// Options shared by the commands that read a CSV file (--columns,
// --skip-lines, --skip-rows).
struct InputOptions {
  std::string columns;  // "mx,my,mz"
  ReadOptions read;
  // Fills read.field_columns from `columns`; throws CLI::ValidationError.
  ReadOptions Resolve() const;
};
void AddInputOptions(CLI::App* cmd, InputOptions* options);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_IO_H_
