// The optional time column of the CSV reader (Sample::t_s).
#include <cmath>
#include <cstddef>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "magcal/csv.h"
#include "magcal/error.h"

namespace magcal {
namespace {

TEST(CsvTimeColumn, FillsSampleTimeWhenPresent) {
  std::istringstream in("t_s,bx,by,bz\n0.0125,1,2,3\n0.0251,4,5,6\n");
  const Dataset d = ReadCsv(in, "timed");
  ASSERT_EQ(d.samples.size(), 2u);
  EXPECT_DOUBLE_EQ(d.samples[0].t_s, 0.0125);
  EXPECT_DOUBLE_EQ(d.samples[1].t_s, 0.0251);
  EXPECT_DOUBLE_EQ(d.samples[1].b(2), 6.0);
}

TEST(CsvTimeColumn, NaNWithoutTheColumnOrWhenDisabled) {
  std::istringstream plain("bx,by,bz\n1,2,3\n");
  EXPECT_TRUE(std::isnan(ReadCsv(plain, "plain").samples[0].t_s));
  ReadOptions options;
  options.time_column.clear();
  std::istringstream timed("t_s,bx,by,bz\nnot-a-number,1,2,3\n");
  EXPECT_TRUE(std::isnan(ReadCsv(timed, "timed", options).samples[0].t_s));
}

TEST(CsvTimeColumn, ABadTimeStampIsAnInputError) {
  std::istringstream in("t_s,bx,by,bz\n0.1,1,2,3\nsoon,4,5,6\n");
  EXPECT_THROW(ReadCsv(in, "bad"), InputError);
}

// Time stamps that repeat or go back are an input error naming the file,
// the line and the column, and saying what was expected (issue 13, item 9).
TEST(CsvTimeColumn, RepeatedOrDecreasingTimesAreAnErrorAtTheirLine) {
  const struct {
    const char* text;
    std::size_t line;
    const char* words;
  } cases[] = {
      {"t_s,bx,by,bz\n0.1,1,2,3\n0.2,4,5,6\n0.2,7,8,9\n", 4, "repeats"},
      {"# log\nbx,by,bz,t_s\n1,2,3,0.1\n4,5,6,0.05\n", 4, "goes back"},
      {"sweep,angle_deg,bx,by,bz,t_s\nx,0,1,2,3,1.5\nx,10,1,2,3,1.25\n", 3,
       "goes back"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.text);
    std::istringstream in(c.text);
    ReadOptions options;
    options.min_angles_per_sweep = 1;
    try {
      ReadCsv(in, "clock.csv", options);
      ADD_FAILURE() << "no InputError";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "clock.csv");
      EXPECT_EQ(e.line(), c.line);
      EXPECT_GT(e.column(), 0u);
      EXPECT_NE(e.message().find(c.words), std::string::npos) << e.what();
      EXPECT_NE(e.message().find("column 't_s'"), std::string::npos) << e.what();
      EXPECT_NE(e.message().find("expected times that increase"),
                std::string::npos)
          << e.what();
    }
  }
}

TEST(CsvTimeColumn, SkippedRowsAndADisabledColumnAreNotChecked) {
  std::istringstream skipped("t_s,bx,by,bz\n5,1,2,3\n0.1,1,2,3\n0.2,1,2,3\n");
  ReadOptions options;
  options.skip_rows = 1;
  EXPECT_EQ(ReadCsv(skipped, "skipped", options).samples.size(), 2u);
  std::istringstream disabled("t_s,bx,by,bz\n0.2,1,2,3\n0.1,1,2,3\n");
  options = ReadOptions{};
  options.time_column.clear();
  EXPECT_EQ(ReadCsv(disabled, "disabled", options).samples.size(), 2u);
}

}  // namespace
}  // namespace magcal
