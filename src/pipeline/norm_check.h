// The chosen calibration's norm against F and the noise (CalibrateResults::
// norm_check), over the points the report draws.
#ifndef MAGCAL_PIPELINE_NORM_CHECK_H_
#define MAGCAL_PIPELINE_NORM_CHECK_H_

#include "magcal/pipeline.h"
#include "magcal/sweep_data.h"

namespace magcal::internal {

// Sets r->norm_check where r has a calibration; `data` as given to
// Calibrate (gross outliers included).
void AddNormCheck(const Dataset& data, CalibrateResults* r);

}  // namespace magcal::internal

#endif  // MAGCAL_PIPELINE_NORM_CHECK_H_
