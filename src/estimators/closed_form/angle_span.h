// The angle a sweep covers when its steps are not in angle order (a shuffled
// file, or angles logged modulo 360 deg).
#ifndef MAGCAL_ESTIMATORS_CLOSED_FORM_ANGLE_SPAN_H_
#define MAGCAL_ESTIMATORS_CLOSED_FORM_ANGLE_SPAN_H_

#include <vector>

#include "magcal/sweep_data.h"

namespace magcal::internal {

// True when the steps' angles never rise and never fall along the
// recording, both (the order a turntable records in): then the span is
// |last - first| plus one step, 450 deg sweeps included.
bool AnglesMonotonic(const std::vector<Step>& steps);

// The span of steps whose angles are not monotonic, deg, as "last - first +
// step" would be for the same angles in order. Angles that rise (or fall)
// modulo 360 deg along the recording (350, 355, 0, 5, ...) are unwrapped.
// Otherwise the order says nothing and the distinct angles do: their range
// when it exceeds one turn (a 450 deg sweep logged as 0 to 449), else the
// smaller of that range and 360 minus the largest gap between the angles on
// the circle (a sweep from 300 through 0 to 60 deg); plus the median spacing
// of the sorted angles. Precondition: !steps.empty().
double UnorderedSpanDeg(const std::vector<Step>& steps);

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_CLOSED_FORM_ANGLE_SPAN_H_
