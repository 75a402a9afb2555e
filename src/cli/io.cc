// Output files never half-written, and the options that say how to read a CSV file.
#include "cli/io.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>

namespace magcal::cli {

namespace {

namespace fs = std::filesystem;

// The path as the file system resolves it: absolute, with ".", ".." and the
// links of its existing part resolved.
fs::path Resolved(const std::string& path) {
  std::error_code ec;
  fs::path p = fs::absolute(path, ec);
  if (ec) return fs::path(path);
  fs::path r = fs::weakly_canonical(p, ec);
  if (ec) r = p.lexically_normal();
  // "r/" and "r/." are the folder "r".
  while (r.has_relative_path() && !r.has_filename()) r = r.parent_path();
  return r;
}

// True when `a` and `b` name one file: the same path, another spelling of
// it, or a link (symbolic or hard) to the same file.
bool SameFile(const std::string& a, const std::string& b) {
  if (a == b) return true;
  std::error_code ec;
  if (fs::equivalent(a, b, ec)) return true;
  return Resolved(a) == Resolved(b);
}

}  // namespace

void RefuseOverwritingInputs(
    const std::vector<std::string>& inputs,
    const std::vector<std::pair<std::string, std::string>>& outputs,
    const std::vector<OutputFolder>& folders) {
  auto written = [](const std::string& path) { return !path.empty() && path != "-"; };
  for (std::size_t k = 0; k < outputs.size(); ++k) {
    const auto& [option, path] = outputs[k];
    if (!written(path)) continue;
    for (const std::string& input : inputs) {
      if (!input.empty() && SameFile(path, input)) {
        throw CLI::ValidationError(option + " " + path + " names the input file " +
                                   input + ": it would be overwritten (nothing written)");
      }
    }
    for (std::size_t m = 0; m < k; ++m) {
      if (written(outputs[m].second) && SameFile(path, outputs[m].second)) {
        throw CLI::ValidationError(option + " " + path + " and " + outputs[m].first +
                                   " " + outputs[m].second +
                                   " name the same file: one output would replace "
                                   "the other (nothing written)");
      }
    }
  }
  for (const OutputFolder& folder : folders) {
    if (!written(folder.path)) continue;
    for (const std::string& input : inputs) {
      if (!input.empty() && SameFile(folder.path, input)) {
        throw CLI::ValidationError(folder.option + " " + folder.path +
                                   " names the input file " + input +
                                   ": it would be overwritten (nothing written)");
      }
    }
    const fs::path dir = Resolved(folder.path);
    auto refuse_inside = [&](const std::string& file, const std::string& what) {
      if (!written(file)) return;
      const fs::path p = Resolved(file);
      std::error_code ec;
      const bool inside = p.parent_path() == dir || fs::equivalent(p.parent_path(), dir, ec);
      const std::string name = p.filename().string();
      if (inside && folder.owns(name)) {
        throw CLI::ValidationError(
            folder.option + " " + folder.path + " would write or remove " + name +
            " in that folder, which is " + what + " " + file +
            " (nothing written): choose another folder");
      }
    };
    for (const std::string& input : inputs) refuse_inside(input, "the input file");
    for (const auto& [option, path] : outputs) refuse_inside(path, "the output " + option);
  }
}

namespace {

// The temporary files' stream buffer: large writes, fewer system calls.
constexpr std::size_t kWriteBufferBytes = std::size_t{1} << 20;

}  // namespace

namespace {

// The registered temporary files: a slot holds a path of its own (strdup) or
// null. The signal handler takes each path out and unlinks it; both are
// async-signal-safe (a lock-free atomic exchange, unlink).
constexpr int kTemporarySlots = 64;
std::atomic<char*> g_temporaries[kTemporarySlots];
static_assert(std::atomic<char*>::is_always_lock_free,
              "the signal handler needs lock-free slots");

extern "C" void RemoveTemporariesAndReraise(int signal_number) {
  for (std::atomic<char*>& slot : g_temporaries) {
    char* path = slot.exchange(nullptr);
    if (path != nullptr) ::unlink(path);
  }
  // The default action (the program ends with the signal's status).
  struct sigaction action {};
  action.sa_handler = SIG_DFL;
  sigemptyset(&action.sa_mask);
  ::sigaction(signal_number, &action, nullptr);
  ::raise(signal_number);
}

}  // namespace

void InstallSignalCleanup() {
  struct sigaction action {};
  action.sa_handler = RemoveTemporariesAndReraise;
  sigemptyset(&action.sa_mask);
  for (int s : {SIGINT, SIGTERM, SIGHUP}) {
    // A signal the caller ignores (nohup) stays ignored.
    struct sigaction old {};
    if (::sigaction(s, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
    ::sigaction(s, &action, nullptr);
  }
}

TemporaryFile::TemporaryFile(const std::string& path) {
  char* copy = ::strdup(path.c_str());
  if (copy == nullptr) return;
  for (int i = 0; i < kTemporarySlots; ++i) {
    char* empty = nullptr;
    if (g_temporaries[i].compare_exchange_strong(empty, copy)) {
      slot_ = i;
      return;
    }
  }
  std::free(copy);
}

TemporaryFile::~TemporaryFile() {
  if (slot_ >= 0) std::free(g_temporaries[slot_].exchange(nullptr));
}

AtomicFileWriter::AtomicFileWriter(const std::string& path) : path_(path) {
  if (path == "-") return;
  std::random_device rd;
  char suffix[32];
  std::snprintf(suffix, sizeof suffix, ".tmp-%08x", rd());
  tmp_ = path + suffix;
  registered_ = std::make_unique<TemporaryFile>(tmp_);
  buffer_.resize(kWriteBufferBytes);
  file_.rdbuf()->pubsetbuf(buffer_.data(),
                           static_cast<std::streamsize>(buffer_.size()));
  file_.open(tmp_, std::ios::binary | std::ios::trunc);
  if (!file_) {
    const std::string why = std::strerror(errno);
    tmp_.clear();  // nothing to remove
    throw std::runtime_error(path + ": cannot write: " + why);
  }
}

AtomicFileWriter::~AtomicFileWriter() {
  if (committed_ || tmp_.empty()) return;
  file_.close();
  std::remove(tmp_.c_str());
}

std::ostream& AtomicFileWriter::stream() {
  return tmp_.empty() ? std::cout : file_;
}

void AtomicFileWriter::ThrowIfFailed() const {
  if (!tmp_.empty() && !file_) {
    throw std::runtime_error(path_ + ": write failed");
  }
}

void AtomicFileWriter::Commit() {
  if (tmp_.empty()) {
    std::cout.flush();
    committed_ = true;
    return;
  }
  file_.flush();
  ThrowIfFailed();
  file_.close();
  ThrowIfFailed();
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0) {
    throw std::runtime_error(path_ + ": cannot rename into place: " +
                             std::strerror(errno));
  }
  committed_ = true;
}

void WriteFileAtomic(const std::string& path, const std::string& content) {
  AtomicFileWriter out(path);
  out.stream() << content;
  out.Commit();
}

void WriteResults(const std::string& json_path, const nlohmann::json& json,
                  bool quiet, const std::string& report) {
  const bool json_to_stdout = json_path == "-";
  if (!json_path.empty()) WriteFileAtomic(json_path, json.dump(2) + "\n");
  if (!quiet) (json_to_stdout ? std::cerr : std::cout) << report;
}

void AppendWarnings(const std::vector<Warning>& warnings,
                    nlohmann::json* json) {
  nlohmann::json& messages = (*json)["warnings"];
  nlohmann::json& codes = (*json)["warning_codes"];
  if (messages.is_null()) messages = nlohmann::json::array();
  if (codes.is_null()) codes = nlohmann::json::array();
  for (const Warning& w : warnings) {
    messages.push_back(w.message);
    codes.push_back(ToString(w.code));
  }
}

void InsertReportLine(const std::string& line, std::string* report) {
  if (report->empty()) return;
  const std::size_t eol = report->find('\n');
  report->insert(eol == std::string::npos ? report->size() : eol + 1,
                 "  " + line + "\n");
}

std::array<std::string, 3> ParseColumnNames(const std::string& text,
                                            const std::string& option) {
  std::array<std::string, 3> names;
  std::stringstream ss(text);
  std::string name;
  int i = 0;
  while (std::getline(ss, name, ',')) {
    if (i >= 3) break;
    names[i++] = name;
  }
  if (i != 3 || std::getline(ss, name)) {
    throw CLI::ValidationError(option,
                               "expected three column names, e.g. mx,my,mz");
  }
  return names;
}

void AddJsonOption(CLI::App* cmd, std::string* json_path) {
  cmd->add_option("--json", *json_path,
                  "Write the result as JSON to this file ('-' = stdout)");
}

bool RateFromTimeStamps(const std::vector<Sample>& samples, double* rate_hz,
                        std::string* note) {
  if (samples.size() < 2) return false;
  for (const Sample& s : samples) {
    if (!std::isfinite(s.t_s)) return false;
  }
  const double span = samples.back().t_s - samples.front().t_s;
  if (!(span > 0.0)) return false;
  *rate_hz = static_cast<double>(samples.size() - 1) / span;
  std::vector<double> dt;
  dt.reserve(samples.size() - 1);
  for (std::size_t i = 1; i < samples.size(); ++i) {
    dt.push_back(samples[i].t_s - samples[i - 1].t_s);
  }
  std::sort(dt.begin(), dt.end());
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "rate %.6g Hz estimated from the t_s column (no --rate): "
                "intervals min %.4g s, median %.4g s, max %.4g s; the Allan "
                "deviation assumes even sampling",
                *rate_hz, dt.front(), dt[dt.size() / 2], dt.back());
  *note = buf;
  return true;
}

namespace {

// A 1-based column position ("3"), or 0 for any other text.
int Position(const std::string& text) {
  if (text.empty() || text.size() > 6) return 0;
  for (char c : text) {
    if (c < '0' || c > '9') return 0;
  }
  return std::stoi(text);
}

}  // namespace

ReadOptions InputOptions::Resolve() const {
  ReadOptions r = read;
  // A sweep at one or two angles is read: it is a design that does not
  // determine the calibration, which the estimators name (exit status 3),
  // not bad input.
  r.min_angles_per_sweep = 1;
  if (!columns.empty()) {
    const std::array<std::string, 3> names = ParseColumnNames(columns, "--columns");
    const int p[3] = {Position(names[0]), Position(names[1]), Position(names[2])};
    if (p[0] > 0 && p[1] > 0 && p[2] > 0) {
      r.field_positions = {p[0], p[1], p[2]};
    } else if (p[0] > 0 || p[1] > 0 || p[2] > 0 || names[0] == "0" ||
               names[1] == "0" || names[2] == "0") {
      throw CLI::ValidationError(
          "--columns", "expected three column names (mx,my,mz) or three "
                       "1-based positions (1,2,3), not a mix");
    } else {
      r.field_columns = names;
    }
  }
  if (!delimiter.empty()) {
    if (delimiter == "," || delimiter == "comma") {
      r.delimiter = ',';
    } else if (delimiter == ";" || delimiter == "semicolon") {
      r.delimiter = ';';
    } else if (delimiter == "tab" || delimiter == "\\t" || delimiter == "\t") {
      r.delimiter = '\t';
    } else if (delimiter == "space" || delimiter == "whitespace" ||
               delimiter == " ") {
      r.delimiter = ' ';
    } else {
      throw CLI::ValidationError(
          "--delimiter", "'" + delimiter +
                             "' is not one of comma (,), semicolon (;), tab, "
                             "space (runs of spaces and tabs)");
    }
  }
  if (!units.empty() && !FieldUnitsFromString(units, &r.units)) {
    throw CLI::ValidationError(
        "--units", "'" + units + "' is not one of gauss, mG, uT, nT, raw");
  }
  return r;
}

void AddInputOptions(CLI::App* cmd, InputOptions* options) {
  cmd->add_option("--columns", options->columns,
                  "The three field columns: names (default bx,by,bz) or, for "
                  "a file without a header, 1-based positions (1,2,3)");
  cmd->add_option("--delimiter", options->delimiter,
                  "Field delimiter: comma, semicolon, tab or space (runs of "
                  "spaces); default: detected from the header line");
  cmd->add_flag("--no-header", options->read.no_header,
                "The file has no header: every line is data, the field in "
                "columns 1,2,3 (or the positions of --columns)");
  cmd->add_option("--units", options->units,
                  "Units of the readings (gauss, mG, uT, nT, raw) where the "
                  "column names do not say (bx_ut, ...); shown in the report "
                  "and used by the firmware export");
  cmd->add_option("--skip-lines", options->read.skip_lines,
                  "Lines to skip before the header (a preamble)");
  cmd->add_option("--skip-rows", options->read.skip_rows,
                  "Data rows to skip after the header");
}

}  // namespace magcal::cli
