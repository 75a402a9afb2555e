// What the two least-squares estimators share in their options: the norm fit
// (magcal/fit.h, FitOptions) and the known-angle fit (magcal/turntable_fit.h,
// TurntableFitOptions) each embed a SolverControl (Ceres' Levenberg-Marquardt
// stopping rules) and a DeterminacyOptions (the three tests of docs/MATH.md
// sections 5.6-5.7 that decide whether the data determine the parameters and
// how well), and take a RobustLoss against disturbances (section 2.9). The
// types are one; each fit sets its own defaults where its problem needs them
// (the known-angle fit's reduced residuals converge to tighter tolerances).
// Contract: IsValid is false, with the reason, for values that cannot work.
#ifndef MAGCAL_ESTIMATOR_OPTIONS_H_
#define MAGCAL_ESTIMATOR_OPTIONS_H_

#include <string>

namespace magcal {

// A robust loss on the residuals (its scale from their MAD; each fit's
// options say on which residuals and how it is tuned).
enum class RobustLoss { kNone, kHuber, kCauchy };
const char* ToString(RobustLoss loss);  // "none", "huber", "cauchy"
bool RobustLossFromString(const std::string& text, RobustLoss* loss);

// Ceres' stopping rules for one solve.
struct SolverControl {
  int max_iterations = 100;  // at least 1
  // Ceres' function, gradient and parameter tolerances (not negative).
  double function_tolerance = 1e-12;
  double gradient_tolerance = 1e-14;
  double parameter_tolerance = 1e-12;

  bool IsValid(std::string* error) const;
};

// Whether the data determine the fit's parameters, and how well.
struct DeterminacyOptions {
  // Standard errors from the inverse of the information J^T J at the
  // solution (one more Jacobian evaluation).
  bool compute_covariance = true;
  // The first test: the smallest eigenvalue of the unit-free (Jacobi-scaled)
  // information over its largest (the result's information_ratio); below
  // this (in [0, 1)) the data do not determine every parameter:
  // kUnobservable.
  double min_information_ratio = 1e-10;
  // The second test: a parameter whose standard error exceeds this fraction
  // (positive) of its natural scale is not determined either (each fit's
  // header names the scales): kUnobservable.
  double max_relative_std = 0.5;
  // The third test, of the design, on a fit that passed both: the standard
  // errors over what the same noise would give in the design each fit takes
  // as its reference (the result's design_std_ratio; sections 5.5-5.6);
  // above this (positive) the parameters are determined but that many times
  // worse than they could be: kWeak, not a usable calibration.
  double max_design_std_ratio = 30.0;

  bool IsValid(std::string* error) const;
};

}  // namespace magcal

#endif  // MAGCAL_ESTIMATOR_OPTIONS_H_
