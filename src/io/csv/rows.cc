// The CSV reader's per-row path, in one translation unit so that the
// compiler inlines it: the fast parse of a row as it is split, the general
// path (Split, CheckRowWidth, ParseRow, Number) that gives each rejected row
// its message, the check that time stamps increase, the line reader (blocks,
// bounded lines, UTF-16 refused, comments, a byte-order mark) and the driver
// that turns the rows into steps, samples or a sink.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <limits>
#include <locale>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "io/csv/reader.h"

namespace magcal::internal::csv {
namespace {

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

}  // namespace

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

bool Reader::NextRow(Sample* s) {
  while (pending_line_ || NextContentLine()) {
    pending_line_ = false;
    if (skipped_rows_ < options_.skip_rows) {
      ++skipped_rows_;
      continue;
    }
    *s = Sample();
    if (!FastRow(s)) {
      Split(line_, delim_, &fields_);
      CheckRowWidth();
      *s = ParseRow();
    }
    if (time_col_ >= 0) CheckTimeIncreases(s->t_s);
    s->line = static_cast<std::uint32_t>(
        std::min<std::size_t>(line_number_, std::numeric_limits<std::uint32_t>::max()));
    return true;
  }
  return false;
}

// --- The line reader ---------------------------------------------------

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

// --- The driver: the rows into steps, samples or a sink -------------------

Dataset Reader::Read() {
  Dataset data;
  data.source = name_;
  ReadHeader();
  ResolveUnits();
  data.units = units_;
  const bool turntable = angle_col_ >= 0;
  data.kind = turntable ? DataKind::kTurntable : DataKind::kFreeRotation;

  StepAccumulator steps;
  // Free rotation: binned while read unless kOff, the samples decimated
  // beyond kMaxKeptSamples (all kept with kOff). With kAuto the cells are
  // only kept beyond kMaxKeptSamples rows, so binning starts there: the
  // samples kept until then (all of them, none decimated yet) are binned
  // first, in their order, and the cells are those of binning every row.
  const bool bin = !turntable && options_.binning != Binning::kOff;
  bool binning = bin && options_.binning == Binning::kOn;
  DirectionBinner binner(options_.bin_options);
  Decimator<Sample> kept(bin ? kMaxKeptSamples : std::numeric_limits<std::size_t>::max());
  AssignRoles();
  in_data_ = true;
  std::size_t rows = 0;
  Sample s;
  while (NextRow(&s)) {
    if (sink_ != nullptr) {
      (*sink_)(s, line_number_);
    } else if (turntable) {
      steps.Add(s.sweep, s.angle_deg, s.b, line_number_);
      if (options_.keep_samples) data.samples.push_back(s);
    } else {
      if (bin && !binning && rows == kMaxKeptSamples) {
        for (const Sample& k : kept.kept()) binner.Add(k.b);
        binning = true;
      }
      if (binning) binner.Add(s.b);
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

}  // namespace magcal::internal::csv
