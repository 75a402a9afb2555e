// A part of an estimator's options checked by its own IsValid, its reason
// prefixed with the part's name ("solver: max_iterations must be at least 1").
#ifndef MAGCAL_ESTIMATORS_COMMON_OPTION_CHECKS_H_
#define MAGCAL_ESTIMATORS_COMMON_OPTION_CHECKS_H_

#include <string>

namespace magcal::internal {

template <typename Part>
bool PartIsValid(const Part& part, const char* name, std::string* error) {
  std::string why;
  if (part.IsValid(&why)) return true;
  if (error != nullptr) *error = std::string(name) + ": " + why;
  return false;
}

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_COMMON_OPTION_CHECKS_H_
