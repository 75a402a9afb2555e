// Ceres' termination in words, without its pointers or non-finite values.
#include "estimators/common/solver_text.h"

#include <cctype>
#include <regex>

namespace magcal::internal {
namespace {

bool Contains(const std::string& text, const char* part) {
  return text.find(part) != std::string::npos;
}

// Which tolerance ended a converged solve (Ceres' messages begin
// "Function tolerance reached", "Gradient tolerance reached" or "Parameter
// tolerance reached").
std::string ConvergedOn(const std::string& message) {
  if (Contains(message, "Function tolerance")) {
    return "converged: the cost changed by less than the function tolerance";
  }
  if (Contains(message, "Gradient tolerance")) {
    return "converged: the gradient fell below the gradient tolerance";
  }
  if (Contains(message, "Parameter tolerance")) {
    return "converged: the step fell below the parameter tolerance";
  }
  return "converged";
}

}  // namespace

std::string SolverOutcome(ceres::TerminationType type, const std::string& message) {
  switch (type) {
    case ceres::CONVERGENCE:
      return ConvergedOn(message);
    case ceres::NO_CONVERGENCE:
      return "stopped at the iteration or time limit before converging";
    case ceres::USER_SUCCESS:
      return "stopped by the program (success)";
    case ceres::USER_FAILURE:
      return "stopped by the program (failure)";
    case ceres::FAILURE:
      break;
  }
  if (Contains(message, "evaluation failed") || Contains(message, "finite")) {
    return "failed: the model's residuals or their derivatives were not "
           "finite at a trial point (values beyond the range of double "
           "precision, or a degenerate start)";
  }
  return "failed: the linear solver could not compute a step (a singular "
         "or ill-conditioned problem)";
}

std::string ScrubSolverText(const std::string& text) {
  static const std::regex kAddress("0x[0-9a-fA-F]+");
  static const std::regex kNonFinite("[-+]?\\b(nan|NaN|NAN|inf|Inf|INF|infinity)\\b");
  return std::regex_replace(std::regex_replace(text, kAddress, "<address>"),
                            kNonFinite, "non-finite");
}

}  // namespace magcal::internal
