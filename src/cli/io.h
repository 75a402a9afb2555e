// File input and output of the magcal program: the options that say how to
// read a CSV file, and output files never half-written.
#ifndef MAGCAL_CLI_IO_H_
#define MAGCAL_CLI_IO_H_

#include <CLI/CLI.hpp>
#include <array>
#include <fstream>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "magcal/csv.h"
#include "magcal/warning.h"

namespace magcal::cli {

class TemporaryFile;

// An output file written as a stream and never left half-written: the
// bytes go to a temporary file in the same folder (PATH.tmp-XXXXXXXX) that
// Commit() renames into place. A writer destroyed without Commit() (an
// exception on the way) removes its temporary file, and a file already at
// `path` is left as it was. "-" = standard output, written as it comes.
// The temporary file is removed on SIGINT/SIGTERM too (TemporaryFile). The
// check that an output does not name an input (RefuseOverwritingInputs) is
// the caller's, before the writer is made.
class AtomicFileWriter {
 public:
  // Opens the temporary file; throws std::runtime_error naming the path.
  explicit AtomicFileWriter(const std::string& path);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  std::ostream& stream();
  // Throws std::runtime_error ("PATH: write failed") if a write to the
  // temporary file has failed (a full disk, a file size limit).
  void ThrowIfFailed() const;
  // Flushes and closes the temporary file and renames it to the path;
  // throws std::runtime_error naming the path on failure.
  void Commit();

 private:
  std::string path_;
  std::string tmp_;  // empty for standard output
  std::vector<char> buffer_;
  std::ofstream file_;
  std::unique_ptr<TemporaryFile> registered_;  // removed on a signal
  bool committed_ = false;
};

// Writes `content` to `path` ("-" = standard output) through an
// AtomicFileWriter, so that a failure leaves no partial file. Throws
// std::runtime_error naming the path on failure.
void WriteFileAtomic(const std::string& path, const std::string& content);

// A command's results: `json` to `json_path` when one is given
// (WriteFileAtomic; "-" = standard output) and, unless `quiet`, the readable
// `report` to standard output, or to standard error when the JSON goes to
// standard output.
void WriteResults(const std::string& json_path, const nlohmann::json& json,
                  bool quiet, const std::string& report);
// The --json option of the commands that write JSON.
void AddJsonOption(CLI::App* cmd, std::string* json_path);
// Appends `warnings` to a JSON's "warnings" (the messages) and
// "warning_codes" (their names), creating the two where absent.
void AppendWarnings(const std::vector<Warning>& warnings, nlohmann::json* json);
// Inserts `line`, indented by two spaces, after the first line of a text
// report (at its end where it has one line); an empty report stays empty.
void InsertReportLine(const std::string& line, std::string* report);

// A folder that a command writes several files into (the report's): the
// names it may write or remove there. An input or another output of the run
// that lies in the folder under such a name is refused.
struct OutputFolder {
  std::string option;  // "--report"
  std::string path;
  std::function<bool(const std::string& name)> owns;
};

// Refuses (CLI::ValidationError, exit status 2, before anything is read or
// written) a run whose outputs would write over one of its inputs or over
// each other: an output that names an input, or another output, by the same
// path, another spelling of it, or a link to the same file (same device and
// inode); and an input or output file that lies in one of `folders` under a
// name the folder's writer owns. `outputs` pairs the option's name
// ("--json") with its path; "-" (standard output) and empty paths are
// skipped.
void RefuseOverwritingInputs(
    const std::vector<std::string>& inputs,
    const std::vector<std::pair<std::string, std::string>>& outputs,
    const std::vector<OutputFolder>& folders = {});

// The temporary files of a run, removed when a signal (SIGINT, SIGTERM,
// SIGHUP) ends the program: InstallSignalCleanup() sets the handlers (once,
// in main); a TemporaryFile registers a path for its lifetime (at most 64 at
// once; more are not removed on a signal, only by their owners).
void InstallSignalCleanup();
class TemporaryFile {
 public:
  explicit TemporaryFile(const std::string& path);
  ~TemporaryFile();  // unregisters; the owner removes or renames the file
  TemporaryFile(const TemporaryFile&) = delete;
  TemporaryFile& operator=(const TemporaryFile&) = delete;

 private:
  int slot_ = -1;
};

// Options shared by the commands that read a CSV file (--columns,
// --delimiter, --no-header, --units, --skip-lines, --skip-rows).
struct InputOptions {
  std::string columns;    // "mx,my,mz", or positions "1,2,3"
  std::string delimiter;  // ",", ";", "tab", "space"; empty: detected
  std::string units;      // "gauss", "mG", "uT", "nT", "raw"; empty: none
  ReadOptions read;
  // Fills read.field_columns (or field_positions, for three 1-based
  // positions), read.delimiter and read.units; throws CLI::ValidationError
  // naming the option.
  ReadOptions Resolve() const;
};
void AddInputOptions(CLI::App* cmd, InputOptions* options);

// The three field column names of `text` ("mx,my,mz"), the value of
// `option`; throws CLI::ValidationError naming the option otherwise.
std::array<std::string, 3> ParseColumnNames(const std::string& text,
                                            const std::string& option);

// The sample rate of a static record from its time stamps (Sample::t_s),
// (M - 1) / (t_M - t_1), into *rate_hz, and in *note the rate and the spread
// of the intervals, for the report. False when the samples have no time
// stamps (or fewer than two).
bool RateFromTimeStamps(const std::vector<Sample>& samples, double* rate_hz,
                        std::string* note);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_IO_H_
