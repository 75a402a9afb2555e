// The readable report of `magcal calibrate`, a pure function of the
// pipeline's results (and the dataset it describes).
#ifndef MAGCAL_CLI_VIEWS_TEXT_VIEW_H_
#define MAGCAL_CLI_VIEWS_TEXT_VIEW_H_

#include <string>

#include "magcal/pipeline.h"
#include "magcal/sweep_data.h"

namespace magcal::cli {

std::string TextReport(const Dataset& data, const CalibrateResults& results);

}  // namespace magcal::cli

#endif  // MAGCAL_CLI_VIEWS_TEXT_VIEW_H_
