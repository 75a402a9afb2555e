// The CSV reader's set-up and checks: the units, the columns' roles, the
// checks of whole sweeps, and the entry points of magcal/csv.h (the
// driver, Reader::Read, is in rows.cc with the per-row path it calls).
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <system_error>
#include <vector>

#include "io/csv/reader.h"

namespace magcal {
namespace internal::csv {

void Reader::CheckSteps(const std::vector<Step>& steps) const {
  for (const Step& st : steps) {
    if (st.mean.allFinite() && st.stddev.allFinite()) continue;
    char angle[32];
    std::snprintf(angle, sizeof angle, "%.17g", st.angle_deg);
    throw InputError(
        name_, st.first_line, 0,
        "averaging the " + std::to_string(st.count) + " samples of sweep " +
            ToString(st.sweep) + " at angle " + angle +
            " deg overflows double: values (or their spread) near the "
            "largest double, 1.8e308, cannot be processed");
  }
}

void Reader::CheckDistinctAngles(const Dataset& data) const {
  for (Sweep k : data.SweepsPresent()) {
    std::vector<double> angles;
    std::size_t first_line = 0;
    for (const Step& st : data.steps) {
      if (st.sweep != k) continue;
      if (first_line == 0) first_line = st.first_line;
      angles.push_back(st.angle_deg);
    }
    std::sort(angles.begin(), angles.end());
    const auto distinct = static_cast<int>(
        std::unique(angles.begin(), angles.end()) - angles.begin());
    if (distinct < options_.min_angles_per_sweep) {
      throw InputError(
          name_, first_line, 0,
          "sweep " + std::string(ToString(k)) + " has " +
              std::to_string(distinct) + " distinct angle" +
              (distinct == 1 ? "" : "s") + ": expected at least " +
              std::to_string(options_.min_angles_per_sweep));
    }
  }
}

void Reader::ResolveUnits() {
  if (options_.units != FieldUnits::kRaw) {
    if (units_ != FieldUnits::kRaw && units_ != options_.units) {
      throw InputError(name_, header_line_, 0,
                       std::string("the header's column names say ") +
                           ToString(units_) + " but the units given are " +
                           ToString(options_.units) +
                           ": expected one of the two (drop --units, or rename "
                           "the columns)");
    }
    units_ = options_.units;
  }
}

void Reader::AssignRoles() {
  for (int j = 0; j < 3; ++j) {
    field_names_[j] = headerless_ ? std::to_string(field_col_[j] + 1)
                                  : options_.field_columns[j];
  }
  roles_.assign(headerless_ ? min_fields_ : header_fields_, kIgnore);
  const auto assign = [&](int col, Role role) {
    if (col < 0) return;
    // A column with two roles (--columns 1,1,2) is ParseRow's alone.
    fast_rows_ = fast_rows_ && roles_[col] == kIgnore;
    roles_[col] = role;
  };
  for (int j = 0; j < 3; ++j)
    assign(field_col_[j], static_cast<Role>(kFieldX + j));
  assign(time_col_, kTime);
  assign(sweep_col_, kSweep);
  assign(angle_col_, kAngle);
}

}  // namespace internal::csv

namespace {

// Opens `path`; throws InputError with the system's reason (the errno
// text: "No such file or directory", "Permission denied", ...) where it
// cannot be read, a directory among them.
void OpenForReading(const std::string& path, std::ifstream* in) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw InputError(path, 0, 0,
                     "cannot open file for reading: " +
                         std::string(std::strerror(EISDIR)) +
                         ": expected a CSV file");
  }
  errno = 0;
  in->open(path, std::ios::binary);
  if (!*in) {
    const int error = errno;
    throw InputError(path, 0, 0,
                     "cannot open file for reading" +
                         (error != 0 ? ": " + std::string(std::strerror(error))
                                     : std::string()));
  }
}

}  // namespace

Dataset ReadCsv(std::istream& in, const std::string& name,
                const ReadOptions& options) {
  internal::csv::Reader reader(in, name, options);
  return reader.Read();
}

Dataset ForEachCsvRow(const std::string& path, const ReadOptions& options,
                      const RowSink& sink) {
  std::ifstream in;
  OpenForReading(path, &in);
  static thread_local std::vector<char> buffer(1 << 20);
  in.rdbuf()->pubsetbuf(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  internal::csv::Reader reader(in, path, options);
  reader.SetSink(&sink);
  return reader.Read();
}

Dataset ReadCsv(const std::string& path, const ReadOptions& options) {
  std::ifstream in;
  OpenForReading(path, &in);
  static thread_local std::vector<char> buffer(1 << 20);
  in.rdbuf()->pubsetbuf(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  return ReadCsv(in, path, options);
}

}  // namespace magcal
