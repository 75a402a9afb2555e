// The optional time column of the CSV reader (Sample::t_s).
#include <cmath>
#include <sstream>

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

}  // namespace
}  // namespace magcal
