// The CSV world beyond commas: delimiters detected or given, files without
// a header, units from the column names, and errors that name the option
// that fixes them.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "magcal/csv.h"
#include "magcal/error.h"
#include "test_util.h"

namespace magcal {
namespace {

using ::testing::HasSubstr;

Dataset Read(const std::string& text, const ReadOptions& options = {}) {
  std::istringstream in(text);
  return ReadCsv(in, "test.csv", options);
}

std::string ErrorOf(const std::string& text, const ReadOptions& options = {}) {
  try {
    Read(text, options);
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error for\n" << text;
  return "";
}

// The same three rows with every delimiter.
const char* const kRows[3][3] = {{"12.5", "-3.25", "40.125"},
                                 {"-7.0625", "18.5", "31.75"},
                                 {"0.375", "-22.5", "-29.875"}};

std::string Table(const std::string& sep, bool header = true) {
  std::string t = header ? "bx" + sep + "by" + sep + "bz\n" : "";
  for (const auto& row : kRows) t += std::string(row[0]) + sep + row[1] + sep + row[2] + "\n";
  return t;
}

void ExpectRows(const Dataset& d) {
  ASSERT_EQ(d.samples.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) EXPECT_EQ(d.samples[i].b(j), std::stod(kRows[i][j]));
  }
}

TEST(CsvFormats, DelimiterIsDetectedFromTheHeader) {
  for (const std::string sep : {",", ";", "\t", " ", "   ", " \t "}) {
    SCOPED_TRACE("delimiter '" + sep + "'");
    ExpectRows(Read(Table(sep)));
  }
}

TEST(CsvFormats, GivenDelimiterIsUsed) {
  ReadOptions o;
  o.delimiter = ';';
  ExpectRows(Read(Table(";"), o));
  // Forced to commas, a semicolon file has one column: the header names
  // none of bx, by, bz.
  o.delimiter = ',';
  EXPECT_THAT(ErrorOf(Table(";"), o), HasSubstr("no column 'bx'"));
}

TEST(CsvFormats, DecimalCommaIsNamedInTheError) {
  EXPECT_THAT(ErrorOf("bx;by;bz\n1,5;2,5;3,5\n"), HasSubstr("decimal comma"));
}

TEST(CsvFormats, HeaderlessFileWithNoHeaderReadsColumnsOneToThree) {
  ReadOptions o;
  o.no_header = true;
  for (const std::string sep : {",", ";", "\t", " "}) {
    SCOPED_TRACE("delimiter '" + sep + "'");
    ExpectRows(Read(Table(sep, false), o));
  }
}

TEST(CsvFormats, HeaderlessFileWithPositionsReadsThoseColumns) {
  // "t x y z" as imu_tk's Xsens record: the field in columns 2, 3, 4.
  std::string text;
  for (int i = 0; i < 3; ++i) {
    text += std::to_string(0.01 * i) + " " + kRows[i][0] + " " + kRows[i][1] + " " +
            kRows[i][2] + "\n";
  }
  ReadOptions o;
  o.field_positions = {2, 3, 4};
  ExpectRows(Read(text, o));
  o.field_positions = {2, 3, 5};
  EXPECT_THAT(ErrorOf(text, o), HasSubstr("expected at least 5"));
}

TEST(CsvFormats, NumericFirstLineSuggestsNoHeader) {
  EXPECT_THAT(ErrorOf(Table(",", false)), HasSubstr("--no-header"));
}

TEST(CsvFormats, UnitsSuffixSetsTheUnits) {
  const Dataset ut = Read("t_s,bx_ut,by_ut,bz_ut\n0,1,2,3\n0.5,4,5,6\n");
  EXPECT_EQ(ut.units, FieldUnits::kMicrotesla);
  EXPECT_EQ(ut.samples[1].b(2), 6.0);
  EXPECT_EQ(ut.samples[1].t_s, 0.5);
  EXPECT_EQ(Read("bx_Gauss,by_Gauss,bz_Gauss\n0.1,0.2,0.3\n").units, FieldUnits::kGauss);
  EXPECT_EQ(Read("bx_mG,by_mG,bz_mG\n1,2,3\n").units, FieldUnits::kMilligauss);
  EXPECT_EQ(Read("bx_nt;by_nt;bz_nt\n1;2;3\n").units, FieldUnits::kNanotesla);
  EXPECT_EQ(Read(Table(",")).units, FieldUnits::kRaw);
  ReadOptions mx;
  mx.field_columns = {"mx", "my", "mz"};
  EXPECT_EQ(Read("mx_ut,my_ut,mz_ut\n1,2,3\n", mx).units, FieldUnits::kMicrotesla);
}

// The units a name states whole, in parentheses or brackets: read wherever
// the name matches, also when --columns gives the whole name; the hint's own
// suggestion keeps them.
TEST(CsvFormats, UnitsInTheColumnNamesAreReadHoweverTheyAreNamed) {
  ReadOptions whole;
  whole.field_columns = {"x_gauss", "y_gauss", "z_gauss"};
  EXPECT_EQ(Read("x_gauss,y_gauss,z_gauss\n0.1,0.2,0.3\n", whole).units, FieldUnits::kGauss);
  whole.field_columns = {"mag_x_ut", "mag_y_ut", "mag_z_ut"};
  EXPECT_EQ(Read("ax,ay,az,mag_x_ut,mag_y_ut,mag_z_ut\n0,0,1,1,2,3\n", whole).units,
            FieldUnits::kMicrotesla);
  ReadOptions spaced;
  spaced.field_columns = {"Magnetometer X (uT)", "Magnetometer Y (uT)", "Magnetometer Z (uT)"};
  EXPECT_EQ(Read("Magnetometer X (uT),Magnetometer Y (uT),Magnetometer Z (uT)\n1,2,3\n",
                 spaced)
                .units,
            FieldUnits::kMicrotesla);
  spaced.field_columns = {"Mag X", "Mag Y", "Mag Z"};
  EXPECT_EQ(Read("Mag X (mG),Mag Y (mG),Mag Z (mG)\n1,2,3\n", spaced).units,
            FieldUnits::kMilligauss);
  // The default names with the units after them.
  EXPECT_EQ(Read("bx (uT),by (uT),bz (uT)\n1,2,3\n").units, FieldUnits::kMicrotesla);
  EXPECT_EQ(Read("bx [gauss],by [gauss],bz [gauss]\n0.1,0.2,0.3\n").units, FieldUnits::kGauss);
  EXPECT_EQ(Read("bx (\xc2\xb5T),by (\xc2\xb5T),bz (\xc2\xb5T)\n1,2,3\n").units,
            FieldUnits::kMicrotesla);
  // A parenthesis that names no units is part of the name: raw.
  ReadOptions other;
  other.field_columns = {"bx (raw)", "by (raw)", "bz (raw)"};
  EXPECT_EQ(Read("bx (raw),by (raw),bz (raw)\n1,2,3\n", other).units, FieldUnits::kRaw);
  EXPECT_THAT(ErrorOf("bx (uT),by (uT),bz (nT)\n1,2,3\n"), HasSubstr("same units"));
}

TEST(CsvFormats, UnitsThatDisagreeAreAnError) {
  EXPECT_THAT(ErrorOf("bx_ut,by_ut,bz_nt\n1,2,3\n"), HasSubstr("same units"));
  ReadOptions o;
  o.units = FieldUnits::kGauss;
  EXPECT_EQ(Read(Table(","), o).units, FieldUnits::kGauss);
  EXPECT_THAT(ErrorOf("bx_ut,by_ut,bz_ut\n1,2,3\n", o), HasSubstr("the units given are gauss"));
}

TEST(CsvFormats, MissingColumnSuggestsTheColumnsOfTheHeader) {
  EXPECT_THAT(ErrorOf("t,mx,my,mz\n0,1,2,3\n"), HasSubstr("try --columns mx,my,mz"));
  EXPECT_THAT(ErrorOf("TimeUS,MagX,MagY,MagZ\n0,1,2,3\n"),
              HasSubstr("try --columns MagX,MagY,MagZ"));
  // The magnetometer before the accelerometer, units suffix and all.
  EXPECT_THAT(ErrorOf("ax,ay,az,mag_x_ut,mag_y_ut,mag_z_ut\n0,0,1,1,2,3\n"),
              HasSubstr("try --columns mag_x_ut,mag_y_ut,mag_z_ut"));
}

TEST(CsvFormats, PreambleSuggestsSkipLines) {
  const std::string text = "Fs,50.00\nDevice,HMC5883L\nbx,by,bz\n1,2,3\n";
  EXPECT_THAT(ErrorOf(text), HasSubstr("try --skip-lines 2"));
  ReadOptions o;
  o.skip_lines = 2;
  EXPECT_EQ(Read(text, o).samples.size(), 1u);
}

TEST(CsvFormats, RowsOneAtATimeAreTheRowsOfReadCsv) {
  const auto dir = testing::ScratchDir();
  const auto path = dir / "turntable.csv";
  testing::WriteText(path,
                     "sweep;angle_deg;t_s;bx_ut;by_ut;bz_ut\n"
                     "x;0;0.0;1.5;2.5;3.5\nx;0;0.1;1.25;2.75;3.25\nx;1;0.2;4;5;6\n"
                     "x;2;0.3;7;8;9\n");
  std::vector<Sample> rows;
  std::vector<std::size_t> lines;
  const Dataset head = ForEachCsvRow(path.string(), {}, [&](const Sample& s, std::size_t line) {
    rows.push_back(s);
    lines.push_back(line);
  });
  EXPECT_EQ(head.kind, DataKind::kTurntable);
  EXPECT_EQ(head.units, FieldUnits::kMicrotesla);
  EXPECT_TRUE(head.steps.empty());
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(lines, (std::vector<std::size_t>{2, 3, 4, 5}));
  EXPECT_EQ(rows[1].b, Eigen::Vector3d(1.25, 2.75, 3.25));
  EXPECT_EQ(rows[1].sweep, Sweep::kX);
  EXPECT_EQ(rows[3].angle_deg, 2.0);
  EXPECT_EQ(rows[3].t_s, 0.3);
  ReadOptions keep;
  keep.keep_samples = true;
  const Dataset all = ReadCsv(path.string(), keep);
  ASSERT_EQ(all.samples.size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(all.samples[i].b, rows[i].b);
}

// The reader parses a delimited row as it splits it, and hands every row it
// cannot read that way (a bad field, too few fields) to the general path,
// the one that runs for space-delimited files. So the same rows must give
// the same samples, bit for bit, with every delimiter and with spaces: rows
// in every number form std::from_chars reads (signs, exponents, zeros,
// subnormals, integers), spaces and tabs around fields, CRLF, comments,
// empty trailing fields and lines that cross the reader's 64 KiB blocks.
TEST(CsvFormats, EveryDelimiterReadsTheSameSamplesAsSpaces) {
  std::mt19937_64 rng(20261223);
  std::uniform_real_distribution<double> u(-60.0, 60.0);
  std::uniform_int_distribution<int> form(0, 9);
  const auto number = [&](double v) -> std::string {
    char buf[64];
    switch (form(rng)) {
      case 0:
        return "0";
      case 1:
        return "-0.0";
      case 2:
        std::snprintf(buf, sizeof buf, "+%.6f", v);
        return buf;
      case 3:
        std::snprintf(buf, sizeof buf, "%.17g", v);
        return buf;
      case 4:
        std::snprintf(buf, sizeof buf, "%.3e", v);
        return buf;
      case 5:
        std::snprintf(buf, sizeof buf, "%.2E", v * 1e-300);
        return buf;
      case 6:
        std::snprintf(buf, sizeof buf, "%.4g", v * 1e-310);
        return buf;  // subnormal
      case 7:
        std::snprintf(buf, sizeof buf, "%d", static_cast<int>(v * 100));
        return buf;
      case 8:
        std::snprintf(buf, sizeof buf, "%.0f.", v);
        return buf;
      default:
        std::snprintf(buf, sizeof buf, "%.7g", v);
        return buf;
    }
  };
  // Rows as fields: sweep, angle, t_s, bx, by, bz, note.
  std::vector<std::vector<std::string>> rows;
  double t = 0.0;
  for (int i = 0; i < 3000; ++i) {
    t += 0.01 + 1e-3 * (u(rng) + 60.0);
    char time[32];
    std::snprintf(time, sizeof time, "%.17g", t);
    const std::string note =
        i % 1000 == 7 ? std::string(70000, 'n') : "n" + std::to_string(i);
    rows.push_back({std::string(1, "xyzXYZ"[i / 500]),
                    std::to_string(i / 10 % 40), time, number(u(rng)),
                    number(u(rng)), number(u(rng)), note});
  }
  const auto file = [&](const std::string& sep) {
    std::string text = "# a comment\nsweep" + sep + "angle_deg" + sep + "t_s" +
                       sep + "bx" + sep + "by" + sep + "bz" + sep + "note\n";
    std::mt19937 layout(7);  // the same lines in every file
    std::uniform_int_distribution<int> pick(0, 7);
    for (const auto& row : rows) {
      for (std::size_t j = 0; j < row.size(); ++j) {
        const int p = pick(layout);
        const std::string pad = sep == " "              ? ""
                                : p == 0                ? " "
                                : p == 1 && sep != "\t" ? "\t "
                                                        : "";
        text += (j > 0 ? sep : "") + pad + row[j] + pad;
      }
      if (pick(layout) == 0 && sep != " ")
        text += sep;  // an empty trailing field
      const int e = pick(layout);
      text += e == 0   ? "\r\n"
              : e == 1 ? "\n# between rows\n"
              : e == 2 ? "\n\n"
                       : "\n";
    }
    return text;
  };
  ReadOptions o;
  o.keep_samples = true;
  o.time_column = "t_s";
  const Dataset reference = Read(file(" "), o);
  ASSERT_EQ(reference.samples.size(), rows.size());
  for (const std::string sep : {",", ";", "\t"}) {
    SCOPED_TRACE("delimiter '" + sep + "'");
    const std::string text = file(sep);
    const Dataset d = Read(text, o);
    ASSERT_EQ(d.samples.size(), rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const Sample& a = d.samples[i];
      const Sample& b = reference.samples[i];
      ASSERT_TRUE(a.sweep == b.sweep && a.angle_deg == b.angle_deg &&
                  a.t_s == b.t_s &&
                  std::signbit(a.b(0)) == std::signbit(b.b(0)) && a.b == b.b)
          << "row " << i;
    }
    ASSERT_EQ(d.steps.size(), reference.steps.size());
    for (std::size_t k = 0; k < d.steps.size(); ++k) {
      EXPECT_EQ(d.steps[k].mean, reference.steps[k].mean);
      EXPECT_EQ(d.steps[k].first_line, reference.steps[k].first_line);
    }
  }
}

// A column with two roles (the field's x and y in one column) is read by
// the general path: each role gets the value.
TEST(CsvFormats, ColumnWithTwoRolesFillsBoth) {
  ReadOptions o;
  o.field_positions = {2, 2, 1};
  const Dataset d = Read("1.5,2.25\n-3.5,4.75\n", o);
  ASSERT_EQ(d.samples.size(), 2u);
  EXPECT_EQ(d.samples[1].b, Eigen::Vector3d(4.75, 4.75, -3.5));
}

}  // namespace
}  // namespace magcal
