// The checks of the closed form's own assumptions (magcal/closed_form.h):
// the two sweeps' offsets of each channel, their standard errors from the
// step noise, the axial channels' wobble and what they imply for eq 8.
#ifndef MAGCAL_ESTIMATORS_CLOSED_FORM_CHECKS_H_
#define MAGCAL_ESTIMATORS_CLOSED_FORM_CHECKS_H_

#include <vector>

#include "magcal/closed_form.h"
#include "magcal/sweep_data.h"

namespace magcal::internal {

// Fills r->checks from the sine fits of the data's sweeps (in r->sweeps'
// order). A channel that does not turn above its noise sets
// kChannelNotTurning; failed checks add to r->assumption_warnings and set
// kAssumptionsViolated. Runs only on a successful r.
void CheckClosedFormAssumptions(const Dataset& data,
                                const std::vector<SweepConstants>& sine_fits,
                                const ClosedFormOptions& options,
                                ClosedFormResult* r);

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_CLOSED_FORM_CHECKS_H_
