// The one Ceres set-up of the least-squares estimators: Levenberg-Marquardt
// with the options' stopping rules (magcal/estimator_options.h), one thread,
// silent. Each fit then sets what its problem needs (the linear solver,
// threads for a large problem, a tighter iteration limit, callbacks).
#ifndef MAGCAL_ESTIMATORS_COMMON_SOLVER_H_
#define MAGCAL_ESTIMATORS_COMMON_SOLVER_H_

#include <ceres/ceres.h>

#include "magcal/estimator_options.h"

namespace magcal::internal {

inline ceres::Solver::Options SolverOptionsOf(const SolverControl& control) {
  ceres::Solver::Options solver;
  solver.minimizer_type = ceres::TRUST_REGION;
  solver.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver.max_num_iterations = control.max_iterations;
  solver.function_tolerance = control.function_tolerance;
  solver.gradient_tolerance = control.gradient_tolerance;
  solver.parameter_tolerance = control.parameter_tolerance;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  solver.minimizer_progress_to_stdout = false;
  return solver;
}

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_COMMON_SOLVER_H_
