// What Ceres' termination means, in words that carry no pointer, nan or inf
// (the solver's own messages may dump parameter blocks with their addresses
// and non-finite values: they are the solver's internals, not the user's).
#ifndef MAGCAL_ESTIMATORS_COMMON_SOLVER_TEXT_H_
#define MAGCAL_ESTIMATORS_COMMON_SOLVER_TEXT_H_

#include <string>

#include <ceres/types.h>

namespace ceres {
class Solver;
}

namespace magcal::internal {

// "converged: the cost changed by less than the function tolerance",
// "stopped at the iteration limit", "failed: the model's residuals or their
// derivatives were not finite at a trial point (values beyond the range of
// double precision)", ...: the termination type and, for convergence, which
// tolerance was met. Never contains a number.
std::string SolverOutcome(ceres::TerminationType type, const std::string& message);

// The text with every hexadecimal address ("0x7ffc...") replaced by
// "<address>" and every nan or inf token by "non-finite": for the solver text
// that still reaches a summary.
std::string ScrubSolverText(const std::string& text);

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_COMMON_SOLVER_TEXT_H_
