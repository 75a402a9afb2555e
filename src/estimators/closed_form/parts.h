// What the closed form's files share (closed_form.cc, sweep_constants.cc):
// printf formatting of the messages and the overflow-safe RMS.
#ifndef MAGCAL_ESTIMATORS_CLOSED_FORM_PARTS_H_
#define MAGCAL_ESTIMATORS_CLOSED_FORM_PARTS_H_

#include <string>

#include <Eigen/Core>

namespace magcal::internal {


// RMS of x with a prescaling by max |x|, so that the squares of values
// above about 1e154 do not overflow.
double ScaledRms(const Eigen::VectorXd& x);

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_CLOSED_FORM_PARTS_H_
