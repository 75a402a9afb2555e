// The CSV reader's header: the delimiter, the columns found by name (with
// the units their names state), and the messages for a missing column that
// name the option that fixes it.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "io/csv/reader.h"

namespace magcal::internal::csv {
namespace {

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) !=
        std::tolower(static_cast<unsigned char>(b[i])))
      return false;
  }
  return true;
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

}  // namespace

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

}  // namespace magcal::internal::csv
