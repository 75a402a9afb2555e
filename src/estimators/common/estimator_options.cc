// The checks of the options every least-squares estimator shares
// (magcal/estimator_options.h), with one wording for both fits.
#include "magcal/estimator_options.h"

#include "internal/enum_table.h"

namespace magcal {
namespace {

constexpr internal::EnumName<RobustLoss> kRobustLossNames[] = {
    {RobustLoss::kNone, "none"},
    {RobustLoss::kHuber, "huber"},
    {RobustLoss::kCauchy, "cauchy"},
};

bool Fail(std::string* error, const char* why) {
  if (error != nullptr) *error = why;
  return false;
}

}  // namespace

// A value outside the enum reads "none", as the loss it gets.
const char* ToString(RobustLoss loss) {
  return internal::NameOf(loss, kRobustLossNames, "none");
}

bool RobustLossFromString(const std::string& text, RobustLoss* loss) {
  return internal::ValueOf(text, kRobustLossNames, loss);
}

bool SolverControl::IsValid(std::string* error) const {
  if (max_iterations < 1) return Fail(error, "max_iterations must be at least 1");
  if (!(function_tolerance >= 0.0) || !(gradient_tolerance >= 0.0) ||
      !(parameter_tolerance >= 0.0)) {
    return Fail(error, "tolerances must not be negative");
  }
  return true;
}

bool DeterminacyOptions::IsValid(std::string* error) const {
  if (!(min_information_ratio >= 0.0) || !(min_information_ratio < 1.0)) {
    return Fail(error, "min_information_ratio must be in [0, 1)");
  }
  if (!(max_relative_std > 0.0)) return Fail(error, "max_relative_std must be positive");
  if (!(max_design_std_ratio > 0.0)) {
    return Fail(error, "max_design_std_ratio must be positive");
  }
  return true;
}

}  // namespace magcal
