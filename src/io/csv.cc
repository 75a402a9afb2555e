// CSV input and output: the reader of turntable and free-rotation files.
#include "magcal/csv.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <locale>
#include <sstream>
#include <string_view>
#include <vector>

#include "magcal/error.h"

namespace magcal {
namespace {

// Longest accepted line; see csv.h.
constexpr std::size_t kMaxLineBytes = kMaxCsvLineBytes;

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) !=
        std::tolower(static_cast<unsigned char>(b[i])))
      return false;
  }
  return true;
}

// Splits a line at `delimiter` into trimmed fields, or at runs of spaces
// and tabs for ' ' (leading and trailing ones ignored); reuses `fields`'
// storage.
void Split(std::string_view line, char delimiter,
           std::vector<std::string_view>* fields) {
  fields->clear();
  if (delimiter == ' ') {
    const std::string_view t = Trim(line);
    std::size_t i = 0;
    while (i < t.size()) {
      std::size_t j = i;
      while (j < t.size() && t[j] != ' ' && t[j] != '\t') ++j;
      fields->push_back(t.substr(i, j - i));
      while (j < t.size() && (t[j] == ' ' || t[j] == '\t')) ++j;
      i = j;
    }
    if (fields->empty()) fields->push_back(t);
    return;
  }
  std::size_t start = 0;
  while (true) {
    const std::size_t at = line.find(delimiter, start);
    if (at == std::string_view::npos) {
      fields->push_back(Trim(line.substr(start)));
      return;
    }
    fields->push_back(Trim(line.substr(start, at - start)));
    start = at + 1;
  }
}

// Parses the whole of `text` (a leading '+' accepted) as a finite double
// into *value: false where Reader::Number would throw (an empty field, a
// partly numeric one, inf, nan, a value out of range).
bool ParseFinite(std::string_view text, double* value) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, *value);
  return !text.empty() && ec == std::errc() && ptr == end &&
         std::isfinite(*value);
}

// The delimiter of a header (or first data) line: the most frequent of ',',
// ';' and tab; where it has none of them, runs of spaces.
char DetectDelimiter(std::string_view line) {
  const char candidates[3] = {',', ';', '\t'};
  char best = ' ';
  std::size_t best_count = 0;
  for (char c : candidates) {
    const auto n = static_cast<std::size_t>(std::count(line.begin(), line.end(), c));
    if (n > best_count) {
      best = c;
      best_count = n;
    }
  }
  return best;
}

// The name of a delimiter for messages.
std::string DelimiterName(char d) {
  switch (d) {
    case ',':
      return "comma";
    case ';':
      return "semicolon";
    case '\t':
      return "tab";
    default:
      return "spaces";
  }
}

std::string Printable(std::string_view s) {
  std::string out;
  for (char c : s.substr(0, 40)) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7f) {
      out += c;
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", u);
      out += hex;
    }
  }
  if (s.size() > 40) out += "...";
  return out;
}

// The shortest %g text (15 to 17 digits) that reads back as `v`.
std::string ShortestText(double v) {
  char buf[32];
  for (int digits = 15; digits < 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    if (std::strtod(buf, nullptr) == v) return buf;
  }
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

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

bool Reader::FillBlock() {
  pos_ = 0;
  end_ = 0;
  if (input_ended_) return false;
  std::streamsize got = 0;
  try {
    got = in_.rdbuf() == nullptr
              ? 0
              : in_.rdbuf()->sgetn(block_.data(),
                                   static_cast<std::streamsize>(block_.size()));
  } catch (const std::exception& e) {
    throw InputError(name_, line_number_, 0,
                     std::string("read error: ") + e.what());
  }
  if (got <= 0) {
    input_ended_ = true;
    return false;
  }
  end_ = static_cast<std::size_t>(got);
  return true;
}

bool Reader::ReadLine() {
  // Blocks of the stream's buffer, searched for the line end: memory stays
  // bounded on a file without line ends (binary data), and no per-line
  // stream machinery runs (istream::getline's sentry and state). A line
  // inside the block is not copied.
  line_buf_.clear();
  bool any = false;      // a byte of this line was read
  bool crossed = false;  // the line began in an earlier block (line_buf_)
  while (true) {
    if (pos_ == end_ && !FillBlock()) {
      if (!any) return false;  // the end of the input
      ended_with_newline_ = false;
      line_ = line_buf_;
      break;
    }
    any = true;
    const char* begin = block_.data() + pos_;
    const std::size_t available = end_ - pos_;
    const void* newline = std::memchr(begin, '\n', available);
    if (newline != nullptr) {
      const auto length =
          static_cast<std::size_t>(static_cast<const char*>(newline) - begin);
      if (crossed) {
        line_buf_.append(begin, length);
        line_ = line_buf_;
      } else {
        line_ = std::string_view(begin, length);
      }
      pos_ += length + 1;
      ended_with_newline_ = true;
      break;
    }
    // The block ends before the line: the same line goes on.
    line_buf_.append(begin, available);
    crossed = true;
    pos_ = end_;
    if (line_buf_.size() > kMaxLineBytes) {
      line_ = line_buf_;
      break;
    }
  }
  if (line_.size() > kMaxLineBytes) {
    throw InputError(name_, line_number_ + 1, 0,
                     "line longer than " + std::to_string(kMaxLineBytes) +
                         " bytes: expected CSV text");
  }
  ++line_number_;
  saw_any_byte_ = true;
  if (line_number_ == 1 && line_.size() >= 2) {
    const auto b0 = static_cast<unsigned char>(line_[0]);
    const auto b1 = static_cast<unsigned char>(line_[1]);
    if ((b0 == 0xFF && b1 == 0xFE) || (b0 == 0xFE && b1 == 0xFF)) {
      throw InputError(name_, 1, 0,
                       "UTF-16 text (a UTF-16 byte-order mark): expected "
                       "ASCII or UTF-8 CSV");
    }
  }
  return true;
}

bool Reader::NextContentLine() {
  while (ReadLine()) {
    if (line_number_ == 1 && line_.size() >= 3 &&
        static_cast<unsigned char>(line_[0]) == 0xEF &&
        static_cast<unsigned char>(line_[1]) == 0xBB &&
        static_cast<unsigned char>(line_[2]) == 0xBF) {
      line_.remove_prefix(3);  // UTF-8 byte-order mark
    }
    const std::string_view t = Trim(line_);
    if (t.empty() || t.front() == '#') continue;
    if (t.find('\0') != std::string_view::npos) {
      throw InputError(name_, line_number_, 0,
                       "binary data (a NUL byte): expected CSV text");
    }
    return true;
  }
  return false;
}

double Reader::Number(std::string_view field,
                      const std::string& column_name) const {
  // What is accepted is ParseFinite's (FastRow's too); the rest says why not.
  double value = 0.0;
  if (ParseFinite(field, &value)) return value;
  std::string_view s = field;
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const char* end = s.data() + s.size();
  const auto [ptr, ec] = std::from_chars(s.data(), end, value);
  if (field.empty()) {
    Fail(Column(field), "expected a number in column '" + column_name +
                            "', found an empty field");
  }
  if (ec == std::errc::result_out_of_range && ptr == end) {
    // from_chars parses subnormal values (down to 4.9e-324) and reports
    // values that round to zero or to infinity as out of range. A classic-
    // locale stream tells which of the two: it stores +-DBL_MAX on overflow
    // and 0 on underflow.
    std::istringstream number{std::string(s)};
    number.imbue(std::locale::classic());
    double v = 0.0;
    number >> v;
    const bool too_large = std::abs(v) > 1.0;
    Fail(Column(field),
         "value '" + Printable(field) + "' in column '" + column_name +
             (too_large ? "' is too large: beyond the largest double, "
                          "1.8e308"
                        : "' is too small: it rounds to zero, below the "
                          "smallest subnormal double, 4.9e-324"));
  }
  if (ec != std::errc() || ptr != end) {
    const bool decimal_comma =
        delim_ != ',' && field.find(',') != std::string_view::npos;
    Fail(Column(field), "expected a number in column '" + column_name +
                            "', found '" + Printable(field) + "'" +
                            (decimal_comma
                                 ? " (a decimal comma? the decimal point "
                                   "must be '.')"
                                 : ""));
  }
  if (!std::isfinite(value)) {
    Fail(Column(field), "expected a finite number in column '" + column_name +
                            "', found '" + Printable(field) + "'");
  }
  return value;
}

// The units a column name states at its end, after an underscore
// ("bx_ut"), in parentheses ("Mag X (uT)") or in brackets ("mx [gauss]"),
// and in *stem the name before them (trailing spaces and the underscore
// left out); kRaw and the whole name where it states none.
FieldUnits UnitsOfColumnName(std::string_view name, std::string_view* stem) {
  auto trim_end = [](std::string_view t) {
    while (!t.empty() && (t.back() == ' ' || t.back() == '\t')) t.remove_suffix(1);
    return t;
  };
  const std::string_view n = trim_end(name);
  *stem = n;
  std::string_view unit, before;
  if (!n.empty() && (n.back() == ')' || n.back() == ']')) {
    const std::size_t open = n.rfind(n.back() == ')' ? '(' : '[');
    if (open == std::string_view::npos) return FieldUnits::kRaw;
    unit = n.substr(open + 1, n.size() - open - 2);
    while (!unit.empty() && unit.front() == ' ') unit.remove_prefix(1);
    unit = trim_end(unit);
    before = trim_end(n.substr(0, open));
  } else {
    const std::size_t underscore = n.rfind('_');
    if (underscore == std::string_view::npos) return FieldUnits::kRaw;
    unit = n.substr(underscore + 1);
    before = n.substr(0, underscore);
  }
  FieldUnits u = FieldUnits::kRaw;
  if (before.empty() || !FieldUnitsFromString(std::string(unit), &u) ||
      u == FieldUnits::kRaw) {
    return FieldUnits::kRaw;
  }
  *stem = before;
  return u;
}

// Whether header name `name` is `want` with a units suffix (bx_ut, "bx (uT)"
// for bx), and its units.
bool MatchesWithUnits(std::string_view name, const std::string& want,
                      FieldUnits* units) {
  std::string_view stem;
  const FieldUnits u = UnitsOfColumnName(name, &stem);
  if (u == FieldUnits::kRaw || !EqualsIgnoreCase(stem, want)) return false;
  *units = u;
  return true;
}

// Whether every field of `fields` reads as a number.
bool AllNumbers(const std::vector<std::string_view>& fields) {
  for (std::string_view f : fields) {
    if (!f.empty() && f.front() == '+') f.remove_prefix(1);
    double v = 0.0;
    const auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
    if (f.empty() || ec != std::errc() || ptr != f.data() + f.size()) return false;
  }
  return !fields.empty();
}

// Three header names that look like a field's x, y, z columns (the same
// name ending in x, y and z: mx,my,mz; MagX,MagY,MagZ; mag_x_ut,...), the
// magnetometer's first (a name with 'm' before the axis letter): "" if none.
std::string CandidateColumns(const std::vector<std::string_view>& fields) {
  std::string fallback;
  for (std::string_view f : fields) {
    // The axis letter: the last one, or the one before a units suffix.
    std::size_t axis = f.size();
    const std::size_t underscore = f.rfind('_');
    FieldUnits u;
    if (underscore != std::string_view::npos && underscore + 1 < f.size() &&
        FieldUnitsFromString(std::string(f.substr(underscore + 1)), &u) &&
        u != FieldUnits::kRaw) {
      axis = underscore;
    }
    if (axis == 0 || std::tolower(static_cast<unsigned char>(f[axis - 1])) != 'x') continue;
    std::string names[3];
    for (int j = 0; j < 3; ++j) {
      std::string want(f);
      const char letter = "xyz"[j];
      want[axis - 1] = std::isupper(static_cast<unsigned char>(f[axis - 1]))
                           ? static_cast<char>(std::toupper(letter))
                           : letter;
      for (std::string_view g : fields) {
        if (EqualsIgnoreCase(g, want)) names[j] = std::string(g);
      }
    }
    if (names[1].empty() || names[2].empty()) continue;
    const std::string text = names[0] + "," + names[1] + "," + names[2];
    std::string prefix(f.substr(0, axis - 1));
    std::transform(prefix.begin(), prefix.end(), prefix.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    if (prefix.find('m') != std::string::npos) return text;
    if (fallback.empty()) fallback = text;
  }
  return fallback;
}

void Reader::ParseHeader() {
  Split(line_, delim_, &fields_);
  header_fields_ = fields_.size();
  auto find = [&](const std::string& want, bool with_units,
                  FieldUnits* units) -> int {
    int found = -1;
    for (std::size_t i = 0; i < fields_.size(); ++i) {
      FieldUnits u = FieldUnits::kRaw;
      const bool exact = EqualsIgnoreCase(fields_[i], want);
      const bool match = exact || (with_units && MatchesWithUnits(fields_[i], want, &u));
      if (!match) continue;
      // A name given whole (--columns x_gauss,...) keeps the units it states.
      std::string_view stem;
      if (exact && with_units) u = UnitsOfColumnName(fields_[i], &stem);
      if (found >= 0) {
        Fail(Column(fields_[i]), "column '" + want + "' appears twice (fields " +
                                     std::to_string(found + 1) + " and " +
                                     std::to_string(i + 1) + ")");
      }
      found = static_cast<int>(i);
      if (units != nullptr) *units = u;
    }
    return found;
  };
  for (int j = 0; j < 3; ++j) {
    FieldUnits u = FieldUnits::kRaw;
    field_col_[j] = find(options_.field_columns[j], true, &u);
    if (field_col_[j] < 0) FailMissingColumn(j);
    if (j > 0 && u != units_) {
      Fail(Column(fields_[field_col_[j]]),
           "column '" + std::string(fields_[field_col_[j]]) + "' is in " +
               ToString(u) + " but '" + std::string(fields_[field_col_[0]]) +
               "' in " + ToString(units_) +
               ": expected the three field columns in the same units");
    }
    units_ = u;
  }
  sweep_col_ = find(options_.sweep_column, false, nullptr);
  angle_col_ = find(options_.angle_column, false, nullptr);
  if (!options_.time_column.empty()) {
    time_col_ = find(options_.time_column, false, nullptr);
  }
  if (angle_col_ >= 0 && sweep_col_ < 0) {
    Fail(0, "header has column '" + options_.angle_column + "' but no '" +
                options_.sweep_column +
                "': turntable data need both, free-rotation data neither");
  }
  int max_col = std::max({field_col_[0], field_col_[1], field_col_[2],
                          sweep_col_, angle_col_, time_col_});
  min_fields_ = static_cast<std::size_t>(max_col) + 1;
}

void Reader::FailMissingColumn(int j) {
  const std::string names = options_.field_columns[0] + "," +
                            options_.field_columns[1] + "," +
                            options_.field_columns[2];
  const std::string header = Printable(Trim(line_));
  const std::size_t line = line_number_;
  std::string message = "header has no column '" + options_.field_columns[j] +
                        "': expected a header naming " + names + " (and " +
                        options_.sweep_column + "," + options_.angle_column +
                        " for turntable data), found '" + header + "'";
  const std::string candidates = CandidateColumns(fields_);
  if (!candidates.empty()) {
    message += ": try --columns " + candidates;
  } else if (AllNumbers(fields_)) {
    message += ": the line holds numbers, not column names; a file without "
               "a header needs --no-header (the field in columns 1,2,3) or "
               "--columns with the positions, e.g. --columns 1,2,3";
  } else {
    // A preamble: the names further down.
    const std::size_t last = line + 200;
    while (line_number_ < last && ReadLine()) {
      Split(line_, DetectDelimiter(line_), &fields_);
      bool all = true;
      for (const std::string& want : options_.field_columns) {
        bool here = false;
        FieldUnits u;
        for (std::string_view f : fields_) {
          here = here || EqualsIgnoreCase(f, want) || MatchesWithUnits(f, want, &u);
        }
        all = all && here;
      }
      const std::string further = all ? names : CandidateColumns(fields_);
      if (!further.empty()) {
        message += ": line " + std::to_string(line_number_) + " names " +
                   further + ": a preamble? try --skip-lines " +
                   std::to_string(line_number_ - 1) +
                   (all ? "" : " --columns " + further);
        break;
      }
    }
  }
  throw InputError(name_, line, 0, message);
}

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

void Reader::ReadHeader() {
  for (std::size_t i = 0; i < options_.skip_lines; ++i) {
    if (!ReadLine()) break;
  }
  headerless_ = options_.no_header || options_.field_positions[0] > 0 ||
                options_.field_positions[1] > 0 || options_.field_positions[2] > 0;
  if (!NextContentLine()) {
    throw InputError(name_, 0, 0,
                     saw_any_byte_
                         ? "no header: expected a line naming the columns "
                           "bx,by,bz (and sweep,angle_deg for turntable data)"
                         : "empty file: expected a header naming the columns "
                           "bx,by,bz (and sweep,angle_deg for turntable data)");
  }
  delim_ = options_.delimiter != 0 ? options_.delimiter : DetectDelimiter(line_);
  if (headerless_) {
    int max_col = 0;
    for (int j = 0; j < 3; ++j) {
      const int p = options_.field_positions[j] > 0 ? options_.field_positions[j] : j + 1;
      field_col_[j] = p - 1;
      max_col = std::max(max_col, p - 1);
    }
    min_fields_ = static_cast<std::size_t>(max_col) + 1;
    header_line_ = 0;
    pending_line_ = true;  // the line just read is the first data row
    return;
  }
  ParseHeader();
  header_line_ = line_number_;
}

void Reader::CheckRowWidth() const {
  if (headerless_) {
    if (fields_.size() < min_fields_) {
      Fail(line_.size() + 1,
           "row has " + std::to_string(fields_.size()) + " field" +
               (fields_.size() == 1 ? "" : "s") + " (" + DelimiterName(delim_) +
               " as delimiter), expected at least " +
               std::to_string(min_fields_) +
               " for the field columns' positions");
    }
    return;
  }
  if (fields_.size() < min_fields_) {
    Fail(line_.size() + 1,
         "row has " + std::to_string(fields_.size()) + " field" +
             (fields_.size() == 1 ? "" : "s") + ", expected " +
             std::to_string(header_fields_) + " as in the header (line " +
             std::to_string(header_line_) + ")");
  }
  for (std::size_t i = header_fields_; i < fields_.size(); ++i) {
    if (!fields_[i].empty()) {
      Fail(Column(fields_[i]),
           "row has " + std::to_string(fields_.size()) +
               " fields, expected " + std::to_string(header_fields_) +
               " as in the header (line " + std::to_string(header_line_) + ")");
    }
  }
}

Sample Reader::ParseRow() const {
  Sample s;
  for (int j = 0; j < 3; ++j) {
    s.b(j) = Number(fields_[field_col_[j]], field_names_[j]);
  }
  if (time_col_ >= 0) {
    s.t_s = Number(fields_[time_col_], options_.time_column);
  }
  if (sweep_col_ >= 0) {
    const std::string_view label = fields_[sweep_col_];
    if (!SweepFromString(std::string(label), &s.sweep)) {
      Fail(Column(label), "unknown sweep label '" + Printable(label) +
                              "': expected x, y or z");
    }
  }
  if (angle_col_ >= 0) {
    s.angle_deg = Number(fields_[angle_col_], options_.angle_column);
  }
  return s;
}

bool Reader::FastRow(Sample* s) const {
  if (!fast_rows_ || delim_ == ' ') return false;  // runs of spaces: Split's
  const char* p = line_.data();
  const char* const end = p + line_.size();
  std::size_t i = 0;  // the field's index
  while (true) {
    const char* at = p;
    while (at != end && *at != delim_) ++at;
    const std::string_view f =
        Trim(std::string_view(p, static_cast<std::size_t>(at - p)));
    if (i < roles_.size()) {
      switch (roles_[i]) {
        case kIgnore:
          break;
        case kFieldX:
        case kFieldY:
        case kFieldZ:
          if (!ParseFinite(f, &s->b(roles_[i] - kFieldX))) return false;
          break;
        case kTime:
          if (!ParseFinite(f, &s->t_s)) return false;
          break;
        case kAngle:
          if (!ParseFinite(f, &s->angle_deg)) return false;
          break;
        case kSweep:
          if (f.size() != 1 || !SweepFromString(std::string(f), &s->sweep))
            return false;
          break;
      }
    } else if (!headerless_ && !f.empty()) {
      return false;  // a field beyond the header's
    }
    ++i;
    if (at == end) break;
    p = at + 1;
  }
  return i >= min_fields_;
}

void Reader::CheckTimeIncreases(double t_s) {
  if (last_time_line_ > 0 && !(t_s > last_time_s_)) {
    Split(line_, delim_, &fields_);  // FastRow leaves no fields
    Fail(Column(fields_[time_col_]),
         "time " + ShortestText(t_s) + " s in column '" +
             options_.time_column +
             (t_s == last_time_s_ ? "' repeats" : "' goes back from") +
             " the time of line " + std::to_string(last_time_line_) + ", " +
             ShortestText(last_time_s_) +
             " s: expected times that increase from row to row");
  }
  last_time_s_ = t_s;
  last_time_line_ = line_number_;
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

Dataset Reader::Read() {
  Dataset data;
  data.source = name_;
  ReadHeader();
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
  data.units = units_;
  const bool turntable = angle_col_ >= 0;
  data.kind = turntable ? DataKind::kTurntable : DataKind::kFreeRotation;

  StepAccumulator steps;
  // Free rotation: binned while read unless kOff, the samples decimated
  // beyond kMaxKeptSamples (all kept with kOff).
  const bool bin = !turntable && options_.binning != Binning::kOff;
  DirectionBinner binner(options_.bin_options);
  Decimator<Sample> kept(bin ? kMaxKeptSamples : std::numeric_limits<std::size_t>::max());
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
  in_data_ = true;
  std::size_t rows = 0;
  std::size_t skipped = 0;
  while (pending_line_ || NextContentLine()) {
    pending_line_ = false;
    if (skipped < options_.skip_rows) {
      ++skipped;
      continue;
    }
    Sample s;
    if (!FastRow(&s)) {
      Split(line_, delim_, &fields_);
      CheckRowWidth();
      s = ParseRow();
    }
    if (time_col_ >= 0) CheckTimeIncreases(s.t_s);
    s.line = static_cast<std::uint32_t>(
        std::min<std::size_t>(line_number_, std::numeric_limits<std::uint32_t>::max()));
    if (sink_ != nullptr) {
      (*sink_)(s, line_number_);
    } else if (turntable) {
      steps.Add(s.sweep, s.angle_deg, s.b, line_number_);
      if (options_.keep_samples) data.samples.push_back(s);
    } else {
      if (bin) binner.Add(s.b);
      kept.Add(s);
    }
    ++rows;
    if (options_.progress && (rows & 0xFFFF) == 0) options_.progress(rows);
  }
  in_data_ = false;
  if (rows == 0) {
    throw InputError(name_, header_line_, 0,
                     headerless_ ? "no data rows" : "no data rows after the header");
  }
  if (sink_ != nullptr) return data;
  if (turntable) {
    data.steps = steps.Finish();
    CheckSteps(data.steps);
    CheckDistinctAngles(data);
  } else {
    data.sample_stride = kept.stride();
    data.samples = kept.Take();
    if (bin && (options_.binning == Binning::kOn || rows > kMaxKeptSamples)) {
      data.cells = binner.Finish();
    }
  }
  return data;
}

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
  Reader reader(in, name, options);
  return reader.Read();
}

Dataset ForEachCsvRow(const std::string& path, const ReadOptions& options,
                      const RowSink& sink) {
  std::ifstream in;
  OpenForReading(path, &in);
  static thread_local std::vector<char> buffer(1 << 20);
  in.rdbuf()->pubsetbuf(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  Reader reader(in, path, options);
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

SampleCsvWriter::SampleCsvWriter(std::ostream& out, int digits)
    : out_(out), digits_(std::max(1, std::min(17, digits))) {}

void SampleCsvWriter::WriteHeader(bool labelled) {
  labelled_ = labelled;
  started_ = true;
  out_ << (labelled ? "sweep,angle_deg,bx,by,bz\n" : "bx,by,bz\n");
}

void SampleCsvWriter::Write(const Sample& s) {
  if (!started_) {
    WriteHeader(s.sweep != Sweep::kNone && std::isfinite(s.angle_deg));
  }
  char buf[256];
  if (labelled_) {
    std::snprintf(buf, sizeof buf, "%s,%.17g,%.*g,%.*g,%.*g\n",
                  ToString(s.sweep), s.angle_deg, digits_, s.b(0), digits_,
                  s.b(1), digits_, s.b(2));
  } else {
    std::snprintf(buf, sizeof buf, "%.*g,%.*g,%.*g\n", digits_, s.b(0),
                  digits_, s.b(1), digits_, s.b(2));
  }
  out_ << buf;
}

void SampleCsvWriter::Finish() {
  if (!started_) WriteHeader(false);
}

void WriteSamplesCsv(std::ostream& out, const std::vector<Sample>& samples,
                     int digits) {
  SampleCsvWriter writer(out, digits);
  for (const Sample& s : samples) writer.Write(s);
  writer.Finish();
}

void WriteStepsCsv(std::ostream& out, const std::vector<Step>& steps) {
  out << "sweep,angle_deg,bx,by,bz,sx,sy,sz,count\n";
  char buf[320];
  for (const Step& s : steps) {
    std::snprintf(buf, sizeof buf,
                  "%s,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%d\n",
                  ToString(s.sweep), s.angle_deg, s.mean(0), s.mean(1),
                  s.mean(2), s.stddev(0), s.stddev(1), s.stddev(2), s.count);
    out << buf;
  }
}

}  // namespace magcal
