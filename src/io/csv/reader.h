// The CSV reader's class and what its parts share: the header (header.cc),
// the per-row path with the line reader and the driver (rows.cc), the set-up
// and checks (reader.cc). Trim and ParseFinite are inline here: the fast row parse
// calls them per field.
#ifndef MAGCAL_IO_CSV_READER_H_
#define MAGCAL_IO_CSV_READER_H_

#include <charconv>
#include <cmath>
#include <cstddef>
#include <istream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "magcal/csv.h"
#include "magcal/error.h"

namespace magcal::internal::csv {

// Longest accepted line; see csv.h.
constexpr std::size_t kMaxLineBytes = kMaxCsvLineBytes;

inline std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

// Parses the whole of `text` (a leading '+' accepted) as a finite double
// into *value: false where Reader::Number would throw (an empty field, a
// partly numeric one, inf, nan, a value out of range).
inline bool ParseFinite(std::string_view text, double* value) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, *value);
  return !text.empty() && ec == std::errc() && ptr == end &&
         std::isfinite(*value);
}

// Splits a line at `delimiter` into trimmed fields, or at runs of spaces
// and tabs for ' ' (leading and trailing ones ignored); reuses `fields`'
// storage.
void Split(std::string_view line, char delimiter,
           std::vector<std::string_view>* fields);

// `s` for a message: its first 40 bytes, those outside printable ASCII as
// \xNN, "..." where it is longer.
std::string Printable(std::string_view s);

class Reader {
 public:
  Reader(std::istream& in, const std::string& name, const ReadOptions& options)
      : in_(in), name_(name), options_(options) {}

  Dataset Read();
  // Each row to `sink` instead of into the dataset (ForEachCsvRow).
  void SetSink(const RowSink* sink) { sink_ = sink; }

 private:
  // Next line into line_, without its line end; false at the end of the
  // input. Throws for a line longer than kMaxLineBytes and for UTF-16.
  // line_ views block_ where the line lies in it, line_buf_ where it
  // crosses a block's end: valid until the next call.
  bool ReadLine();
  // Next line that is neither blank nor a comment; false at the end.
  bool NextContentLine();
  std::size_t Column(std::string_view field) const {
    return static_cast<std::size_t>(field.data() - line_.data()) + 1;
  }
  [[noreturn]] void Fail(std::size_t column, const std::string& message) const {
    if (in_data_ && !ended_with_newline_) {
      // The last line of a file cut short (a logger stopped mid-row).
      throw InputError(name_, line_number_, column,
                       message + " (the file ends in this line, without a "
                                 "line end: truncated?)");
    }
    throw InputError(name_, line_number_, column, message);
  }
  // Skips the preamble and reads the header line (ParseHeader).
  void ReadHeader();
  // Finds the columns in the header line.
  void ParseHeader();
  // Throws for the missing field column j, with the option that fixes it
  // where one does (--columns, --no-header, --skip-lines).
  [[noreturn]] void FailMissingColumn(int j);
  // The units of the header's names or of the options (which must agree)
  // into units_.
  void ResolveUnits();
  // The field columns' names for the messages and what FastRow does with
  // each field (roles_, fast_rows_).
  void AssignRoles();
  // The next data row's sample into *s (skip_rows past, its time checked,
  // its line set); false at the end of the input.
  bool NextRow(Sample* s);
  // Throws for a row (in fields_) with fewer fields than the columns need or
  // a non-empty field beyond the header's.
  void CheckRowWidth() const;
  // The sample of the row in fields_.
  Sample ParseRow() const;
  // The sample of the data row in line_, parsed as it is split (no field
  // vector, no messages): true for a row of finite numbers and valid sweep
  // labels in the columns read, with as many fields as CheckRowWidth
  // wants. False for every other row, which Split, CheckRowWidth and
  // ParseRow then reject with the message (or read, where a column has two
  // roles); so both paths give the same samples and the same errors.
  bool FastRow(Sample* s) const;
  // Throws unless the row's time stamp is after the previous row's.
  void CheckTimeIncreases(double t_s);
  double Number(std::string_view field, const std::string& column_name) const;
  // Throws for a step whose mean or spread overflowed.
  void CheckSteps(const std::vector<Step>& steps) const;
  // Throws for a sweep with fewer than min_angles_per_sweep distinct angles.
  void CheckDistinctAngles(const Dataset& data) const;

  std::istream& in_;
  const std::string& name_;
  const ReadOptions& options_;
  // Refills block_ from the stream's buffer; false at the end of the input.
  bool FillBlock();
  std::vector<char> block_ = std::vector<char>(std::size_t{1} << 16);
  std::size_t pos_ = 0;  // next unread byte of block_
  std::size_t end_ = 0;  // bytes in block_
  bool input_ended_ = false;
  // The field columns' names for the messages (numbers where headerless).
  std::string field_names_[3];
  std::string_view line_;
  std::string line_buf_;
  std::size_t line_number_ = 0;
  std::size_t header_line_ = 0;
  double last_time_s_ = 0.0;       // the previous row's time stamp
  std::size_t last_time_line_ = 0;  // its line (0: no row yet)
  bool saw_any_byte_ = false;
  bool ended_with_newline_ = true;
  bool in_data_ = false;  // reading data rows (past the header)
  std::size_t skipped_rows_ = 0;  // of options_.skip_rows, so far
  std::vector<std::string_view> fields_;
  // What FastRow does with field i: one of the Role values.
  enum Role : signed char {
    kIgnore,
    kFieldX,
    kFieldY,
    kFieldZ,
    kTime,
    kSweep,
    kAngle
  };
  std::vector<Role> roles_;
  bool fast_rows_ = true;  // FastRow may read the rows
  int field_col_[3] = {-1, -1, -1};
  int sweep_col_ = -1;
  int angle_col_ = -1;
  int time_col_ = -1;
  std::size_t header_fields_ = 0;
  std::size_t min_fields_ = 0;
  char delim_ = ',';
  FieldUnits units_ = FieldUnits::kRaw;
  // No header: the first content line, already read, is data.
  bool headerless_ = false;
  bool pending_line_ = false;
  const RowSink* sink_ = nullptr;
};

}  // namespace magcal::internal::csv

#endif  // MAGCAL_IO_CSV_READER_H_
