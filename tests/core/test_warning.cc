// The warning codes' names: stable, distinct and each read back.
#include <gtest/gtest.h>

#include <cctype>
#include <set>
#include <string>

#include "magcal/warning.h"

namespace magcal {
namespace {

TEST(WarningCode, EveryCodeHasADistinctSnakeCaseNameThatReadsBack) {
  std::set<std::string> names;
  const int last = static_cast<int>(WarningCode::kMountingRotationDisagrees);
  for (int i = 0; i <= last; ++i) {
    const WarningCode code = static_cast<WarningCode>(i);
    const std::string name = ToString(code);
    EXPECT_NE(name, "unknown") << i;
    for (char c : name) {
      EXPECT_TRUE(std::islower(static_cast<unsigned char>(c)) || c == '_')
          << name;
    }
    EXPECT_TRUE(names.insert(name).second) << name << " twice";
    WarningCode back = WarningCode::kEstimatorFailed;
    ASSERT_TRUE(WarningCodeFromString(name, &back)) << name;
    EXPECT_EQ(back, code);
  }
  WarningCode untouched = WarningCode::kOutlier;
  EXPECT_FALSE(WarningCodeFromString("weak design", &untouched));
  EXPECT_EQ(untouched, WarningCode::kOutlier);
}

TEST(WarningCode, NamesInTheJsonContractAreTheseWords) {
  // docs/json.md names these; a rename breaks programs keyed on them.
  EXPECT_STREQ(ToString(WarningCode::kWeakDesign), "weak_design");
  EXPECT_STREQ(ToString(WarningCode::kHeldMisfit), "held_misfit");
  EXPECT_STREQ(ToString(WarningCode::kCoverageGap), "coverage_gap");
  EXPECT_STREQ(ToString(WarningCode::kEstimatorFailed), "estimator_failed");
  EXPECT_STREQ(ToString(WarningCode::kCalibratedInput), "calibrated_input");
}

}  // namespace
}  // namespace magcal
