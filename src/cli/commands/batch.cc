// magcal batch FILE... | DIR -o OUTDIR [the calibrate options]: every file
// calibrated with the same options by a pool of threads, each result
// written as `calibrate --json` writes it, and a summary table.
#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli/calibrate.h"
#include "cli/commands/commands.h"
#include "cli/input.h"
#include "cli/io.h"
#include "cli/location.h"
#include "magcal/units.h"

namespace magcal::cli {
namespace {

namespace fs = std::filesystem;

struct BatchArgs {
  std::vector<std::string> inputs;
  std::string out_dir;
  int threads = 0;
  InputOptions input_options;
  int instance = 0;
  CalibrateOptions options;
};

void AddBatchCommandOptions(CLI::App* cmd, BatchArgs* args) {
  cmd->add_option("inputs", args->inputs,
                  "Input files (CSV, PX4 ULog, ArduPilot DataFlash), or folders: "
                  "their *.csv, *.ulg and *.bin files, in name order")
      ->required();
  cmd->add_option("-o,--output", args->out_dir,
                  "Folder for OUTDIR/<stem>.json (as calibrate --json writes it), "
                  "summary.csv and summary.md")
      ->required();
  cmd->add_option("--threads", args->threads,
                  "Files calibrated at once (default: every core)")
      ->check(CLI::PositiveNumber);
  AddInputOptions(cmd, &args->input_options);
  cmd->add_option("--instance", args->instance,
                  "A log's magnetometer series, by the index calibrate --list shows")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  AddCalibrateOptions(cmd, &args->options);
}

// The statuses of a file, in the order of the summary (failures first).
enum class FileStatus { kInputError, kNoCalibration, kOk };

const char* ToString(FileStatus s) {
  switch (s) {
    case FileStatus::kInputError: return "input_error";
    case FileStatus::kNoCalibration: return "no_calibration";
    case FileStatus::kOk: return "ok";
  }
  return "unknown";
}

// One file's row of the summary.
struct FileRow {
  std::string file;
  FileStatus status = FileStatus::kInputError;
  std::string method;  // the chosen calibration's; empty without one
  Eigen::Vector3d offset = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d sensitivity = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d nonorthogonality_deg = Eigen::Vector3d::Constant(NAN);
  double residual_rms = NAN;
  int warnings = 0;
  std::string message;  // the error, or why there is no calibration
};

bool IsBatchInput(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".csv" || ext == ".ulg" || ext == ".bin";
}

// The files to calibrate: each argument that is a folder replaced by its
// input files in name order, the others as given (one that cannot be read
// becomes an input_error row).
std::vector<std::string> ExpandInputs(const std::vector<std::string>& inputs) {
  std::vector<std::string> files;
  for (const std::string& input : inputs) {
    std::error_code ec;
    if (!fs::is_directory(input, ec)) {
      files.push_back(input);
      continue;
    }
    std::vector<std::string> in_dir;
    for (const fs::directory_entry& e : fs::directory_iterator(input)) {
      if (e.is_regular_file(ec) && IsBatchInput(e.path())) in_dir.push_back(e.path().string());
    }
    std::sort(in_dir.begin(), in_dir.end());
    files.insert(files.end(), in_dir.begin(), in_dir.end());
  }
  return files;
}

// RMS of |M (b - o)| - F over the calibrated points (step means of
// turntable data, else the samples), field units.
double NormResidualRms(const Dataset& data, const ChosenCalibration& c) {
  double sum = 0.0;
  std::size_t n = 0;
  auto add = [&](const Eigen::Vector3d& b) {
    const double d = c.calibration.Apply(b).norm() - c.field_magnitude;
    sum += d * d;
    ++n;
  };
  if (data.kind == DataKind::kTurntable) {
    for (const Step& s : data.steps) add(s.mean);
  } else {
    for (const Sample& s : data.samples) add(s.b);
  }
  return n > 0 ? std::sqrt(sum / static_cast<double>(n)) : NAN;
}

// Reads and calibrates one file, writes its JSON to `json_path` and returns
// its row; never throws.
FileRow CalibrateFile(const std::string& file, const std::string& json_path,
                      const BatchArgs& args, const ReadOptions& read) {
  FileRow row;
  row.file = file;
  try {
    LogContents contents;
    const Dataset data = ReadInput(file, read, args.instance, &contents);
    CalibrateOptions options = args.options;
    options.num_threads = 1;  // the pool has the cores
    // F from the World Magnetic Model at a log's GPS, as calibrate takes it.
    const ModelField model = FieldFromModel(
        "", "", options.field_magnitude > 0.0, data.units, contents.gps);
    if (model.used) options.field_magnitude = model.field;
    CalibrateOutput out = RunCalibrate(data, options, /*text_report=*/false);
    AddFieldSource(model, &out.json);
    WriteResults(json_path, out.json, /*quiet=*/true, std::string());
    const CalibrateResults& r = out.results;
    row.warnings = static_cast<int>(r.warnings.size());
    if (!r.calibration) {
      row.status = FileStatus::kNoCalibration;
      row.message = r.no_calibration_reason;
      return row;
    }
    const ChosenCalibration& c = *r.calibration;
    const GaugeFreeParameters g = GaugeFree(c.calibration);
    row.status = FileStatus::kOk;
    row.method = magcal::ToString(c.method);
    row.offset = g.offset;
    row.sensitivity = g.sensitivity;
    row.nonorthogonality_deg = g.nonorthogonality_rad * kRadToDeg;
    row.residual_rms = NormResidualRms(data, c);
  } catch (const std::exception& e) {
    // InputError and the estimators' std::invalid_argument: the file's. A
    // JSON of an earlier run would not be this file's result: removed.
    std::error_code ec;
    fs::remove(json_path, ec);
    row = FileRow();
    row.file = file;
    row.status = FileStatus::kInputError;
    row.message = e.what();
  }
  return row;
}

std::string Number(double v, const char* format) {
  if (!std::isfinite(v)) return "";
  char s[64];
  std::snprintf(s, sizeof s, format, v);
  return s;
}

// The row's fields in the summary's column order, numbers in `format`.
std::vector<std::string> Fields(const FileRow& r, const char* format) {
  std::vector<std::string> f = {r.file, r.method, ToString(r.status)};
  for (const Eigen::Vector3d* v : {&r.offset, &r.sensitivity, &r.nonorthogonality_deg}) {
    for (int i = 0; i < 3; ++i) f.push_back(Number((*v)(i), format));
  }
  f.push_back(Number(r.residual_rms, format));
  f.push_back(std::to_string(r.warnings));
  f.push_back(r.message);
  return f;
}

const std::vector<std::string>& Columns() {
  static const std::vector<std::string> columns = {
      "file",          "method",         "status",         "offset_x",
      "offset_y",      "offset_z",       "sensitivity_x",  "sensitivity_y",
      "sensitivity_z", "nonorth_xy_deg", "nonorth_xz_deg", "nonorth_yz_deg",
      "residual_rms",  "warnings",       "message"};
  return columns;
}

// RFC 4180: a field with a comma, quote or line break is quoted, its quotes
// doubled.
std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// A markdown table cell: '|' escaped, line breaks as spaces.
std::string MarkdownCell(const std::string& s) {
  std::string m;
  for (char c : s) {
    if (c == '|') {
      m += "\\|";
    } else if (c == '\n' || c == '\r') {
      m += ' ';
    } else {
      m += c;
    }
  }
  return m;
}

std::string SummaryCsv(const std::vector<FileRow>& rows) {
  std::ostringstream out;
  const std::vector<std::string>& columns = Columns();
  for (std::size_t i = 0; i < columns.size(); ++i) out << (i ? "," : "") << columns[i];
  out << "\n";
  for (const FileRow& r : rows) {
    const std::vector<std::string> f = Fields(r, "%.17g");
    for (std::size_t i = 0; i < f.size(); ++i) out << (i ? "," : "") << CsvField(f[i]);
    out << "\n";
  }
  return out.str();
}

std::string SummaryMarkdown(const std::vector<FileRow>& rows) {
  std::ostringstream out;
  std::map<FileStatus, int> counts;
  for (const FileRow& r : rows) ++counts[r.status];
  out << "# magcal batch: " << rows.size() << " files, " << counts[FileStatus::kOk]
      << " ok, " << counts[FileStatus::kNoCalibration] << " no_calibration, "
      << counts[FileStatus::kInputError] << " input_error\n\n";
  out << "Offsets in raw units, sensitivities in raw units per field unit, "
         "non-orthogonality in degrees, residual RMS of |M (b - o)| - F in field "
         "units.\n\n";
  const std::vector<std::string>& columns = Columns();
  out << "|";
  for (const std::string& c : columns) out << " " << c << " |";
  out << "\n|";
  for (std::size_t i = 0; i < columns.size(); ++i) {
    // The numbers right-aligned, the words (file, method, status, message) not.
    out << (i < 3 || i + 1 == columns.size() ? " --- |" : " ---: |");
  }
  out << "\n";
  for (const FileRow& r : rows) {
    out << "|";
    for (const std::string& f : Fields(r, "%.6g")) out << " " << MarkdownCell(f) << " |";
    out << "\n";
  }
  return out.str();
}

// Each file's JSON path in `out_dir`; two files of one stem would write
// one file (CLI::ValidationError).
std::vector<std::string> JsonPaths(const std::vector<std::string>& files,
                                   const fs::path& out_dir) {
  std::vector<std::string> json_paths;
  std::map<std::string, std::string> by_stem;
  for (const std::string& file : files) {
    const std::string stem = fs::path(file).stem().string();
    const auto [it, added] = by_stem.emplace(stem, file);
    if (!added) {
      throw CLI::ValidationError("inputs", it->second + " and " + file +
                                               " would both write " + stem + ".json");
    }
    json_paths.push_back((out_dir / (stem + ".json")).string());
  }
  return json_paths;
}

// Calibrates `files` into `json_paths` on a pool of threads: each thread
// takes the next file until none is left. The rows in file order.
std::vector<FileRow> CalibrateFiles(const std::vector<std::string>& files,
                                    const std::vector<std::string>& json_paths,
                                    const BatchArgs& args, const ReadOptions& read) {
  const int threads = static_cast<int>(std::min<std::size_t>(
      files.size(), args.threads > 0
                        ? static_cast<std::size_t>(args.threads)
                        : std::max(1u, std::thread::hardware_concurrency())));
  std::vector<FileRow> rows(files.size());
  std::atomic<std::size_t> next{0};
  auto work = [&]() {
    for (std::size_t i = next++; i < files.size(); i = next++) {
      rows[i] = CalibrateFile(files[i], json_paths[i], args, read);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  return rows;
}

// Prints each failure of `rows` and the counts to standard error; returns
// the exit status: 1 with a bad input, else kExitNoCalibration with a file
// that determines none, else 0.
int PrintBatchSummary(const std::vector<FileRow>& rows, const fs::path& out_dir) {
  std::map<FileStatus, int> counts;
  for (const FileRow& r : rows) {
    ++counts[r.status];
    if (r.status != FileStatus::kOk) {
      std::cerr << "batch: " << r.file << ": " << ToString(r.status) << ": " << r.message
                << "\n";
    }
  }
  std::cerr << "batch: " << rows.size() << " files: " << counts[FileStatus::kOk] << " ok, "
            << counts[FileStatus::kNoCalibration] << " no_calibration, "
            << counts[FileStatus::kInputError] << " input_error; "
            << (out_dir / "summary.md").string() << "\n";
  if (counts[FileStatus::kInputError] > 0) return 1;
  if (counts[FileStatus::kNoCalibration] > 0) return kExitNoCalibration;
  return 0;
}

int RunBatchCommand(const BatchArgs& args) {
  RequireFieldForOffsetOnly(args.options);
  const std::vector<std::string> files = ExpandInputs(args.inputs);
  if (files.empty()) {
    throw CLI::ValidationError("inputs", "no *.csv, *.ulg or *.bin file in the folders given");
  }
  const fs::path out_dir(args.out_dir);
  const std::vector<std::string> json_paths = JsonPaths(files, out_dir);
  std::vector<std::pair<std::string, std::string>> outputs;
  for (const std::string& p : json_paths) outputs.emplace_back("--output", p);
  outputs.emplace_back("--output", (out_dir / "summary.csv").string());
  outputs.emplace_back("--output", (out_dir / "summary.md").string());
  RefuseOverwritingInputs(files, outputs);
  ReadOptions read = args.input_options.Resolve();
  read.binning = args.options.fit.binning;
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (!fs::is_directory(out_dir)) {
    throw std::runtime_error(args.out_dir + ": cannot create the folder" +
                             (ec ? ": " + ec.message() : std::string()));
  }
  std::vector<FileRow> rows = CalibrateFiles(files, json_paths, args, read);

  // Failures first (bad input, then no calibration), each group in file order.
  std::stable_sort(rows.begin(), rows.end(), [](const FileRow& a, const FileRow& b) {
    return static_cast<int>(a.status) < static_cast<int>(b.status);
  });
  WriteFileAtomic((out_dir / "summary.csv").string(), SummaryCsv(rows));
  WriteFileAtomic((out_dir / "summary.md").string(), SummaryMarkdown(rows));
  return PrintBatchSummary(rows, out_dir);
}

}  // namespace

Runner AddBatchCommand(CLI::App& app) {
  return AddCommand<BatchArgs>(
      app, "batch",
      "Calibrate many files with the same options on all cores: each result "
      "as calibrate --json writes it, and a summary table (summary.csv, "
      "summary.md), the failures first",
      AddBatchCommandOptions, RunBatchCommand);
}

}  // namespace magcal::cli
